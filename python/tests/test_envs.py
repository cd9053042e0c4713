"""gymnasium conformance, determinism, the vector env and errors, on every registered id."""

import json
import os
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import usanet

HERE_SIZE = {"width": 32, "height": 32}
# The checkout (for ../shared); the package itself is the installed one.
ROOT = Path(__file__).resolve().parents[2]


def make(env_id, **kw):
    return gym.make(env_id, **HERE_SIZE, **kw)


def test_import_version_and_error_tree():
    assert usanet.__version__
    for e in (usanet.SpecError, usanet.SceneError, usanet.InvalidActionError, usanet.GoalError,
              usanet.ResetNeededError, usanet.InternalError):
        assert issubclass(e, usanet.UsanetError)
    assert set(usanet.ENV_IDS) >= {"usanet/LangNav-v0", "usanet/LangNavContinuous-v0", "usanet/LangNavCustom-v0"}


def test_rust_panic_is_an_exception():
    with pytest.raises(usanet.InternalError, match="panic"):
        usanet._native._panic_for_tests()


@pytest.mark.parametrize("env_id", sorted(usanet.ENV_IDS))
def test_check_env(env_id):
    # Without a single warning: gymnasium's checker reports most problems as warnings.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = make(env_id)
        check_env(env.unwrapped, skip_render_check=False)
        env.close()
        env.close()


@pytest.mark.parametrize("env_id", sorted(usanet.ENV_IDS))
def test_every_id_makes_with_defaults_and_finite_bounds(env_id):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make(env_id)
        obs, info = env.reset(seed=0)
        obs, *_ = env.step(env.action_space.sample())
    for key, space in env.observation_space.spaces.items():
        assert np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high)), key
        assert space.contains(obs[key]), key
    if isinstance(env.action_space, gym.spaces.Box):
        assert np.all(env.action_space.low == -1) and np.all(env.action_space.high == 1)
    assert obs["rgb"].shape == (128, 128, 3)
    env.close()


@pytest.mark.parametrize("env_id", ["usanet/LangNavContinuous-v0", "usanet/LangNavWaypoint-v0"])
def test_normalized_and_physical_actions_agree(env_id):
    norm = make(env_id)
    phys = make(env_id, action_scale="physical")
    assert not np.all(phys.action_space.high == 1)
    norm.action_space.seed(5)
    o1, _ = norm.reset(seed=2)
    o2, _ = phys.reset(seed=2)
    for _ in range(6):
        a = norm.action_space.sample()
        a[2] = -1.0  # keep going
        p = norm.unwrapped.to_physical_action(a)
        assert phys.action_space.contains(p), (a, p)
        np.testing.assert_allclose(norm.unwrapped.from_physical_action(p), a, atol=1e-5)
        r1, r2 = norm.step(a), phys.step(p)
        for k in r1[0]:
            np.testing.assert_array_equal(r1[0][k], r2[0][k])
        assert r1[1:4] == r2[1:4]
    # s > 0 stops, 0 keeps going.
    _, _, term, _, _ = norm.step(np.array([0.0, 0.0, 0.0], np.float32))
    assert not term
    _, _, term, _, _ = norm.step(np.array([0.0, 0.0, 0.5], np.float32))
    assert term


def test_custom_env_defaults_to_the_shipped_kitchen_and_takes_a_scene():
    env = gym.make("usanet/LangNavCustom-v0", **HERE_SIZE)
    _, info = env.reset(seed=0)
    assert info["goal_label"]
    scene, name = usanet.shipped_scene("apartment")
    env = gym.make("usanet/LangNavCustom-v0", scene=str(scene), scene_name=name, **HERE_SIZE)
    env.reset(seed=0, options={"goal": "find the shoe rack"})


def test_package_data_is_in_the_installed_package():
    pkg = Path(usanet.__file__).resolve().parent
    assert usanet.shipped_envs_dir().resolve().is_relative_to(pkg)
    ids = {p.stem for p in usanet.shipped_envs_dir().glob("*.toml")}
    assert {i.removeprefix("usanet/") for i in usanet.ENV_IDS} >= ids
    for name in ("apartment", "kitchen"):
        scene, _ = usanet.shipped_scene(name)
        assert scene.is_file()
    with pytest.raises(usanet.SpecError, match="shipped"):
        usanet.shipped_scene("castle")


def test_user_specs_from_a_path_a_folder_and_the_env_var(tmp_path, monkeypatch):
    text = (usanet.shipped_envs_dir() / "LangNav-v0.toml").read_text()
    text = text.replace('path = "../assets/', f'path = "{usanet.shipped_assets_dir()}/')
    (tmp_path / "Mine-v0.toml").write_text(text.replace('id = "LangNav-v0"', 'id = "Mine-v0"'))
    env = usanet.LangNavEnv(str(tmp_path / "Mine-v0.toml"), **HERE_SIZE)
    env.reset(seed=0)
    assert usanet.register_envs(tmp_path) == ["usanet/Mine-v0"]
    assert usanet.register_envs(tmp_path) == []
    gym.make("usanet/Mine-v0", **HERE_SIZE).reset(seed=0)
    monkeypatch.setenv("USANET_ENVS_DIR", str(tmp_path))
    assert usanet.spec_path("Mine-v0") == tmp_path / "Mine-v0.toml"
    assert usanet.spec_path("LangNav-v0").parent == usanet.shipped_envs_dir()
    with pytest.raises(usanet.SpecError, match="known ids: Mine-v0, LangNav"):
        usanet.spec_path("Nope-v0")
    with pytest.raises(usanet.SpecError, match="does not exist"):
        usanet.LangNavEnv(str(tmp_path / "absent.toml"))
    monkeypatch.setenv("USANET_ENVS_DIR", str(tmp_path / "no-such-folder"))
    with pytest.raises(usanet.SpecError, match="USANET_ENVS_DIR"):
        usanet.spec_path("LangNav-v0")


@pytest.mark.parametrize("env_id", sorted(usanet.ENV_IDS))
def test_same_seed_rollouts_identical(env_id):
    def rollout():
        env = make(env_id)
        env.action_space.seed(3)
        obs, info = env.reset(seed=42)
        log = [(obs, info)]
        for _ in range(15):
            out = env.step(env.action_space.sample())
            log.append(out)
            assert type(out[1]) is float and type(out[2]) is bool and type(out[3]) is bool
            if out[2] or out[3]:
                break
        return log

    a, b = rollout(), rollout()
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert gym.utils.env_checker.data_equivalence(x, y, exact=True)


@pytest.mark.parametrize("env_id", ["usanet/LangNav-v0", "usanet/LangNavContinuous-v0"])
def test_vector_env_equals_single_envs(env_id):
    n = 3
    vec = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point",
                       **HERE_SIZE, max_episode_steps=5)
    assert isinstance(vec.unwrapped if hasattr(vec, "unwrapped") else vec, usanet.LangNavVectorEnv)
    sync = gym.vector.SyncVectorEnv([lambda: gym.make(env_id, **HERE_SIZE, max_episode_steps=5)
                                     for _ in range(n)])
    o1, _ = vec.reset(seed=7)
    o2, _ = sync.reset(seed=7)
    for k in o1:
        np.testing.assert_array_equal(o1[k], o2[k])
    sync.action_space.seed(1)
    for _ in range(12):
        a = sync.action_space.sample()
        r1 = vec.step(a)
        r2 = sync.step(a)
        for k in r1[0]:
            np.testing.assert_array_equal(r1[0][k], r2[0][k])
        np.testing.assert_array_equal(r1[1], r2[1])
        np.testing.assert_array_equal(r1[2], r2[2])
        np.testing.assert_array_equal(r1[3], r2[3])
        # The infos too, key for key, as numbers of the same dtype (the geodesic distance is a
        # float64 array, NaN where a pose has none).
        assert set(r1[4]) == set(r2[4])
        for k, want in r2[4].items():
            got = r1[4][k]
            np.testing.assert_array_equal(got, want, err_msg=k)
            assert got.dtype == want.dtype, (k, got.dtype, want.dtype)
    vec.close()
    sync.close()


def test_bad_actions_raise():
    env = make("usanet/LangNavContinuous-v0")
    env.reset(seed=0)
    for bad in ([np.nan, 0, 0], [1.5, 0, 0], [0, -3.0, 0], [0, 0, 1.01], [0.1, 0.1], [[0.1, 0.1, 0]]):
        with pytest.raises(usanet.InvalidActionError):
            env.unwrapped.step(np.array(bad, dtype=np.float32))
    with pytest.raises(usanet.InvalidActionError):
        env.unwrapped.step("forward")
    phys = make("usanet/LangNavContinuous-v0", action_scale="physical")
    phys.reset(seed=0)
    for bad in ([np.nan, 0, 0], [0.5, 0, 0], [0, -3.0, 0], [0, 0, 2.0]):
        with pytest.raises(usanet.InvalidActionError):
            phys.unwrapped.step(np.array(bad, dtype=np.float32))
    with pytest.raises(usanet.SpecError, match="action_scale"):
        make("usanet/LangNavContinuous-v0", action_scale="metric")
    d = make("usanet/LangNav-v0")
    d.reset(seed=0)
    for bad in (7, -1, 1.5, [1, 2]):
        with pytest.raises(usanet.InvalidActionError):
            d.unwrapped.step(bad)
    with pytest.raises(usanet.GoalError):
        d.reset(seed=0, options={"goal": "go to the spaceship"})
    fresh = usanet.LangNavEnv("LangNav-v0", **HERE_SIZE)
    with pytest.raises(usanet.ResetNeededError):
        fresh.step(1)
    with pytest.raises(usanet.SceneError):
        usanet.LangNavEnv("LangNavCustom-v0", scene="/nonexistent/scene.glb")
    with pytest.raises(usanet.SpecError):
        usanet.LangNavEnv("NoSuchEnv-v0")


def test_fresh_arrays_and_goal_text_in_info():
    env = make("usanet/LangNav-v0", render_mode="rgb_array")
    o1, info = env.reset(seed=1)
    assert isinstance(info["goal_text"], str) and info["goal_text"]
    o2, *_ = env.step(2)
    assert not np.shares_memory(o1["rgb"], o2["rgb"])
    assert o1["depth"].dtype == np.float32 and np.isfinite(o1["depth"]).all()
    assert env.render().shape == (32, 32, 3)


REAL_SCENES = ROOT.parent / "shared" / "real-scenes"
SIMPLE_ROOM = REAL_SCENES / "habitat-sim/data/test_assets/scenes/simple_room.glb"
GOLDEN = ROOT.parent / "shared" / "golden" / "minilm_embeddings.json"
APARTMENT = usanet.shipped_scene("apartment")[0]


def test_reset_options_choose_scene_and_goal():
    if not SIMPLE_ROOM.exists():
        pytest.skip(f"SKIPPED: {SIMPLE_ROOM} is absent (../shared/real-scenes)")
    env = make("usanet/LangNav-v0")
    obs, info = env.reset(seed=0, options={"scene": str(SIMPLE_ROOM), "goal": "go to the cube"})
    assert info["goal_text"] == "go to the cube" and info["goal_label"] == "cube"
    assert env.observation_space.contains(obs)
    # The scene stays; an unknown goal is a GoalError naming the labels.
    _, info = env.reset(seed=1)
    assert info["goal_label"] == "cube"
    with pytest.raises(usanet.GoalError, match="cube"):
        env.reset(seed=0, options={"goal": "go to the piano"})
    # Back to a named scene of a dataset.
    _, info = env.reset(seed=0, options={"scene": str(APARTMENT), "scene_name": "apartment_1",
                                         "goal": "find the shoe rack"})
    assert info["goal_label"] == "shoe rack"
    with pytest.raises(usanet.SpecError, match="unknown reset option"):
        env.reset(seed=0, options={"scnee": "x"})
    with pytest.raises(usanet.SceneError):
        env.reset(seed=0, options={"scene": "/nonexistent/scene.glb"})
    vec = gym.make_vec("usanet/LangNav-v0", num_envs=2, vectorization_mode="vector_entry_point", **HERE_SIZE)
    _, infos = vec.reset(seed=0, options={"scene": str(SIMPLE_ROOM)})
    assert list(infos["goal_label"]) == ["cube", "cube"]


def test_observed_pose_is_noisy_and_true_pose_in_info():
    # realsense preset: 1 cm / 0.5 degree pose noise
    env = make("usanet/LangNavContinuous-v0", action_scale="physical")
    obs, info = env.reset(seed=0)
    errs = []
    for _ in range(40):
        obs, _, term, trunc, info = env.step(np.array([0.0, 1.0, 0.0], dtype=np.float32))
        np.testing.assert_array_equal(obs["pose"], info["reported_pose"])
        errs.append(obs["pose"][:2] - info["true_pose"][:2])
    rms = float(np.sqrt(np.mean(np.square(errs))))
    assert 0.006 < rms < 0.015, rms
    exact = make("usanet/LangNav-v0")  # noise "none"
    obs, info = exact.reset(seed=0)
    np.testing.assert_array_equal(obs["pose"], info["true_pose"])


def test_waypoint_env_drives_to_the_target():
    env = make("usanet/LangNavWaypoint-v0")
    space = env.action_space
    assert isinstance(space, gym.spaces.Box) and space.shape == (3,)
    obs, info = env.reset(seed=0)
    x, y, yaw = info["true_pose"]
    target = np.array([x + 0.3 * np.cos(yaw), y + 0.3 * np.sin(yaw), 0.0], dtype=np.float32)
    obs, reward, term, trunc, info = env.step(env.unwrapped.from_physical_action(target))
    if info["step_contacts"] == 0:
        np.testing.assert_allclose(info["true_pose"][:2], target[:2], atol=2e-3)
        assert abs(info["sim_time_s"] - 0.3 / 0.3) < 0.05
    assert info["path_length_m"] <= 0.3 + 1e-3
    for bad in ([np.nan, 0, 0], [1e6, 0, 0], [0, 0, 2.0], [0, 0]):
        with pytest.raises(usanet.InvalidActionError):
            env.unwrapped.step(np.array(bad, dtype=np.float32))
    vec = gym.make_vec("usanet/LangNavWaypoint-v0", num_envs=2, vectorization_mode="vector_entry_point",
                       **HERE_SIZE)
    vec.reset(seed=0)
    vec.action_space.seed(0)
    obs, *_ = vec.step(vec.action_space.sample())
    assert obs["rgb"].shape == (2, 32, 32, 3)


def test_expert_plan_followed_with_waypoints_reaches_the_goal(tmp_path, monkeypatch):
    # The shipped specs' expert plans on the scene's USA-Net map (trained on first use; its own
    # Rust tests and `usanet rollout` cover it): this test of the plan() API uses the oracle.
    text = (usanet.shipped_envs_dir() / "LangNavWaypoint-v0.toml").read_text()
    text = text.replace('path = "../assets/', f'path = "{usanet.shipped_assets_dir()}/')
    text = text.replace('id = "LangNavWaypoint-v0"', 'id = "OracleWaypoint-v0"')
    (tmp_path / "OracleWaypoint-v0.toml").write_text(text + '\n[expert]\nsource = "ground_truth"\n')
    monkeypatch.setenv("USANET_ENVS_DIR", str(tmp_path))
    env = usanet.LangNavEnv("OracleWaypoint-v0", **HERE_SIZE)
    with pytest.raises(usanet.ResetNeededError):
        usanet.LangNavEnv("OracleWaypoint-v0", **HERE_SIZE).plan()
    obs, info = env.reset(seed=3)
    for _ in range(30):
        if info["distance_to_goal_m"] <= 1.0:
            break
        path = env.plan()
        assert path.dtype == np.float32 and path.ndim == 2 and path.shape[1] == 2
        np.testing.assert_allclose(path[0], info["true_pose"][:2], atol=0.15)
        obs, reward, term, trunc, info = env.step(env.from_physical_action([path[1][0], path[1][1], 0.0]))
    obs, reward, term, trunc, info = env.step(np.array([0.0, 0.0, 1.0], np.float32))
    assert term and info["success"]
    # Habitat-Lab's measures of the finished episode.
    l, p = info["start_geodesic_distance_m"], info["path_length_m"]
    assert info["spl"] == pytest.approx(l / max(l, p), rel=1e-5) and 0 < info["spl"] <= 1
    d = info["geodesic_distance_m"]
    assert info["soft_spl"] == pytest.approx(max(0.0, 1 - d / l) * l / max(l, p), rel=1e-5, abs=1e-6)


@pytest.mark.parametrize("env_id", ["usanet/LangNav-v0", "usanet/LangNavContinuous-v0"])
def test_habitat_metrics_in_info_every_step(env_id):
    env = make(env_id)
    env.action_space.seed(4)
    _, info = env.reset(seed=4)
    assert info["spl"] == 0.0 and info["soft_spl"] == 0.0
    for _ in range(30):
        a = env.action_space.sample()
        if env_id.endswith("LangNav-v0"):
            a = np.int64(1 + a % 3)  # never stop
        else:
            a[2] = -1.0
        _, _, term, trunc, info = env.step(a)
        assert not term
        assert info["spl"] == 0.0  # no success without a stop
        l, p, d = info["start_geodesic_distance_m"], info["path_length_m"], info["geodesic_distance_m"]
        want = max(0.0, 1 - d / l) * l / max(l, p)
        assert info["soft_spl"] == pytest.approx(want, rel=1e-5, abs=1e-6)
        assert 0.0 <= info["soft_spl"] <= 1.0
    vec = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", **HERE_SIZE)
    _, infos = vec.reset(seed=0)
    assert infos["spl"].shape == (2,) and infos["soft_spl"].shape == (2,)


def _encoder_spec(tmp_path, encoder_table):
    text = (usanet.shipped_envs_dir() / "LangNav-v0.toml").read_text()
    text = text.replace('path = "../assets/', f'path = "{usanet.shipped_assets_dir()}/')
    text = text.split("[encoder]")[0].replace('id = "LangNav-v0"', 'id = "EncTest-v0"') + encoder_table
    (tmp_path / "EncTest-v0.toml").write_text(text)
    return tmp_path


def test_encoder_from_the_env_file(tmp_path, monkeypatch):
    empty = tmp_path / "no-model"
    empty.mkdir()
    # With fetching off: an env made on first use would otherwise fetch the files into `empty`.
    spec_dir = _encoder_spec(tmp_path, f'[encoder]\ntype = "minilm"\nmodel_dir = "{empty}"\nfetch_if_missing = false\n')
    monkeypatch.setenv("USANET_ENVS_DIR", str(spec_dir))
    with pytest.raises(usanet.SpecError, match="usanet models fetch"):
        usanet.LangNavEnv("EncTest-v0", **HERE_SIZE)
    model = Path.home() / ".cache/usanet/models/all-MiniLM-L6-v2"
    golden = GOLDEN
    if not (model / "model.safetensors").exists() or not golden.exists():
        if os.environ.get("USANET_REQUIRE_MODEL"):
            pytest.fail("USANET_REQUIRE_MODEL is set but the MiniLM model or the golden file is missing")
        pytest.skip("SKIPPED: MiniLM model files absent (run `usanet models fetch`)")
    _encoder_spec(tmp_path, '[encoder]\ntype = "minilm"\n')
    env = usanet.LangNavEnv("EncTest-v0", **HERE_SIZE)
    obs, _ = env.reset(seed=0, options={"goal": "potted plant"})
    want = next(c["embedding"] for c in json.loads(golden.read_text())["cases"] if c["text"] == "potted plant")
    want = np.asarray(want, np.float32)
    cos = float(obs["goal"] @ want / (np.linalg.norm(obs["goal"]) * np.linalg.norm(want)))
    assert obs["goal"].shape == (384,) and cos > 0.9999, cos


def test_fixed_episodes_replay_through_reset_options_and_the_env_file(tmp_path):
    env = usanet.LangNavEnv("LangNav-v0", **HERE_SIZE)
    path = tmp_path / "eps.json.gz"
    env.generate_episodes(str(path), 4, seed=10)
    again = tmp_path / "again.json.gz"
    env.generate_episodes(str(again), 4, seed=10)
    assert path.read_bytes() == again.read_bytes()
    data = usanet.read_episodes(path)
    eps = data["episodes"]
    assert len(eps) == 4
    for key in ("episode_id", "scene_id", "start_position", "start_rotation", "object_category", "instruction"):
        assert key in eps[0], key
    assert eps[0]["goals"] == [] and data["goals_by_category"]
    fresh = usanet.LangNavEnv("LangNav-v0", **HERE_SIZE)
    for i, ep in enumerate(eps):
        obs_s, info_s = fresh.reset(seed=10 + i)
        obs_r, info_r = env.reset(options={"episode": ep})
        assert info_r["goal_text"] == info_s["goal_text"] == ep["instruction"]["instruction_text"]
        assert info_r["goal_label"] == ep["object_category"]
        np.testing.assert_array_equal(info_r["true_pose"], info_s["true_pose"])
        for k in obs_s:
            np.testing.assert_array_equal(obs_r[k], obs_s[k])
    # An env file naming the set: resets walk it; an index picks one.
    text = (usanet.shipped_envs_dir() / "LangNav-v0.toml").read_text()
    text = text.replace('path = "../assets/', f'path = "{usanet.shipped_assets_dir()}/')
    text = text.replace('id = "LangNav-v0"', 'id = "Fixed-v0"')
    text = text.replace("[task]\n", '[task]\nepisodes_file = "eps.json.gz"\n')
    (tmp_path / "Fixed-v0.toml").write_text(text)
    walk = usanet.LangNavEnv(str(tmp_path / "Fixed-v0.toml"), **HERE_SIZE)
    assert walk.episode_count == 4
    labels = [walk.reset(seed=0)[1]["goal_label"]] + [walk.reset()[1]["goal_label"] for _ in range(4)]
    want = [e["object_category"] for e in eps]
    assert labels == want + want[:1]
    _, info = walk.reset(options={"episode": 2})
    assert info["goal_text"] == eps[2]["instruction"]["instruction_text"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(walk, skip_render_check=True)
    # Typed errors, never a crash.
    with pytest.raises(usanet.SpecError, match="episode 9"):
        walk.reset(options={"episode": 9})
    bad = dict(eps[0], start_rotation=[0.0, 3.0, 0.0, 1.0])
    with pytest.raises(usanet.SpecError, match="start_rotation"):
        env.reset(options={"episode": bad})
    with pytest.raises(usanet.SpecError, match="start_position"):
        env.reset(options={"episode": {k: v for k, v in eps[0].items() if k != "start_position"}})
    with pytest.raises(usanet.SpecError, match="episode"):
        env.reset(options={"episode": "first"})
    (tmp_path / "bad.json.gz").write_bytes(b"\x1f\x8b\x08\x00garbage")
    with pytest.raises(usanet.SpecError, match="bad.json.gz"):
        usanet.read_episodes(tmp_path / "bad.json.gz")
    # The vector env takes indices into its env file's set, one per env.
    vec = usanet.LangNavVectorEnv(num_envs=2, env_id=str(tmp_path / "Fixed-v0.toml"), **HERE_SIZE)
    _, info = vec.reset(options={"episodes": [3, 1]})
    assert list(info["goal_text"]) == [eps[k]["instruction"]["instruction_text"] for k in (3, 1)]
    with pytest.raises(usanet.SpecError, match="episode 9"):
        vec.reset(options={"episodes": [0, 9]})
    with pytest.raises(usanet.SpecError, match="unknown reset option"):
        vec.reset(seed=0, options={"episdoes": [0, 1]})


def test_semantic_and_class_sensors_from_the_env_file(tmp_path):
    text = (usanet.shipped_envs_dir() / "LangNav-v0.toml").read_text()
    text = text.replace('path = "../assets/', f'path = "{usanet.shipped_assets_dir()}/')
    text = text.replace('id = "LangNav-v0"', 'id = "Sensing-v0"')
    text = text.replace("[sensor]\n", "[sensor]\nsemantic = true\nclass = true\n")
    (tmp_path / "Sensing-v0.toml").write_text(text)
    env = usanet.LangNavEnv(str(tmp_path / "Sensing-v0.toml"), render_mode="rgb_array", **HERE_SIZE)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    for key in ("semantic", "class"):
        assert obs[key].shape == (32, 32, 1) and obs[key].dtype == np.uint32, key
        space = env.observation_space[key]
        assert space.dtype == np.uint32 and np.all(np.isfinite(space.high))
    assert env.observation_space.contains(obs)
    instances, classes = env.instance_labels, env.class_labels
    seen = set(np.unique(obs["semantic"])) - {0}
    assert seen, "the first frame sees no object"
    for i in seen:
        label, c = instances[int(i)]
        assert classes[c].replace("_", " ").lower() == label.replace("_", " ").lower()
    # Every pixel's class is its instance's class.
    lut = {i: c for i, (_, c) in instances.items()}
    lut[0] = 0
    want = np.vectorize(lambda i: lut[int(i)])(obs["semantic"])
    np.testing.assert_array_equal(obs["class"], want.astype(np.uint32))
    # The shipped apartment's lexicon names the ids.
    assert classes[4] == "sofa"
    frame = env.render()
    assert frame.shape == (32, 32, 3) and frame.dtype == np.uint8
    # Off by default.
    plain = make("usanet/LangNav-v0")
    assert "semantic" not in plain.observation_space.spaces
    assert "semantic" not in plain.reset(seed=0)[0]
