"""The Ray recipe (usanet.ray) on a local Ray instance with 2 workers; skipped with a message
when Ray is not installed (``pip install ray``, the optional group ``ray``)."""

import numpy as np
import pytest

ray = pytest.importorskip("ray", reason="Ray is not installed: pip install ray (python/pyproject.toml's group `ray`) to run the Ray recipe's test")

import usanet  # noqa: E402
import usanet.ray  # noqa: E402

KW = {"width": 16, "height": 16, "max_episode_steps": 12}


def make_policy():
    """A policy deterministic on the observation alone (turn left until facing +x, then go
    forward), as a closure: Ray pickles it by value (a test module is not importable there)."""

    def face_east_and_go(obs):
        yaw = np.asarray(obs["pose"])[:, 2]
        return np.where(np.abs(yaw) < 0.6, 1, 2).astype(np.int64)

    return face_east_and_go


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    yield
    ray.shutdown()


def test_two_workers_evaluate_a_fixed_set_as_one_local_vector_env(local_ray, tmp_path):
    single = usanet.LangNavEnv("LangNav-v0", width=16, height=16)
    single.generate_episodes(str(tmp_path / "eps.json.gz"), 6, seed=3)
    episodes = usanet.read_episodes(tmp_path / "eps.json.gz")["episodes"]
    face_east_and_go = make_policy()
    pool = usanet.ray.VecEnvPool("usanet/LangNav-v0", num_workers=2, envs_per_worker=2, **KW)
    try:
        rows = pool.evaluate(episodes, face_east_and_go)
        stats = pool.rollout(20)
        stats_policy = pool.rollout(10, face_east_and_go)
    finally:
        pool.close()
    # In order, one row per episode, equal to the same run in this process.
    assert [r["episode_id"] for r in rows] == [e["episode_id"] for e in episodes]
    local = usanet.ray.VecEnvWorker("usanet/LangNav-v0", 4, 0, KW).evaluate(episodes, face_east_and_go)
    assert rows == local
    assert all(1 <= r["steps"] <= 12 for r in rows)
    assert all(set(r) == {"episode_id", "success", "spl", "soft_spl", "steps", "path_length_m"} for r in rows)
    # Both workers stepped (random actions: episodes end often).
    assert [s["env_steps"] for s in stats] == [40, 40]
    assert all(s["episodes"] > 0 for s in stats)
    total = usanet.ray.summarize(stats + stats_policy)
    assert total["env_steps"] == 120 and 0.0 <= total["success_rate"] <= 1.0


def test_rollouts_are_deterministic_by_seed(local_ray):
    runs = []
    for _ in range(2):
        pool = usanet.ray.VecEnvPool("usanet/LangNav-v0", num_workers=2, envs_per_worker=2, seed=5, **KW)
        try:
            runs.append(pool.rollout(15))
        finally:
            pool.close()
    assert runs[0] == runs[1]
    with pytest.raises(ValueError, match="at least one worker"):
        usanet.ray.VecEnvPool(num_workers=0)
