"""Steps/s of ``usanet.sb3``'s VecEnv (the native Rust vector env) beside SB3's ``DummyVecEnv``
over ``gym.make`` d single envs: the same env, sizes, number of envs and random actions, one
process, measured in one invocation (so on one machine under one load).

Run with: python python/examples/bench_sb3.py [--env usanet/LangNav-v0] [--n-envs 4]
          [--size 128] [--steps 200]
Needs:    stable-baselines3 (pip install "./python[sb3]")
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv

from usanet.sb3 import make_vec_env


def steps_per_s(env, steps: int, seed: int = 0) -> float:
    """Env steps per second (``steps`` vector steps of ``env.num_envs`` envs, seeded resets
    and random actions drawn beforehand)."""
    env.seed(seed)
    env.reset()
    env.action_space.seed(seed)
    actions = [np.stack([env.action_space.sample() for _ in range(env.num_envs)]) for _ in range(steps)]
    t0 = time.perf_counter()
    for a in actions:
        env.step(a)
    return steps * env.num_envs / (time.perf_counter() - t0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--env", default="usanet/LangNav-v0")
    p.add_argument("--n-envs", type=int, default=4)
    p.add_argument("--size", type=int, default=128)
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--rounds", type=int, default=5, help="interleaved rounds; the median is reported")
    args = p.parse_args()
    kw = {"width": args.size, "height": args.size, "depth_format": "uint8"}
    native = make_vec_env(args.env, args.n_envs, monitor=False, **kw)
    dummy = DummyVecEnv([lambda: gym.make(args.env, **kw) for _ in range(args.n_envs)])
    # A warm-up round each (lazily built per-goal fields, caches), then interleaved rounds so
    # that both see the same load; the median of each.
    for env in (native, dummy):
        steps_per_s(env, args.steps)
    rounds = {"native": [], "dummy": []}
    for r in range(args.rounds):
        rounds["native"].append(steps_per_s(native, args.steps, seed=r + 1))
        rounds["dummy"].append(steps_per_s(dummy, args.steps, seed=r + 1))
    result = {
        "env": args.env, "n_envs": args.n_envs, "size": args.size, "steps": args.steps,
        "rounds": args.rounds,
        "usanet_sb3_steps_per_s": float(np.median(rounds["native"])),
        "dummy_vec_env_steps_per_s": float(np.median(rounds["dummy"])),
        "all_rounds": rounds,
    }
    result["speedup"] = result["usanet_sb3_steps_per_s"] / result["dummy_vec_env_steps_per_s"]
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
