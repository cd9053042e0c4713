"""Env steps/s at 128x128 RGB-D through Python: one env and the Rust vector env.

Run with: python python/examples/bench.py
"""

import time

import gymnasium as gym
import numpy as np

import usanet  # noqa: F401  (registers the envs)


def rate(step, n_per_call, seconds=3.0):
    calls, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        step(calls)
        calls += 1
    return calls * n_per_call / (time.perf_counter() - t0)


env = gym.make("usanet/LangNav-v0")
env.reset(seed=0)


def single(k):
    _, _, term, trunc, _ = env.step(2 if k % 3 == 2 else 1)
    if term or trunc:
        env.reset()


print(f"single env: {rate(single, 1):.1f} steps/s")
for n in (1, 2, 8, 32):
    vec = gym.make_vec("usanet/LangNav-v0", num_envs=n, vectorization_mode="vector_entry_point")
    vec.reset(seed=0)
    acts = [np.full(n, 1), np.full(n, 1), np.full(n, 2)]
    print(f"vector env {n:2d}: {rate(lambda k: vec.step(acts[k % 3]), n):.1f} steps/s")
