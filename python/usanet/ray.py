"""A Ray recipe: rollouts and evaluation spread over Ray actors, each holding a Rust vector env.

Needs Ray (the optional group ``ray``: ``pip install "./python[ray]"`` or ``pip install ray``); nothing else in ``usanet`` imports this module.

    import ray, usanet.ray
    ray.init(num_cpus=2)
    pool = usanet.ray.VecEnvPool("usanet/LangNav-v0", num_workers=2, envs_per_worker=4,
                                 width=64, height=64)
    stats = pool.rollout(steps=1000)                 # per worker: env steps, episodes, successes
    rows = pool.evaluate(usanet.read_episodes("set.json.gz")["episodes"])  # one row per episode
    pool.close()

Worker ``w`` holds a :class:`usanet.LangNavVectorEnv` of ``envs_per_worker`` envs seeded
``seed + w * envs_per_worker + i``, so the pool's envs are those of one vector env of
``num_workers * envs_per_worker`` envs: with a policy that acts on the observation alone,
results do not depend on how the envs are split over workers. A policy
is any picklable callable ``policy(obs) -> actions`` on the batched dict observation of one
worker's vector env (``None``: uniform random actions, seeded per worker); it is shipped to the
workers with each call (Ray's cloudpickle, so lambdas and closures work).
"""

from __future__ import annotations

from typing import Any, Callable, Optional, Sequence

import numpy as np

Policy = Callable[[dict], Any]


def _ray():
    try:
        import ray
    except ImportError as e:  # pragma: no cover - depends on the install
        raise ImportError(
            "usanet.ray needs Ray: pip install 'ray>=2.40' (the optional group `ray` of python/pyproject.toml)"
        ) from e
    return ray


class VecEnvWorker:
    """The state of one Ray actor: a :class:`usanet.LangNavVectorEnv` and its own random
    actions (the pool wraps this class with ``ray.remote``; it also runs in-process, e.g. to
    check a pool against a local run)."""

    def __init__(self, env_id: str, num_envs: int, seed: int, env_kwargs: dict) -> None:
        import usanet

        self.env = usanet.LangNavVectorEnv(num_envs=num_envs, env_id=_bare(env_id), **env_kwargs)
        self.seed = seed
        self.env.action_space.seed(seed)
        self.obs, _ = self.env.reset(seed=seed)

    def _act(self, policy: Optional[Policy], obs: dict) -> Any:
        return self.env.action_space.sample() if policy is None else policy(obs)

    def rollout(self, steps: int, policy: Optional[Policy] = None) -> dict:
        """Steps the vector env ``steps`` times (auto-reset) from where it stands: env steps,
        episodes ended, successes, the sum of rewards and of the ended episodes' SPL."""
        n = self.env.num_envs
        ended = successes = 0
        reward_sum = spl_sum = 0.0
        for _ in range(steps):
            self.obs, rewards, term, trunc, info = self.env.step(self._act(policy, self.obs))
            done = np.asarray(term) | np.asarray(trunc)
            ended += int(done.sum())
            successes += int(np.asarray(info["success"], bool)[done].sum())
            spl_sum += float(np.asarray(info["spl"], np.float64)[done].sum())
            reward_sum += float(np.sum(rewards))
        return {"env_steps": steps * n, "episodes": ended, "successes": successes,
                "reward_sum": reward_sum, "spl_sum": spl_sum}

    def evaluate(self, episodes: Sequence[Any], policy: Optional[Policy] = None) -> list[dict]:
        """Runs each episode (a dict of ``usanet.read_episodes(...)["episodes"]`` or an index into
        the env file's set) to its first end, ``num_envs`` at a time: one row per episode with
        ``episode_id``, ``success``, ``spl``, ``soft_spl``, ``steps``, ``path_length_m``."""
        n = self.env.num_envs
        rows: list[dict] = []
        for start in range(0, len(episodes), n):
            chunk = list(episodes[start:start + n])
            real = len(chunk)
            chunk += [chunk[-1]] * (n - real)  # padding, dropped below
            obs, _ = self.env.reset(options={"episodes": chunk})
            done = np.zeros(n, bool)
            out: list[Optional[dict]] = [None] * n
            while not done.all():
                obs, _, term, trunc, info = self.env.step(self._act(policy, obs))
                for i in np.flatnonzero((np.asarray(term) | np.asarray(trunc)) & ~done):
                    ep = chunk[i]
                    out[i] = {
                        "episode_id": ep.get("episode_id") if isinstance(ep, dict) else int(ep),
                        "success": bool(info["success"][i]),
                        "spl": float(info["spl"][i]),
                        "soft_spl": float(info["soft_spl"][i]),
                        "steps": int(info["episode_step"][i]),
                        "path_length_m": float(info["path_length_m"][i]),
                    }
                    done[i] = True
            rows.extend(r for r in out[:real] if r is not None)
        self.obs, _ = self.env.reset()
        return rows

    def close(self) -> None:
        self.env.close()


def _bare(env_id: str) -> str:
    return env_id[len("usanet/"):] if env_id.startswith("usanet/") else env_id


class VecEnvPool:
    """``num_workers`` Ray actors, each holding a vector env of ``envs_per_worker`` envs of
    ``env_id`` (extra keyword arguments go to :class:`usanet.LangNavVectorEnv`: ``width``,
    ``height``, ``max_episode_steps``, ``encoder``...). ``ray.init`` must have run (or Ray starts a
    local instance on first use). ``num_cpus`` is each actor's CPU reservation."""

    def __init__(
        self,
        env_id: str = "usanet/LangNav-v0",
        num_workers: int = 2,
        envs_per_worker: int = 4,
        seed: int = 0,
        num_cpus: float = 1.0,
        **env_kwargs: Any,
    ) -> None:
        if num_workers < 1 or envs_per_worker < 1:
            raise ValueError(f"need at least one worker and one env each, got {num_workers} x {envs_per_worker}")
        ray = _ray()
        remote = ray.remote(num_cpus=num_cpus)(VecEnvWorker)
        self.num_workers = num_workers
        self.envs_per_worker = envs_per_worker
        self.workers = [
            remote.remote(env_id, envs_per_worker, seed + w * envs_per_worker, env_kwargs)
            for w in range(num_workers)
        ]

    def rollout(self, steps: int, policy: Optional[Policy] = None) -> list[dict]:
        """Every worker steps ``steps`` times in parallel; one :meth:`VecEnvWorker.rollout`
        dict per worker."""
        ray = _ray()
        return ray.get([w.rollout.remote(steps, policy) for w in self.workers])

    def evaluate(self, episodes: Sequence[Any], policy: Optional[Policy] = None) -> list[dict]:
        """Splits ``episodes`` into contiguous shares, one per worker, runs them in parallel
        and returns the rows of :meth:`VecEnvWorker.evaluate` in the episodes' order."""
        ray = _ray()
        share = -(-len(episodes) // self.num_workers)
        parts = [list(episodes[i:i + share]) for i in range(0, len(episodes), share)]
        futures = [w.evaluate.remote(p, policy) for w, p in zip(self.workers, parts)]
        return [row for rows in ray.get(futures) for row in rows]

    def close(self) -> None:
        """Closes the envs and ends the actors."""
        ray = _ray()
        ray.get([w.close.remote() for w in self.workers])
        for w in self.workers:
            ray.kill(w)
        self.workers = []


def summarize(stats: list[dict]) -> dict:
    """Sums :meth:`VecEnvPool.rollout` dicts: env steps, episodes, success rate, mean SPL."""
    total = {k: sum(s[k] for s in stats) for k in ("env_steps", "episodes", "successes", "reward_sum", "spl_sum")}
    eps = max(total["episodes"], 1)
    return {**total, "success_rate": total["successes"] / eps, "mean_spl": total["spl_sum"] / eps}


__all__ = ["VecEnvPool", "VecEnvWorker", "summarize"]
