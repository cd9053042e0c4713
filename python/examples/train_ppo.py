"""Train a PPO policy (skrl, JAX backend: CPU-only, no torch) on nearby language goals in the
shipped apartment, and compare its success rate with the random policy's on a fixed episode set.

Run with: python python/examples/train_ppo.py [--timesteps 300000] [--out runs/ppo]
          [--plot docs/ppo_learning_curve.png]
Needs:    pip install "./python[train]"   (skrl[jax] and matplotlib; or pip install "skrl[jax]" matplotlib)
CI runs:  python python/examples/train_ppo.py --timesteps 512 --eval-every 256 --eval-episodes 8
          --pool 400 --out DIR   (a smoke test: a few hundred steps, nothing learnt yet)

The task (an easy setting of ``usanet/LangNav-v0``, so that a CPU run of ~15 minutes learns;
BENCHMARKS.md has the documented run: held-out success 0.52 against the random policy's 0.00):
episodes of a few goal categories (``--goals``) that start 1 to ``--max-distance`` m (geodesic)
from the goal region, 40 steps at most, Habitat's discrete actions (stop, forward 0.25 m, turn
30 degrees left / right), success = stop within 1 m of the goal object. Episodes are drawn once
with ``LangNavEnv.generate_episodes`` and split: the training env walks the training set (its
env file names it, ``[task] episodes_file``), the evaluation replays the held-out set through
the Rust vector env (``reset(options={"episodes": [...]})``), ``num_envs`` at a time.

Observation given to the networks (flattened, float32): the pose ``[x, y, sin yaw, cos yaw]``,
the MiniLM goal embedding (384) and the depth image min-pooled to 4x4 (metres / max range).

The output folder gets ``curve.json`` (success rates along training, the random baseline, the
settings) and, with ``--plot``, the learning-curve PNG.
"""

from __future__ import annotations

import argparse
import gzip
import json
import os
import re
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import usanet

GOALS = ("refrigerator", "sofa", "bed", "toilet")
DEPTH_POOL = 4


def flat_obs(obs: dict, max_depth: float) -> np.ndarray:
    """Batched dict observations -> ``(n, 4 + 384 + DEPTH_POOL**2)`` float32."""
    pose = np.asarray(obs["pose"], np.float32)
    n = pose.shape[0]
    depth = np.asarray(obs["depth"], np.float32)[..., 0]
    h, w = depth.shape[1:]
    # Invalid depth (0) counts as far away; min-pool to DEPTH_POOL x DEPTH_POOL.
    depth = np.where(depth > 0, depth, max_depth)
    ph, pw = h // DEPTH_POOL, w // DEPTH_POOL
    pooled = depth[:, : ph * DEPTH_POOL, : pw * DEPTH_POOL].reshape(n, DEPTH_POOL, ph, DEPTH_POOL, pw).min((2, 4))
    return np.concatenate(
        [
            pose[:, :2] / 5.0,
            np.sin(pose[:, 2:3]),
            np.cos(pose[:, 2:3]),
            np.asarray(obs["goal"], np.float32),
            pooled.reshape(n, -1) / max_depth,
        ],
        axis=1,
    ).astype(np.float32)


class FlatObservation(gym.vector.VectorWrapper):
    """A vector env's dict observations as the flat vectors of :func:`flat_obs` (a plain
    ``VectorWrapper``: gymnasium's observation wrappers refuse ``SAME_STEP`` envs, whose
    ``final_obs`` they would leave untransformed; skrl does not read it)."""

    def __init__(self, env: gym.vector.VectorEnv) -> None:
        super().__init__(env)
        self.max_depth = float(env.single_observation_space["depth"].high.max())
        sample = {k: v[None] for k, v in env.single_observation_space.sample().items()}
        dim = flat_obs(sample, self.max_depth).shape[1]
        self.single_observation_space = gym.spaces.Box(-np.inf, np.inf, (dim,), np.float32)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, env.num_envs)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return flat_obs(obs, self.max_depth), info

    def step(self, actions):
        obs, reward, terminated, truncated, info = self.env.step(actions)
        return flat_obs(obs, self.max_depth), reward, terminated, truncated, info


def make_episode_sets(size: int, goals: tuple, max_distance: float, eval_count: int, pool: int,
                      folder: Path) -> tuple[Path, list, list]:
    """Draws ``pool`` episodes, keeps those of ``goals`` that start 1..max_distance m from the
    goal region, writes the training part next to an env file that walks it; returns that
    env file, the training and the held-out evaluation episodes."""
    env = usanet.LangNavEnv("LangNav-v0", width=size, height=size)
    env.generate_episodes(str(folder / "pool.json.gz"), pool, seed=1000)
    data = usanet.read_episodes(folder / "pool.json.gz")
    keep = [
        e for e in data["episodes"]
        if e["object_category"] in goals and 1.0 <= e["info"]["geodesic_distance"] <= max_distance
    ]
    if len(keep) < eval_count + 8:
        raise SystemExit(f"only {len(keep)} episodes fit the task: draw more (--pool) or widen it")
    evaluation, train = keep[:eval_count], keep[eval_count:]
    with gzip.open(folder / "train.json.gz", "wt") as f:
        json.dump({**data, "episodes": train}, f)
    spec = (usanet.shipped_envs_dir() / "LangNav-v0.toml").read_text()
    spec = spec.replace('path = "../assets/', f'path = "{usanet.shipped_assets_dir()}/')
    spec = spec.replace('id = "LangNav-v0"', 'id = "LangNavNear-v0"')
    spec = re.sub(r"max_episode_steps = \d+", "max_episode_steps = 40", spec)
    spec = spec.replace("[task]\n", '[task]\nepisodes_file = "train.json.gz"\n')
    (folder / "LangNavNear-v0.toml").write_text(spec)
    print(f"episodes: {len(train)} for training, {len(evaluation)} held out for evaluation "
          f"(of {pool} drawn; goals {', '.join(goals)}; 1-{max_distance} m)", flush=True)
    return folder / "LangNavNear-v0.toml", train, evaluation


def evaluate(spec: Path, episodes: list, size: int, act, num_envs: int = 16) -> float:
    """Success rate of ``act(flat_obs) -> actions`` on ``episodes``, replayed ``num_envs`` at a
    time in the Rust vector env (each episode's first end counts)."""
    vec = usanet.LangNavVectorEnv(num_envs=num_envs, env_id=str(spec), width=size, height=size)
    max_depth = float(vec.single_observation_space["depth"].high.max())
    wins = 0
    for start in range(0, len(episodes), num_envs):
        chunk = episodes[start:start + num_envs]
        chunk = chunk + [chunk[-1]] * (num_envs - len(chunk))  # padding, not counted
        obs, _ = vec.reset(options={"episodes": chunk})
        done = np.zeros(num_envs, bool)
        success = np.zeros(num_envs, bool)
        while not done.all():
            obs, _, term, trunc, info = vec.step(act(flat_obs(obs, max_depth)))
            ended = (term | trunc) & ~done
            success |= ended & np.asarray(info["success"], bool)
            done |= ended
        wins += int(success[: len(episodes) - start].sum())
    vec.close()
    return wins / len(episodes)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--timesteps", type=int, default=300_000, help="env steps of training in all")
    ap.add_argument("--num-envs", type=int, default=8)
    ap.add_argument("--size", type=int, default=16, help="camera width = height, pixels")
    ap.add_argument("--goals", nargs="+", default=list(GOALS))
    ap.add_argument("--max-distance", type=float, default=3.0, help="farthest start from the goal region, m")
    ap.add_argument("--pool", type=int, default=20000, help="episodes drawn before filtering")
    ap.add_argument("--eval-episodes", type=int, default=100)
    ap.add_argument("--eval-every", type=int, default=25_000, help="env steps between evaluations")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("runs/ppo"))
    ap.add_argument("--plot", type=Path, default=None, help="learning-curve PNG")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    import flax.linen as nn
    import jax
    from skrl import config
    from skrl.agents.jax.ppo import PPO, PPO_CFG
    from skrl.envs.wrappers.jax import wrap_env
    from skrl.memories.jax import RandomMemory
    from skrl.models.jax import CategoricalMixin, DeterministicMixin, Model
    from skrl.resources.preprocessors.jax import RunningStandardScaler
    from skrl.trainers.jax import SequentialTrainerCfg
    from skrl.utils import set_seed

    config.jax.backend = "numpy"
    config.jax.device = "cpu"
    set_seed(args.seed)
    t_start = time.perf_counter()
    spec, train_episodes, eval_episodes = make_episode_sets(args.size, tuple(args.goals), args.max_distance,
                                            args.eval_episodes, args.pool, args.out)

    # skrl records (obs, action, reward, next_obs, done) and expects the reset to happen in the
    # same step as the end: the Rust vector env in gymnasium's SAME_STEP autoreset mode (what a
    # SyncVectorEnv of single envs gives in that mode, python/tests/test_autoreset.py), its
    # observations flattened by a vector wrapper.
    train_env = FlatObservation(usanet.LangNavVectorEnv(
        num_envs=args.num_envs, env_id=str(spec), width=args.size, height=args.size,
        autoreset_mode=gym.vector.AutoresetMode.SAME_STEP))
    env = wrap_env(train_env, wrapper="gymnasium")

    class Policy(CategoricalMixin, Model):
        def __init__(self, observation_space, state_space, action_space, device, **kwargs):
            Model.__init__(self, observation_space=observation_space, state_space=state_space,
                           action_space=action_space, device=device, **kwargs)
            CategoricalMixin.__init__(self, unnormalized_log_prob=True)

        @nn.compact
        def __call__(self, inputs, role):
            x = nn.tanh(nn.Dense(128)(inputs["observations"]))
            x = nn.tanh(nn.Dense(128)(x))
            return nn.Dense(self.num_actions)(x), {}

    class Value(DeterministicMixin, Model):
        def __init__(self, observation_space, state_space, action_space, device, **kwargs):
            Model.__init__(self, observation_space=observation_space, state_space=state_space,
                           action_space=action_space, device=device, **kwargs)
            DeterministicMixin.__init__(self)

        @nn.compact
        def __call__(self, inputs, role):
            x = nn.tanh(nn.Dense(128)(inputs["observations"]))
            x = nn.tanh(nn.Dense(128)(x))
            return nn.Dense(1)(x), {}

    device = env.device
    rollouts = 128
    memory = RandomMemory(memory_size=rollouts, num_envs=env.num_envs, device=device)
    models = {
        "policy": Policy(env.observation_space, env.state_space, env.action_space, device),
        "value": Value(env.observation_space, env.state_space, env.action_space, device),
    }
    for role, model in models.items():
        model.init_state_dict(role=role)
    cfg = PPO_CFG()
    cfg.rollouts = rollouts
    cfg.learning_epochs = 4
    cfg.mini_batches = 4
    cfg.discount_factor = 0.99
    cfg.gae_lambda = 0.95
    cfg.learning_rate = 3e-4
    cfg.entropy_loss_scale = 0.01
    cfg.value_loss_scale = 0.5
    cfg.observation_preprocessor = RunningStandardScaler
    cfg.observation_preprocessor_kwargs = {"size": env.observation_space, "device": device}
    cfg.value_preprocessor = RunningStandardScaler
    cfg.value_preprocessor_kwargs = {"size": 1, "device": device}
    cfg.experiment.write_interval = 0
    cfg.experiment.checkpoint_interval = 0
    cfg.experiment.directory = str(args.out / "skrl")
    agent = PPO(models=models, memory=memory, cfg=cfg, observation_space=env.observation_space,
                state_space=env.state_space, action_space=env.action_space, device=device)
    agent.init(trainer_cfg=SequentialTrainerCfg(timesteps=max(1, args.timesteps // args.num_envs)))

    def ppo_act(greedy: bool):
        def act(x: np.ndarray) -> np.ndarray:
            # In evaluation mode the agent only samples (no value, no statistics update).
            actions, outputs = agent.act(x, None, timestep=0, timesteps=1)
            if greedy:
                return np.asarray(jax.device_get(outputs["net_output"])).argmax(-1).astype(np.int64)
            return np.asarray(jax.device_get(actions)).reshape(-1).astype(np.int64)
        return act

    rng = np.random.default_rng(args.seed)

    def random_act(x: np.ndarray) -> np.ndarray:
        return rng.integers(0, 4, size=x.shape[0])

    random_success = evaluate(spec, eval_episodes, args.size, random_act)
    print(f"random policy: success {random_success:.3f} on {len(eval_episodes)} held-out episodes", flush=True)
    curve = []

    def record(step: int) -> None:
        agent.enable_training_mode(False)
        greedy = evaluate(spec, eval_episodes, args.size, ppo_act(True))
        sampled = evaluate(spec, eval_episodes, args.size, ppo_act(False))
        agent.enable_training_mode(True)
        curve.append({"env_steps": step, "success_greedy": greedy, "success_sampled": sampled,
                      "secs": time.perf_counter() - t_start})
        print(f"{step:>8d} env steps  {curve[-1]['secs']:6.0f} s  success greedy {greedy:.3f}  "
              f"sampled {sampled:.3f}  (random {random_success:.3f})", flush=True)

    # The loop of skrl's SequentialTrainer.train(), with evaluations in between.
    iterations = max(1, args.timesteps // args.num_envs)
    eval_every = max(1, args.eval_every // args.num_envs)
    record(0)
    agent.enable_training_mode(True)
    observations, _ = env.reset()
    for t in range(iterations):
        agent.pre_interaction(timestep=t, timesteps=iterations)
        actions, _ = agent.act(observations, None, timestep=t, timesteps=iterations)
        next_observations, rewards, terminated, truncated, infos = env.step(actions)
        agent.record_transition(observations=observations, states=None, actions=actions, rewards=rewards,
                                next_observations=next_observations, next_states=None,
                                terminated=terminated, truncated=truncated, infos=infos,
                                timestep=t, timesteps=iterations)
        agent.post_interaction(timestep=t, timesteps=iterations)
        observations = next_observations
        if (t + 1) % eval_every == 0 and t + 1 < iterations:
            record((t + 1) * args.num_envs)
    record(iterations * args.num_envs)
    env.close()

    final = curve[-1]
    summary = {
        "task": {"goals": list(args.goals), "max_distance_m": args.max_distance, "max_episode_steps": 40,
                 "size": args.size, "train_episodes": len(train_episodes), "eval_episodes": len(eval_episodes)},
        "ppo": {"timesteps": iterations * args.num_envs, "num_envs": args.num_envs, "rollouts": rollouts,
                "learning_epochs": cfg.learning_epochs, "mini_batches": cfg.mini_batches,
                "learning_rate": cfg.learning_rate, "entropy_loss_scale": cfg.entropy_loss_scale},
        "random_success": random_success,
        "final": final,
        "curve": curve,
        "secs": time.perf_counter() - t_start,
        "seed": args.seed,
    }
    (args.out / "curve.json").write_text(json.dumps(summary, indent=1))
    print(f"PPO after {final['env_steps']} env steps: success greedy {final['success_greedy']:.3f}, "
          f"sampled {final['success_sampled']:.3f}; random {random_success:.3f} "
          f"({summary['secs']:.0f} s)", flush=True)
    if args.plot:
        plot(summary, args.plot)


def plot(summary: dict, path: Path) -> None:
    """The learning curve: held-out success along training, the random policy as a line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = [c["env_steps"] for c in summary["curve"]]
    fig, ax = plt.subplots(figsize=(6, 3.6), dpi=100)
    ax.plot(steps, [c["success_greedy"] for c in summary["curve"]], "o-", label="PPO (greedy)")
    ax.plot(steps, [c["success_sampled"] for c in summary["curve"]], "s--", label="PPO (sampled)")
    ax.axhline(summary["random_success"], color="grey", ls=":", label="random policy")
    ax.set_xlabel("training env steps")
    ax.set_ylabel("success rate (held-out set)")
    t = summary["task"]
    ax.set_title(f"LangNav-v0, {t['eval_episodes']} held-out episodes, starts <= {t['max_distance_m']:g} m",
                 fontsize=9)
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    print(f"learning curve: {path}")


if __name__ == "__main__":
    os.environ.setdefault("XLA_FLAGS", "--xla_force_host_platform_device_count=1")
    main()
