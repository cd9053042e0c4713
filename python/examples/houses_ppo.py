"""PPO on the train houses of ``usanet/LangNavHouses-v0``, measured on held-out episodes of
train houses and on unseen test houses, for each goal split (the generalisation gap).

Run with: usanet episodes houses --split test --out episodes/
          python python/examples/houses_ppo.py --test-episodes episodes/ --out runs/houses_ppo
Needs:    torch (pip install "./python[sb3]" brings it; or pip install torch)
CI runs:  a smoke run (.ci/run: 512 steps, 2 train houses, 2 test houses)

The task is the easy setting of ``cleanrl_ppo.py`` over many houses: starts 1-3 m (geodesic)
from the goal region, 40 steps at most. Training episodes are drawn in ``--train-houses``
train houses (``env.generate_episodes`` in each; unseen goal categories never occur there)
and walked by the training envs (``[task] episodes_file``); the test episodes are the
``easy`` ones of ``usanet episodes houses --split test``. The policy sees the pose, the MiniLM
goal embedding, a 4x4 min-pooled depth image and a 4x4 pooled mask of the pixels whose
``class`` observation is the goal's category (class ids are the generator's, the same in
every house). Writes ``results.json`` (success with 95 % Wilson intervals of PPO and of the
uniform random policy on each evaluation set) and the learning curve.
"""

from __future__ import annotations

import argparse
import gzip
import json
import math
import re
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from torch import nn

sys.path.insert(0, str(Path(__file__).resolve().parent))
from cleanrl_ppo import Agent, RunningNorm  # noqa: E402
from train_ppo import flat_obs  # noqa: E402

import usanet  # noqa: E402

POOL = 4


def wilson(k: int, n: int, z: float = 1.96) -> list[float]:
    if n == 0:
        return [0.0, 0.0]
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return [max(0.0, c - h), min(1.0, c + h)]


class Features:
    """Flat observations: :func:`train_ppo.flat_obs` and the pooled goal-category mask."""

    def __init__(self, max_depth: float) -> None:
        self.max_depth = max_depth
        self.ids = {label: i for i, label in usanet.LangNavEnv(
            "LangNavHouses-v0", split="test", width=8, height=8).class_labels.items()}

    def __call__(self, obs: dict, labels) -> np.ndarray:
        cls = np.asarray(obs["class"])[..., 0]
        n, h, w = cls.shape
        goal = np.array([self.ids.get(str(l).split("|")[0], -1) for l in labels])[:, None, None]
        mask = (cls == goal).astype(np.float32)
        ph, pw = h // POOL, w // POOL
        pooled = mask[:, : ph * POOL, : pw * POOL].reshape(n, POOL, ph, POOL, pw).mean((2, 4))
        return np.concatenate([flat_obs(obs, self.max_depth), pooled.reshape(n, -1)], axis=1)


def near_spec(folder: Path, max_steps: int) -> Path:
    """An env file of the houses spec with the ``class`` observation, ``max_steps`` steps and
    the training set ``train.json.gz``."""
    text = (usanet.shipped_envs_dir() / "LangNavHouses-v0.toml").read_text()
    text = text.replace('id = "LangNavHouses-v0"', 'id = "LangNavHousesNear-v0"')
    text = re.sub(r"max_episode_steps = \d+", f"max_episode_steps = {max_steps}", text)
    text = text.replace("[sensor]\n", "[sensor]\nclass = true\n")
    text = text.replace("[task]\n", '[task]\nepisodes_file = "train.json.gz"\n')
    if "[expert]" not in text:  # the exact-scene expert (no USA-Net map per house)
        text += '\n[expert]\nsource = "ground_truth"\n'
    # Every training house stays built (some 11 MB each).
    text = re.sub(r"cache_houses = \d+", "cache_houses = 64", text)
    path = folder / "LangNavHousesNear-v0.toml"
    path.write_text(text)
    return path


def near(episodes: list, lo: float, hi: float) -> list:
    return [e for e in episodes if lo <= (e["info"].get("geodesic_distance") or 0.0) <= hi]


def train_episodes(folder: Path, houses: int, per_house: int, size: int, hi: float, held_out: int):
    """Episodes 1..hi m from the goal in the first ``houses`` train houses: the training set
    (written to ``train.json.gz``) and ``held_out`` others of the same houses."""
    env = usanet.LangNavEnv("LangNavHouses-v0", split="train", width=size, height=size)
    keep, goals = [], {}
    for k, house in enumerate(usanet.split_houses("train", count=houses)):
        env.reset(seed=k, options={"scene": house})
        path = folder / "pool.json.gz"
        env.generate_episodes(str(path), per_house, seed=1000 * k)
        data = usanet.read_episodes(path)
        keep += near(data["episodes"], 1.0, hi)
        goals.update(data["goals_by_category"])
    env.close()
    rng = np.random.default_rng(0)
    order = rng.permutation(len(keep))
    evaluation = [keep[i] for i in order[:held_out]]
    train = [keep[i] for i in sorted(order[held_out:])]  # by house: few switches
    with gzip.open(folder / "train.json.gz", "wt") as f:
        json.dump({"episodes": train, "goals_by_category": goals}, f)
    return train, evaluation


def evaluate(spec: Path, episodes: list, size: int, feats: Features, act, num_envs: int = 8) -> int:
    """Successes of ``act(features) -> actions`` on ``episodes`` (each episode's first end)."""
    vec = usanet.LangNavVectorEnv(num_envs=num_envs, env_id=str(spec), width=size, height=size)
    wins = 0
    for start in range(0, len(episodes), num_envs):
        chunk = episodes[start:start + num_envs]
        chunk = chunk + [chunk[-1]] * (num_envs - len(chunk))
        obs, info = vec.reset(options={"episodes": chunk})
        labels = info["goal_label"]
        done = np.zeros(num_envs, bool)
        success = np.zeros(num_envs, bool)
        while not done.all():
            obs, _, term, trunc, info = vec.step(act(feats(obs, labels)))
            ended = (term | trunc) & ~done
            success |= ended & np.asarray(info["success"], bool)
            done |= ended
            labels = info["goal_label"]
        wins += int(success[: len(episodes) - start].sum())
    vec.close()
    return wins


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--timesteps", type=int, default=300_000)
    p.add_argument("--num-envs", type=int, default=8)
    p.add_argument("--num-steps", type=int, default=128)
    p.add_argument("--size", type=int, default=16)
    p.add_argument("--train-houses", type=int, default=40)
    p.add_argument("--per-house", type=int, default=150, help="episodes drawn per train house")
    p.add_argument("--max-distance", type=float, default=3.0)
    p.add_argument("--max-steps", type=int, default=40)
    p.add_argument("--eval-episodes", type=int, default=100)
    p.add_argument("--eval-every", type=int, default=100_000)
    p.add_argument("--test-episodes", type=Path, default=None,
                   help="folder of usanet episodes houses --split test (test_<goal split>.json.gz)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("runs/houses_ppo"))
    args = p.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(args.seed)
    torch.set_num_threads(1)
    gamma, lam, clip, epochs, minibatches = 0.99, 0.95, 0.2, 4, 4
    t0 = time.perf_counter()
    spec = near_spec(args.out, args.max_steps)
    train, held = train_episodes(args.out, args.train_houses, args.per_house, args.size, args.max_distance,
                                 args.eval_episodes)
    sets = {"train houses (held-out episodes)": held}
    if args.test_episodes is not None:
        for goal in ("seen", "synonyms", "unseen"):
            path = args.test_episodes / f"test_{goal}.json.gz"
            if path.exists():
                eps = [e for e in usanet.read_episodes(path)["episodes"]
                       if e["info"].get("difficulty") == "easy"]
                sets[f"test houses, {goal}"] = near(eps, 1.0, args.max_distance)[: args.eval_episodes]
    print(f"{len(train)} training episodes in {args.train_houses} train houses; evaluation sets "
          f"{ {k: len(v) for k, v in sets.items()} } ({time.perf_counter() - t0:.0f} s)", flush=True)
    envs = usanet.LangNavVectorEnv(num_envs=args.num_envs, env_id=str(spec), width=args.size,
                                   height=args.size, autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
    max_depth = float(envs.single_observation_space["depth"].high.max())
    feats = Features(max_depth)
    n, t_len = args.num_envs, args.num_steps
    obs, info = envs.reset(seed=args.seed)
    obs_np = feats(obs, info["goal_label"])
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

    held_spec = spec
    curve = []
    steps, next_eval = 0, args.eval_every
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
            for i in np.flatnonzero(trunc & ~term):
                last_obs = {k: np.asarray(v)[None] for k, v in infos["final_obs"][i].items()}
                last = feats(last_obs, [infos["final_info"]["goal_label"][i]])
                with torch.no_grad():
                    reward[i] += gamma * agent.value(norm(last))[0]
            buf_rew[t] = reward
            obs_np = feats(obs, infos["goal_label"])
            next_done = torch.as_tensor(term | trunc, dtype=torch.float32)
        steps += n * t_len
        with torch.no_grad():
            next_value = agent.value(norm(obs_np))
            adv = torch.zeros((t_len, n))
            last_adv = torch.zeros(n)
            for t in reversed(range(t_len)):
                not_done = 1.0 - (next_done if t == t_len - 1 else buf_done[t + 1])
                nv = next_value if t == t_len - 1 else buf_val[t + 1]
                delta = buf_rew[t] + gamma * nv * not_done - buf_val[t]
                last_adv = delta + gamma * lam * not_done * last_adv
                adv[t] = last_adv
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
            k = evaluate(held_spec, held, args.size, feats, greedy)
            curve.append({"env_steps": steps, "success_train_houses": k / max(1, len(held))})
            print(f"{steps:8d} env steps {time.perf_counter() - t0:7.0f} s  held-out train-house success "
                  f"{k / max(1, len(held)):.3f}", flush=True)
    envs.close()
    results = {}
    for name, eps in sets.items():
        row = {"episodes": len(eps)}
        for policy, act in (("ppo", greedy), ("random", random_policy)):
            k = evaluate(held_spec, eps, args.size, feats, act)
            row[policy] = {"success": k / max(1, len(eps)), "ci95": wilson(k, len(eps))}
        results[name] = row
        print(f"{name}: {row}", flush=True)
    summary = {"timesteps": steps, "curve": curve, "results": results, "train_episodes": len(train),
               "train_houses": args.train_houses, "seconds": time.perf_counter() - t0}
    (args.out / "results.json").write_text(json.dumps(summary, indent=2) + "\n")


if __name__ == "__main__":
    main()
