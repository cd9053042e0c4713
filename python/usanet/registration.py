"""Registers every spec in ``envs/`` with gymnasium as ``usanet/<id>``."""

from __future__ import annotations

import gymnasium as gym

from usanet.env import envs_dir, read_spec_ids

ENV_IDS: list[str] = []


def register_envs() -> None:
    """Registers (once) every env spec found in :func:`usanet.envs_dir`."""
    for env_id, max_steps in read_spec_ids():
        full = f"usanet/{env_id}"
        if full in gym.registry:
            continue
        gym.register(
            id=full,
            entry_point="usanet.env:LangNavEnv",
            vector_entry_point="usanet.vector:LangNavVectorEnv",
            max_episode_steps=max_steps,
            kwargs={"env_id": env_id},
        )
        ENV_IDS.append(full)


__all__ = ["ENV_IDS", "register_envs", "envs_dir"]
