"""Expert demonstrations on train houses and a behaviour-cloning policy trained from them,
measured on unseen test houses beside ``houses_ppo.py``'s PPO.

Run with: python python/examples/houses_bc.py --test-episodes episodes/ --out runs/houses_bc
          (after houses_ppo.py, whose ``--ppo-out`` folder holds the training episodes)
Needs:    torch
CI runs:  a smoke run (.ci/run: 2 train houses, 2 epochs, 2 test houses)

``demos.json.gz`` (written first) holds one trajectory per training episode: the episode,
the expert's discrete actions and the true poses (observations are re-rendered on load by
replaying the actions from the episode's start, which is deterministic). The expert follows
``env.plan()`` (the env's expert planner on the exact scene): turn towards the path's next
point more than 0.2 m ahead unless within 20 degrees of it, else forward; stop within the
success distance. The policy, its observation (``houses_ppo.Features``) and the evaluation sets
are houses_ppo's; writes ``results.json``.
"""

from __future__ import annotations

import argparse
import gzip
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

sys.path.insert(0, str(Path(__file__).resolve().parent))
from houses_ppo import Features, evaluate, near, near_spec, train_episodes, wilson  # noqa: E402

import usanet  # noqa: E402


def expert_action(env, info) -> int:
    """The discrete action towards the expert's path (0 stop, 1 forward, 2 left, 3 right)."""
    if info["distance_to_goal_m"] <= 0.9:
        return 0
    path = env.unwrapped.plan()
    x, y, yaw = (float(v) for v in info["true_pose"])
    target = path[-1]
    for p in path:
        if math.hypot(p[0] - x, p[1] - y) > 0.2:
            target = p
            break
    turn = math.atan2(target[1] - y, target[0] - x) - yaw
    turn = math.atan2(math.sin(turn), math.cos(turn))
    if abs(turn) <= math.radians(20):
        return 1
    return 2 if turn > 0 else 3


def record(spec: Path, episodes: list, size: int, max_steps: int) -> list[dict]:
    env = usanet.LangNavEnv(str(spec), width=size, height=size)
    demos = []
    for ep in episodes:
        _, info = env.reset(options={"episode": ep})
        actions, poses = [], [list(map(float, info["true_pose"]))]
        for _ in range(max_steps):
            try:
                a = expert_action(env, info)
            except usanet.GoalError:
                a = 0
            _, _, term, trunc, info = env.step(a)
            actions.append(a)
            poses.append(list(map(float, info["true_pose"])))
            if term or trunc:
                break
        demos.append({"episode": ep, "actions": actions, "poses": poses, "success": bool(info["success"])})
    env.close()
    return demos


def replay_features(spec: Path, demos: list, size: int, num_envs: int = 8):
    """(features, actions) of every demonstration step, observations re-rendered by replay."""
    vec = usanet.LangNavVectorEnv(num_envs=num_envs, env_id=str(spec), width=size, height=size)
    feats = Features(float(vec.single_observation_space["depth"].high.max()))
    xs, ys = [], []
    for start in range(0, len(demos), num_envs):
        chunk = demos[start:start + num_envs]
        chunk = chunk + [chunk[-1]] * (num_envs - len(chunk))
        real = min(num_envs, len(demos) - start)
        obs, info = vec.reset(options={"episodes": [d["episode"] for d in chunk]})
        longest = max(len(d["actions"]) for d in chunk)
        for t in range(longest):
            f = feats(obs, info["goal_label"])
            acts = np.array([d["actions"][t] if t < len(d["actions"]) else 1 for d in chunk], np.int64)
            for i in range(real):
                if t < len(chunk[i]["actions"]):
                    xs.append(f[i])
                    ys.append(acts[i])
            if t == longest - 1:
                break
            live = [t + 1 < len(d["actions"]) for d in chunk]
            if not any(live):
                break
            obs, _, _, _, info = vec.step(acts)
    vec.close()
    return np.stack(xs).astype(np.float32), np.array(ys, np.int64), feats


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--size", type=int, default=16)
    p.add_argument("--train-houses", type=int, default=40)
    p.add_argument("--per-house", type=int, default=150)
    p.add_argument("--max-distance", type=float, default=3.0)
    p.add_argument("--max-steps", type=int, default=40)
    p.add_argument("--eval-episodes", type=int, default=100)
    p.add_argument("--epochs", type=int, default=30)
    p.add_argument("--test-episodes", type=Path, default=None)
    p.add_argument("--out", type=Path, default=Path("runs/houses_bc"))
    args = p.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(0)
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    spec = near_spec(args.out, args.max_steps)
    train, held = train_episodes(args.out, args.train_houses, args.per_house, args.size, args.max_distance,
                                 args.eval_episodes)
    demos = record(spec, train, args.size, args.max_steps)
    with gzip.open(args.out / "demos.json.gz", "wt") as f:
        json.dump({"demos": demos}, f)
    expert_success = sum(d["success"] for d in demos) / max(1, len(demos))
    print(f"{len(demos)} demonstrations, expert success {expert_success:.3f} ({time.perf_counter() - t0:.0f} s)",
          flush=True)
    x, y, feats = replay_features(spec, demos, args.size)
    mean, std = x.mean(0), x.std(0) + 1e-6
    net = nn.Sequential(nn.Linear(x.shape[1], 256), nn.Tanh(), nn.Linear(256, 256), nn.Tanh(), nn.Linear(256, 4))
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    xt, yt = torch.as_tensor((x - mean) / std), torch.as_tensor(y)
    for epoch in range(args.epochs):
        perm = torch.randperm(len(xt))
        for mb in perm.split(256):
            loss = nn.functional.cross_entropy(net(xt[mb]), yt[mb])
            opt.zero_grad()
            loss.backward()
            opt.step()
    print(f"{len(x)} steps, final loss {loss.item():.3f} ({time.perf_counter() - t0:.0f} s)", flush=True)

    def bc(f: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return net(torch.as_tensor((f - mean) / std)).argmax(-1).numpy().astype(np.int64)

    sets = {"train houses (held-out episodes)": held}
    if args.test_episodes is not None:
        for goal in ("seen", "synonyms", "unseen"):
            path = args.test_episodes / f"test_{goal}.json.gz"
            if path.exists():
                eps = [e for e in usanet.read_episodes(path)["episodes"] if e["info"].get("difficulty") == "easy"]
                sets[f"test houses, {goal}"] = near(eps, 1.0, args.max_distance)[: args.eval_episodes]
    results = {}
    for name, eps in sets.items():
        k = evaluate(spec, eps, args.size, feats, bc)
        results[name] = {"episodes": len(eps), "bc": {"success": k / max(1, len(eps)), "ci95": wilson(k, len(eps))}}
        print(f"{name}: {results[name]}", flush=True)
    summary = {"demonstrations": len(demos), "demo_steps": int(len(x)), "expert_success": expert_success,
               "results": results, "seconds": time.perf_counter() - t0}
    (args.out / "results.json").write_text(json.dumps(summary, indent=2) + "\n")


if __name__ == "__main__":
    main()
