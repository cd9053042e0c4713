"""Train Stable-Baselines3 PPO on the native Rust vector env through ``usanet.sb3``.

Run with: python python/examples/train_sb3_ppo.py [--env usanet/LangNav-v0] [--timesteps 20000]
          [--n-envs 4] [--size 64] [--out runs/sb3]
Needs:    pip install "./python[sb3]"   (stable-baselines3, which pulls torch: ~2.5 min and ~6 GB
          with the CUDA wheels PyPI serves; a CPU-only torch wheel, where your index offers one,
          is much smaller)
CI runs:  python python/examples/train_sb3_ppo.py --timesteps 128 --n-envs 2 --size 64 --n-epochs 1
          --eval-episodes 2 --max-episode-steps 20 --out DIR
          (a smoke test: nothing is learnt in a few hundred steps)

``usanet.sb3.make_vec_env`` gives an SB3 ``VecEnv`` over ``LangNavVectorEnv`` in gymnasium's
``SAME_STEP`` autoreset mode (SB3's ``terminal_observation`` convention: no transition is an
ignored reset step), with depth as a uint8 image so that ``MultiInputPolicy`` puts RGB and
depth through CNNs instead of flattening them, and episode statistics from ``VecMonitor``.
The output folder gets ``summary.json``: timesteps, training steps/s, the trained policy's and
a random policy's mean return and success over ``--eval-episodes`` episodes.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from stable_baselines3 import PPO

from usanet.sb3 import make_vec_env


def evaluate(env, episodes: int, policy=None, seed: int = 0) -> dict:
    """Mean return and success of ``policy`` (``None``: uniform random actions) over the first
    ``episodes`` episodes to end, ``env.num_envs`` at a time."""
    env.seed(seed)
    obs = env.reset()
    env.action_space.seed(seed)
    returns, successes = [], []
    running = np.zeros(env.num_envs)
    while len(returns) < episodes:
        if policy is None:
            actions = np.stack([env.action_space.sample() for _ in range(env.num_envs)])
        else:
            actions, _ = policy.predict(obs, deterministic=True)
        obs, rewards, dones, infos = env.step(actions)
        running += rewards
        for i in np.flatnonzero(dones):
            returns.append(float(running[i]))
            successes.append(bool(infos[i]["success"]))
            running[i] = 0.0
    return {"episodes": episodes, "mean_return": float(np.mean(returns[:episodes])),
            "success_rate": float(np.mean(successes[:episodes]))}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--env", default="usanet/LangNav-v0")
    p.add_argument("--timesteps", type=int, default=20_000)
    p.add_argument("--n-envs", type=int, default=4)
    p.add_argument("--size", type=int, default=64, help="image width and height (SB3's CNN needs >= 36)")
    p.add_argument("--max-episode-steps", type=int, default=100)
    p.add_argument("--n-epochs", type=int, default=10, help="PPO epochs per rollout")
    p.add_argument("--eval-episodes", type=int, default=8)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("runs/sb3"))
    args = p.parse_args()

    kwargs = {"width": args.size, "height": args.size, "max_episode_steps": args.max_episode_steps}
    env = make_vec_env(args.env, args.n_envs, seed=args.seed, **kwargs)
    n_steps = max(16, min(128, args.timesteps // args.n_envs))
    model = PPO("MultiInputPolicy", env, n_steps=n_steps, batch_size=min(64, n_steps * args.n_envs),
                n_epochs=args.n_epochs, seed=args.seed, device="cpu", verbose=0)
    params = sum(p.numel() for p in model.policy.parameters())
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.timesteps)
    train_s = time.perf_counter() - t0
    evaluation = make_vec_env(args.env, args.n_envs, monitor=False, **kwargs)
    summary = {
        "env": args.env,
        "timesteps": int(model.num_timesteps),
        "n_envs": args.n_envs,
        "size": args.size,
        "policy_parameters": int(params),
        "train_steps_per_s": model.num_timesteps / train_s,
        "ppo": evaluate(evaluation, args.eval_episodes, model, seed=10_000),
        "random": evaluate(evaluation, args.eval_episodes, None, seed=10_000),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
