"""A CleanRL-style PPO loop (one file, torch, discrete actions) over the Rust vector env in
gymnasium's SAME_STEP autoreset mode, on the easy task of ``train_ppo.py``.

Run with: python python/examples/cleanrl_ppo.py [--timesteps 450000] [--out runs/cleanrl]
Needs:    torch (pip install "./python[sb3]" brings it; or pip install torch)
CI runs:  nothing (the SB3 example is CI's torch smoke test); a short run:
          python python/examples/cleanrl_ppo.py --timesteps 2048 --pool 400 --eval-episodes 8

SAME_STEP is what CleanRL's loop assumes: the step that ends an episode returns the next
episode's first observation, so ``next_done`` marks a boundary and no transition is an ignored
reset step. Truncated episodes bootstrap from ``infos["final_obs"]`` (reward += gamma V(final)).
Task, episode sets, observation (pose, MiniLM goal embedding, 4x4 min-pooled depth) and the
held-out evaluation are ``train_ppo.py``'s (imported from it). The output folder gets
``curve.json``: held-out success of the greedy policy along training and the random policy's.
The documented run (the defaults; ``docs/cleanrl_ppo_curve.json``, BENCHMARKS.md): held-out
success 0.00 -> 0.34 (0.37 at its best evaluation) in 450k env steps, 4.5 min on 2 shared cores.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from torch import nn
from torch.distributions import Categorical

sys.path.insert(0, str(Path(__file__).resolve().parent))
from train_ppo import GOALS, flat_obs, make_episode_sets, evaluate  # noqa: E402

import usanet  # noqa: E402


class RunningNorm:
    """Running mean and variance of observations (as gymnasium's NormalizeObservation)."""

    def __init__(self, dim: int) -> None:
        self.mean, self.var, self.count = np.zeros(dim), np.ones(dim), 1e-4

    def update(self, x: np.ndarray) -> None:
        m, v, n = x.mean(0), x.var(0), x.shape[0]
        delta, total = m - self.mean, self.count + n
        self.mean = self.mean + delta * n / total
        self.var = (self.var * self.count + v * n + delta**2 * self.count * n / total) / total
        self.count = total

    def __call__(self, x: np.ndarray) -> torch.Tensor:
        z = (x - self.mean) / np.sqrt(self.var + 1e-8)
        return torch.as_tensor(np.clip(z, -10, 10), dtype=torch.float32)


def layer(i: int, o: int, std: float = np.sqrt(2)) -> nn.Linear:
    lin = nn.Linear(i, o)
    nn.init.orthogonal_(lin.weight, std)
    nn.init.constant_(lin.bias, 0.0)
    return lin


class Agent(nn.Module):
    def __init__(self, dim: int, actions: int = 4) -> None:
        super().__init__()
        self.critic = nn.Sequential(layer(dim, 128), nn.Tanh(), layer(128, 128), nn.Tanh(), layer(128, 1, 1.0))
        self.actor = nn.Sequential(layer(dim, 128), nn.Tanh(), layer(128, 128), nn.Tanh(), layer(128, actions, 0.01))

    def value(self, x: torch.Tensor) -> torch.Tensor:
        return self.critic(x).squeeze(-1)

    def act(self, x: torch.Tensor, action=None):
        dist = Categorical(logits=self.actor(x))
        if action is None:
            action = dist.sample()
        return action, dist.log_prob(action), dist.entropy(), self.value(x)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--timesteps", type=int, default=450_000)
    p.add_argument("--num-envs", type=int, default=8)
    p.add_argument("--num-steps", type=int, default=128)
    p.add_argument("--size", type=int, default=16)
    p.add_argument("--pool", type=int, default=20000)
    p.add_argument("--max-distance", type=float, default=3.0)
    p.add_argument("--eval-episodes", type=int, default=100)
    p.add_argument("--eval-every", type=int, default=50_000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("runs/cleanrl"))
    args = p.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(args.seed)
    torch.set_num_threads(1)
    gamma, lam, clip, epochs, minibatches = 0.99, 0.95, 0.2, 4, 4

    spec, _, eval_episodes = make_episode_sets(args.size, GOALS, args.max_distance, args.eval_episodes,
                                               args.pool, args.out)
    envs = usanet.LangNavVectorEnv(num_envs=args.num_envs, env_id=str(spec), width=args.size,
                                   height=args.size, autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
    max_depth = float(envs.single_observation_space["depth"].high.max())
    n, t_len = args.num_envs, args.num_steps
    obs_np = flat_obs(envs.reset(seed=args.seed)[0], max_depth)
    dim = obs_np.shape[1]
    norm = RunningNorm(dim)
    agent = Agent(dim)
    optim = torch.optim.Adam(agent.parameters(), lr=3e-4, eps=1e-5)
    buf_obs = np.zeros((t_len, n, dim), np.float32)
    buf_act = torch.zeros((t_len, n), dtype=torch.long)
    buf_logp, buf_val = torch.zeros((t_len, n)), torch.zeros((t_len, n))
    buf_rew, buf_done = torch.zeros((t_len, n)), torch.zeros((t_len, n))
    next_done = torch.zeros(n)
    rng = np.random.default_rng(args.seed)

    def greedy(x: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return agent.actor(norm(x)).argmax(-1).numpy().astype(np.int64)

    def random_policy(x: np.ndarray) -> np.ndarray:
        return rng.integers(0, 4, size=x.shape[0])

    random_success = evaluate(spec, eval_episodes, args.size, random_policy)
    curve = [{"env_steps": 0, "success_greedy": evaluate(spec, eval_episodes, args.size, greedy)}]
    print(f"random policy: success {random_success:.3f}; untrained: {curve[0]['success_greedy']:.3f}", flush=True)
    steps, next_eval, t0 = 0, args.eval_every, time.perf_counter()
    updates = max(1, args.timesteps // (n * t_len))
    for update in range(updates):
        for g in optim.param_groups:
            g["lr"] = 3e-4 * (1.0 - update / updates)
        for t in range(t_len):
            norm.update(obs_np)
            buf_obs[t] = obs_np
            buf_done[t] = next_done
            with torch.no_grad():
                action, logp, _, value = agent.act(norm(obs_np))
            buf_act[t], buf_logp[t], buf_val[t] = action, logp, value
            obs, reward, term, trunc, infos = envs.step(action.numpy())
            reward = torch.as_tensor(reward, dtype=torch.float32)
            # Truncated, not terminated: bootstrap from the ended episode's last observation.
            for i in np.flatnonzero(trunc & ~term):
                last = flat_obs({k: np.asarray(v)[None] for k, v in infos["final_obs"][i].items()}, max_depth)
                with torch.no_grad():
                    reward[i] += gamma * agent.value(norm(last))[0]
            buf_rew[t] = reward
            obs_np = flat_obs(obs, max_depth)
            next_done = torch.as_tensor(term | trunc, dtype=torch.float32)
        steps += n * t_len
        with torch.no_grad():
            next_value = agent.value(norm(obs_np))
            adv = torch.zeros((t_len, n))
            last = torch.zeros(n)
            for t in reversed(range(t_len)):
                not_done = 1.0 - (next_done if t == t_len - 1 else buf_done[t + 1])
                nv = next_value if t == t_len - 1 else buf_val[t + 1]
                delta = buf_rew[t] + gamma * nv * not_done - buf_val[t]
                last = delta + gamma * lam * not_done * last
                adv[t] = last
            ret = adv + buf_val
        b_obs = norm(buf_obs.reshape(-1, dim))
        b_act, b_logp = buf_act.reshape(-1), buf_logp.reshape(-1)
        b_adv, b_ret = adv.reshape(-1), ret.reshape(-1)
        size = n * t_len
        for _ in range(epochs):
            perm = torch.randperm(size)
            for mb in perm.split(size // minibatches):
                _, logp, ent, value = agent.act(b_obs[mb], b_act[mb])
                ratio = (logp - b_logp[mb]).exp()
                a = b_adv[mb]
                a = (a - a.mean()) / (a.std() + 1e-8)
                pg = torch.max(-a * ratio, -a * ratio.clamp(1 - clip, 1 + clip)).mean()
                loss = pg + 0.5 * ((value - b_ret[mb]) ** 2).mean() - 0.01 * ent.mean()
                optim.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), 0.5)
                optim.step()
        if steps >= next_eval or update == updates - 1:
            next_eval += args.eval_every
            s = evaluate(spec, eval_episodes, args.size, greedy)
            curve.append({"env_steps": steps, "success_greedy": s})
            print(f"{steps:8d} env steps {time.perf_counter() - t0:7.0f} s  success greedy {s:.3f}", flush=True)
    summary = {"timesteps": steps, "random_success": random_success, "curve": curve,
               "eval_episodes": len(eval_episodes), "seconds": time.perf_counter() - t0}
    (args.out / "curve.json").write_text(json.dumps(summary, indent=2) + "\n")


if __name__ == "__main__":
    main()
