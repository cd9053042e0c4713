"""Registers env specs with gymnasium as ``usanet/<id>``: the shipped ones on import, a user
folder or file with :func:`register_envs`."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Optional, Union

import gymnasium as gym

from usanet.env import read_spec_ids
from usanet.specs import read_header, spec_files

ENV_IDS: list[str] = []


def _register(full: str, spec: str, max_steps: int) -> None:
    gym.register(
        id=full,
        entry_point="usanet.env:LangNavEnv",
        vector_entry_point="usanet.vector:LangNavVectorEnv",
        max_episode_steps=max_steps,
        kwargs={"env_id": spec},
    )
    ENV_IDS.append(full)


def register_envs(source: Optional[Union[str, os.PathLike]] = None) -> list[str]:
    """Registers (once per id) the specs of ``source`` — a folder of ``*.toml`` specs or one
    spec file, registered by path — or, when ``None``, every spec of
    :func:`usanet.envs_dirs` (``$USANET_ENVS_DIR``, then the shipped specs), by id. Returns
    the ``usanet/<id>`` ids registered by this call."""
    before = len(ENV_IDS)
    if source is None:
        entries = [(env_id, env_id, steps) for env_id, steps in read_spec_ids()]
    else:
        path = Path(source)
        files = [(path, *read_header(path))] if path.suffix == ".toml" else spec_files(path)
        entries = [(env_id, str(p.resolve()), steps) for p, env_id, steps in files]
    for env_id, spec, steps in entries:
        full = f"usanet/{env_id}"
        if full not in gym.registry:
            _register(full, spec, steps)
    return ENV_IDS[before:]


__all__ = ["ENV_IDS", "register_envs"]
