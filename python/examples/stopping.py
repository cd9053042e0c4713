"""The random policy's mean episode length and success rate under each stopping rule
(``stop_hold_steps``, ``success_on_arrival``) of every shipped action mode: the figures of
BENCHMARKS.md's "Deliberate stopping" table.

Run with: python python/examples/stopping.py [--episodes 200] [--n-envs 8] [--size 32]
"""

from __future__ import annotations

import argparse
import json

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode

import usanet  # noqa: F401  (registers the ids)

SETTINGS = [
    {"stop_hold_steps": 1},
    {"stop_hold_steps": 2},
    {"stop_hold_steps": 3},
    {"stop_hold_steps": 5},
    {"stop_hold_steps": 1, "success_on_arrival": True},
    {"stop_hold_steps": 3, "success_on_arrival": True},
]
ENVS = ["usanet/LangNav-v0", "usanet/LangNavContinuous-v0", "usanet/LangNavWaypoint-v0"]


def random_episodes(env_id: str, episodes: int, n_envs: int, size: int, seed: int = 0, **kw) -> dict:
    """Mean length and success of the first ``episodes`` episodes of uniform random actions."""
    env = gym.make_vec(env_id, num_envs=n_envs, vectorization_mode="vector_entry_point",
                       autoreset_mode=AutoresetMode.SAME_STEP, width=size, height=size, **kw)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    lengths, successes = [], []
    while len(lengths) < episodes:
        _, _, term, trunc, infos = env.step(env.action_space.sample())
        done = np.flatnonzero(np.logical_or(term, trunc))
        for i in done:
            lengths.append(int(infos["final_info"]["episode_step"][i]))
            successes.append(bool(infos["final_info"]["success"][i]))
    env.close()
    return {"mean_length": float(np.mean(lengths[:episodes])), "success": float(np.mean(successes[:episodes]))}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--n-envs", type=int, default=8)
    p.add_argument("--size", type=int, default=32)
    args = p.parse_args()
    rows = []
    for env_id in ENVS:
        for setting in SETTINGS:
            r = random_episodes(env_id, args.episodes, args.n_envs, args.size, **setting)
            rows.append({"env": env_id, **setting, **r})
            print(json.dumps(rows[-1]), flush=True)


if __name__ == "__main__":
    main()
