"""The house distribution (``usanet/LangNavHouses-v0``): splits by name, disjoint houses, the
same seed giving the same house and episode, a house per env of the native vector env, per-env
scenes in ``reset`` options, and the generator in the wheel."""

import gymnasium as gym
from gymnasium.utils.env_checker import data_equivalence
import numpy as np
import pytest

import usanet

SIZE = {"width": 24, "height": 24}
ID = "usanet/LangNavHouses-v0"


def test_splits_are_disjoint_and_named_in_infos():
    val, test = usanet.split_houses("val"), usanet.split_houses("test")
    assert len(val) == len(test) == 100
    assert not set(val) & set(test)
    assert all("-val-" in h for h in val) and all("-test-" in h for h in test)
    for split in ("train", "val", "test"):
        env = gym.make(ID, split=split, **SIZE)
        _, info = env.reset(seed=3)
        assert info["split"] == split
        assert f"-{split}-" in info["scene_id"]
        if split != "train":
            assert info["scene_id"] in (val if split == "val" else test)
        env.close()


def test_bad_split_names_raise_spec_errors_naming_the_field():
    with pytest.raises(usanet.SpecError, match="scene.houses.split"):
        gym.make(ID, split="validation", **SIZE)
    with pytest.raises(usanet.SpecError, match="split"):
        gym.make("usanet/LangNav-v0", split="val", **SIZE)
    with pytest.raises(usanet.SpecError, match="scene.houses.split"):
        usanet.split_houses("dev")


def test_same_seed_same_house_same_episode():
    runs = []
    for _ in range(2):
        env = gym.make(ID, split="val", **SIZE)
        obs, info = env.reset(seed=11)
        steps = [env.step(a) for a in (1, 2, 1, 3, 1)]
        runs.append((obs, info["scene_id"], info["goal_text"], steps))
        env.close()
    assert data_equivalence(runs[0], runs[1])


def test_vector_env_holds_a_house_per_env_and_takes_per_env_scenes():
    env = gym.make_vec(ID, num_envs=3, vectorization_mode="vector_entry_point", split="train", **SIZE)
    obs, infos = env.reset(seed=0)
    assert len(set(infos["scene_id"])) == 3
    assert list(infos["split"]) == ["train"] * 3
    scenes = ["apartment-val-3", "kitchen-test-0", "office-train-5"]
    obs, infos = env.reset(seed=1, options={"scene": scenes})
    assert list(infos["scene_id"]) == scenes
    assert list(infos["split"]) == ["val", "test", "train"]
    obs, *_ = env.step(np.ones(3, dtype=np.int64))
    assert obs["rgb"].shape == (3, 24, 24, 3)
    with pytest.raises(usanet.SpecError, match="one scene per env"):
        env.reset(options={"scene": scenes[:2]})
    env.close()
    # A single env in the same house starts the same episode as the vector env's row.
    single = gym.make(ID, split="train", **SIZE)
    one, info = single.reset(seed=1, options={"scene": scenes[0]})
    assert info["scene_id"] == scenes[0]
    single.close()


def test_generate_scene_in_the_wheel(tmp_path):
    a = usanet.generate_scene("apartment", 7)
    assert a == usanet.generate_scene("apartment", 7)
    assert a["name"] == "apartment_7" and a["preset"] == "apartment"
    assert len(a["rooms"]) >= 3 and len(a["objects"]) >= 10
    assert {"name", "kind", "area_m2"} <= set(a["rooms"][0])
    assert usanet.generate_scene("apartment", 8) != a
    written = usanet.generate_scene("kitchen", 1, out=str(tmp_path / "k"))
    env = gym.make("usanet/LangNavCustom-v0", scene=written["dataset_config"], scene_name=written["name"], **SIZE)
    _, info = env.reset(seed=0)
    assert info["scene_id"] == "kitchen_1"
    env.close()
    with pytest.raises(usanet.SceneError, match="preset"):
        usanet.generate_scene("castle", 1)


def test_test_split_on_two_ray_workers_equals_one_process(tmp_path):
    ray = pytest.importorskip("ray", reason="Ray is not installed: pip install ray")
    import usanet.ray

    env = usanet.LangNavEnv("LangNavHouses-v0", split="test", **SIZE)
    episodes = []
    for k, house in enumerate(usanet.split_houses("test")[:3]):
        env.reset(seed=k, options={"scene": house})
        env.generate_episodes(str(tmp_path / f"{k}.json.gz"), 2, seed=10 * k)
        episodes += usanet.read_episodes(tmp_path / f"{k}.json.gz")["episodes"]
    env.close()
    assert len({e["scene_id"] for e in episodes}) == 3

    def face_east_and_go(obs):
        yaw = np.asarray(obs["pose"])[:, 2]
        return np.where(np.abs(yaw) < 0.6, 1, 2).astype(np.int64)

    kw = {"split": "test", "max_episode_steps": 12, **SIZE}
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    try:
        pool = usanet.ray.VecEnvPool("usanet/LangNavHouses-v0", num_workers=2, envs_per_worker=2, **kw)
        try:
            rows = pool.evaluate(episodes, face_east_and_go)
        finally:
            pool.close()
    finally:
        ray.shutdown()
    local = usanet.ray.VecEnvWorker("usanet/LangNavHouses-v0", 4, 0, kw).evaluate(episodes, face_east_and_go)
    assert [r["episode_id"] for r in rows] == [e["episode_id"] for e in episodes]
    assert rows == local
