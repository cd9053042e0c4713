"""Env steps/s through Python: one env and the Rust vector env, with the renderer alone (same
camera, same run) as the floor of a step.

Run with: python python/examples/bench.py [--seconds 3] [--sizes 128 64 256] [--vec 1 2 8 32]

Default: LangNav-v0 at 128x128 RGB-D (noise none), discrete forward/forward/left actions,
auto-reset. Every line gives wall-clock steps/s and steps per CPU-second of this process (user +
system time of all its threads): on a shared machine the second is the load-independent figure
(times the core count = what a quiet machine can reach). The renderer-alone lines time frames of
the env's current camera without the env (``full``: depth + RGB + instance ids; ``depth``: first
hit only).
"""

import argparse
import time

import gymnasium as gym
import numpy as np

import usanet  # noqa: F401  (registers the envs)


def rate(step, n_per_call, seconds):
    """(wall steps/s, steps per CPU-second) of calling ``step(k)`` for ``seconds``."""
    step(0)  # warm-up
    calls, c0, t0 = 0, time.process_time(), time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        step(calls)
        calls += 1
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return calls * n_per_call / wall, calls * n_per_call / max(cpu, 1e-9)


def line(what, wall, cpu):
    print(f"{what:<34s} {wall:8.1f} steps/s  {cpu:8.1f} per CPU-s", flush=True)


def bench_size(size, seconds, vec_sizes):
    env = gym.make("usanet/LangNav-v0", width=size, height=size)
    env.reset(seed=0)
    native = env.unwrapped._native

    def single(k):
        _, _, term, trunc, _ = env.step(2 if k % 3 == 2 else 1)
        if term or trunc:
            env.reset()

    for depth_only in (False, True):
        kind = "depth" if depth_only else "full"
        if not hasattr(native, "render_frames"):  # an older wheel (baseline runs)
            print(f"{size}x{size} renderer alone ({kind}): not in this build", flush=True)
            continue

        def render(_k, depth_only=depth_only):
            native.render_frames(16, depth_only)

        line(f"{size}x{size} renderer alone ({kind})", *rate(render, 16, seconds))
    line(f"{size}x{size} single env", *rate(single, 1, seconds))
    env.close()
    for n in vec_sizes:
        vec = gym.make_vec(
            "usanet/LangNav-v0",
            num_envs=n,
            vectorization_mode="vector_entry_point",
            width=size,
            height=size,
        )
        vec.reset(seed=0)
        acts = [np.full(n, 1), np.full(n, 1), np.full(n, 2)]
        line(f"{size}x{size} vector env {n:2d}", *rate(lambda k: vec.step(acts[k % 3]), n, seconds))
        vec.close()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="timed seconds per line")
    ap.add_argument("--sizes", type=int, nargs="+", default=[128], help="square image sizes")
    ap.add_argument("--vec", type=int, nargs="+", default=[1, 2, 8, 32], help="vector env sizes")
    args = ap.parse_args()
    for size in args.sizes:
        bench_size(size, args.seconds, args.vec)


if __name__ == "__main__":
    main()
