"""Soak test of the Rust vector env: many random steps with auto-resets (and explicit resets,
some replaying fixed episodes), the process's resident memory (RSS) sampled along the way.

Run with: python python/examples/soak.py [--steps 1000000] [--num-envs 16] [--size 32]
          [--env usanet/LangNav-v0] [--reset-every 5000] [--out soak.json]

``--steps`` counts env steps (transitions: vector steps x ``--num-envs``). Every
``--reset-every`` vector steps the whole batch is reset explicitly with a fresh seed, every
other time replaying episodes of a fixed set (``options={"episodes": [...]}``). RSS (from
``/proc/self/status``) is printed at the start (after the first reset), after a warm-up tenth
of the run, every tenth after that and at the end; the JSON summary (``--out``) holds every
sample. Memory growth shows as an end RSS above the warm-up one; a leak of even a few bytes
per step shows over a million steps.
"""

import argparse
import json
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import usanet


def rss_mib() -> float:
    """Resident set size of this process, MiB (Linux)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    raise RuntimeError("no VmRSS in /proc/self/status")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="usanet/LangNav-v0")
    ap.add_argument("--steps", type=int, default=1_000_000, help="env steps in all")
    ap.add_argument("--num-envs", type=int, default=16)
    ap.add_argument("--size", type=int, default=32, help="camera width = height, pixels")
    ap.add_argument("--reset-every", type=int, default=5000, help="vector steps between explicit resets")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=None, help="JSON summary")
    args = ap.parse_args()

    n = args.num_envs
    env = gym.make_vec(args.env, num_envs=n, vectorization_mode="vector_entry_point",
                       width=args.size, height=args.size)
    env.action_space.seed(args.seed)
    with tempfile.TemporaryDirectory() as tmp:
        single = usanet.LangNavEnv(args.env, width=args.size, height=args.size)
        single.generate_episodes(str(Path(tmp) / "eps.json.gz"), 4 * n, seed=args.seed)
        episodes = usanet.read_episodes(Path(tmp) / "eps.json.gz")["episodes"]
        single.close()
    env.reset(seed=args.seed)
    vector_steps = max(1, args.steps // n)
    samples = [{"env_steps": 0, "rss_mib": rss_mib(), "secs": 0.0, "what": "start"}]
    print(f"{args.env}: {n} envs at {args.size}x{args.size}, {vector_steps * n} env steps", flush=True)
    print(f"start: RSS {samples[0]['rss_mib']:.1f} MiB", flush=True)
    t0 = time.perf_counter()
    episodes_done, resets = 0, 0
    tenth = max(1, vector_steps // 10)
    for k in range(1, vector_steps + 1):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        episodes_done += int(np.sum(terminated | truncated))
        if k % args.reset_every == 0:
            resets += 1
            if resets % 2:
                start = (resets * n) % len(episodes)
                chosen = [episodes[(start + i) % len(episodes)] for i in range(n)]
                env.reset(options={"episodes": chosen})
            else:
                env.reset(seed=args.seed + k)
        if k % tenth == 0 or k == vector_steps:
            what = "warm-up" if k == tenth else ("end" if k == vector_steps else "")
            s = {"env_steps": k * n, "rss_mib": rss_mib(), "secs": time.perf_counter() - t0, "what": what}
            samples.append(s)
            print(f"{s['env_steps']:>9d} env steps  {s['secs']:7.0f} s  RSS {s['rss_mib']:7.1f} MiB  {what}",
                  flush=True)
    env.close()
    secs = time.perf_counter() - t0
    warm = next(s for s in samples if s["what"] == "warm-up")
    summary = {
        "env": args.env,
        "num_envs": n,
        "size": args.size,
        "env_steps": vector_steps * n,
        "episodes_ended": episodes_done,
        "explicit_resets": resets,
        "secs": secs,
        "env_steps_per_s": vector_steps * n / secs,
        "rss_start_mib": samples[0]["rss_mib"],
        "rss_warmup_mib": warm["rss_mib"],
        "rss_end_mib": samples[-1]["rss_mib"],
        "rss_max_mib": max(s["rss_mib"] for s in samples),
        "samples": samples,
    }
    print(json.dumps({k: v for k, v in summary.items() if k != "samples"}, indent=1))
    if args.out:
        args.out.write_text(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
