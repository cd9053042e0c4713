"""The seams of the Python API: one native ``step`` for every action mode, the spec header read
by the Rust loader, unit-suffixed info keys and the exception tree on ``gymnasium.error``."""

import math

import gymnasium as gym
from gymnasium.utils.env_checker import data_equivalence
import numpy as np
import pytest

import usanet
import usanet.errors
from usanet import _native

SIZE = {"width": 32, "height": 32}

#: Info keys with a unit, and the unit-less names they had before.
UNIT_KEYS = {
    "geodesic_distance_m": "geodesic_distance",
    "start_geodesic_distance_m": "start_geodesic_distance",
    "distance_to_goal_m": "distance_to_goal",
    "path_length_m": "path_length",
    "sim_time_s": "sim_time",
}
#: Unit-less info keys, unchanged.
PLAIN_KEYS = ("goal_text", "goal_label", "collisions", "contacts", "step_contacts", "success", "spl",
              "soft_spl", "episode_step", "true_pose", "reported_pose")
#: Env config keys with a unit, and their old names.
CONFIG_KEYS = {
    "max_linear_mps": "max_linear",
    "max_angular_radps": "max_angular",
    "max_depth_m": "max_depth",
    "bounds_m": "bounds",
}


def test_error_tree_derives_from_gymnasium():
    assert issubclass(usanet.UsanetError, gym.error.Error)
    assert issubclass(usanet.InvalidActionError, gym.error.InvalidAction)
    assert issubclass(usanet.ResetNeededError, gym.error.ResetNeeded)
    for name in usanet.errors.__all__:
        cls = getattr(usanet, name)
        assert cls is getattr(usanet.errors, name), name
        assert issubclass(cls, usanet.UsanetError) and issubclass(cls, gym.error.Error), name
        assert cls.__doc__, name


def test_rust_raises_the_python_classes():
    fresh = usanet.LangNavEnv("LangNav-v0", **SIZE)
    # A step before reset, through the gymnasium class and through the native one.
    with pytest.raises(gym.error.ResetNeeded) as e:
        fresh.step(1)
    assert type(e.value) is usanet.ResetNeededError and "reset" in str(e.value)
    with pytest.raises(usanet.ResetNeededError):
        fresh._native.step(1)
    fresh.reset(seed=0)
    with pytest.raises(gym.error.InvalidAction) as e:
        fresh.step(9)  # checked in Rust: the index is out of range
    assert type(e.value) is usanet.InvalidActionError and "expected 0 (stop)" in str(e.value)
    with pytest.raises(gym.error.InvalidAction):
        fresh.step("forward")  # converted in the binding
    with pytest.raises(usanet.InternalError):
        _native._panic_for_tests()
    with pytest.raises(gym.error.Error):
        _native._panic_for_tests()


def _target_ahead(info, distance_m=0.3):
    x, y, yaw = (float(v) for v in info["true_pose"])
    return [x + distance_m * math.cos(yaw), y + distance_m * math.sin(yaw)]


@pytest.mark.parametrize("env_id", ["LangNav-v0", "LangNavContinuous-v0", "LangNavWaypoint-v0"])
def test_one_native_step_for_every_action_mode(env_id):
    # The gymnasium env (physical actions) and the bare native step give the same steps.
    env = usanet.LangNavEnv(env_id, action_scale="physical", **SIZE)
    native = usanet.LangNavEnv(env_id, action_scale="physical", **SIZE)._native
    _, info = env.reset(seed=3)
    native.reset(seed=3)
    mode = env._cfg["action_mode"]
    for k in range(4):
        if mode == "discrete":
            action = [1, 2, 1, np.int64(3)][k]
            physical = action
        elif mode == "continuous":
            action = [0.2, (-1.0) ** k * 0.8, 0.0]
            physical = np.array(action, np.float32)
        else:
            action = [*_target_ahead(info), 0.0]
            physical = np.array(action, np.float32)
        got = native.step(action)
        want = env.step(physical)
        info = want[4]
        for key in want[0]:
            np.testing.assert_array_equal(got[0][key], want[0][key])
        assert got[1:4] == want[1:4]
        assert data_equivalence(got[4], want[4], exact=True)
    # Stop: the last component >= 0.5 (discrete: index 0) ends the episode.
    stop = 0 if mode == "discrete" else [0.0, 0.0, 1.0] if mode == "continuous" else [*_target_ahead(info), 1.0]
    assert native.step(stop)[2]


@pytest.mark.parametrize(
    "env_id,bad,expected",
    [
        ("LangNav-v0", [1, 2, 0], "an integer index"),
        ("LangNav-v0", 1.0, "an integer index"),
        ("LangNav-v0", True, "an integer index"),
        ("LangNav-v0", "forward", "an integer index"),
        ("LangNav-v0", None, "an integer index"),
        ("LangNav-v0", 7, "discrete action index 7"),
        ("LangNavContinuous-v0", 1, "3 finite numbers [linear_mps, angular_radps, stop"),
        ("LangNavContinuous-v0", [0.1, 0.1], "3 finite numbers [linear_mps"),
        ("LangNavContinuous-v0", [0.1, 0.1, 0.0, 0.0], "3 finite numbers [linear_mps"),
        ("LangNavContinuous-v0", "abc", "3 finite numbers [linear_mps"),
        ("LangNavContinuous-v0", [0.1, 0.1, float("nan")], "stop = NaN: expected a finite stop component"),
        ("LangNavContinuous-v0", [9.0, 0.0, 0.0], "linear_mps = 9"),
        ("LangNavWaypoint-v0", [[1.0, 2.0, 0.0]], "3 finite numbers [x_m, y_m, stop"),
        ("LangNavWaypoint-v0", {"x": 1}, "3 finite numbers [x_m, y_m, stop"),
        ("LangNavWaypoint-v0", [float("inf"), 0.0, 0.0], "expected finite coordinates"),
    ],
)
def test_native_step_rejects_a_wrong_action_naming_what_it_expects(env_id, bad, expected):
    env = usanet.LangNavEnv(env_id, action_scale="physical", **SIZE)
    env.reset(seed=0)
    with pytest.raises(usanet.InvalidActionError, match="invalid action") as e:
        env._native.step(bad)
    assert expected in str(e.value)
    # The env is still usable.
    env.reset(seed=0)


def test_native_vector_step_checks_the_count_and_each_action():
    vec = usanet.LangNavVectorEnv(num_envs=2, env_id="LangNav-v0", **SIZE)
    vec.reset(seed=0)
    obs, rewards, term, trunc, infos, finals = vec._native.step([1, np.int64(2)])
    assert finals == []  # NEXT_STEP: no final observations
    assert obs["rgb"].shape == (2, 32, 32, 3) and infos["episode_step"].shape == (2,)
    for bad, expected in [
        ([1], "expected a sequence of 2 actions (one per env)"),
        ([1, 2, 3], "got 3 actions"),
        (1, "got 1 (type int)"),
        ("12", "type str"),
        ([1, [0.1, 0.2, 0.0]], "actions[1] = [0.1, 0.2, 0.0]"),
        ([1, 5], "discrete action index 5"),
    ]:
        with pytest.raises(usanet.InvalidActionError) as e:
            vec._native.step(bad)
        assert expected in str(e.value), (bad, str(e.value))
    with pytest.raises(gym.error.InvalidAction, match=r"actions\[0\] = 0\.5 .*an integer index"):
        vec.step(np.array([0.5, 1.0]))
    cont = usanet.LangNavVectorEnv(num_envs=2, env_id="LangNavContinuous-v0", action_scale="physical", **SIZE)
    cont.reset(seed=0)
    cont._native.step([[0.1, 0.0, 0.0], (0.0, 0.5, 0.0)])
    with pytest.raises(usanet.InvalidActionError, match=r"actions\[0\] = 1 \(type int\).*\[linear_mps"):
        cont._native.step([1, [0.0, 0.0, 0.0]])


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_read_spec_header_uses_the_rust_loader(tmp_path):
    for path in sorted(usanet.shipped_envs_dir().glob("*.toml")):
        env_id, steps = _native.read_spec_header(path)
        assert env_id == path.stem and steps >= 1
    assert _native.read_spec_header(usanet.shipped_envs_dir() / "LangNavWaypoint-v0.toml") == ("LangNavWaypoint-v0", 100)
    # Defaults as the loader has them; a str or a path.
    tiny = _write(tmp_path, "Tiny-v0.toml", 'id = "Tiny-v0"\n')
    assert _native.read_spec_header(str(tiny)) == ("Tiny-v0", 500)
    assert usanet.register_envs(tiny) == ["usanet/Tiny-v0"]
    assert gym.spec("usanet/Tiny-v0").max_episode_steps == 500


@pytest.mark.parametrize(
    "text,expected",
    [
        ('id = "Bad-v0"\nmax_episode_steps = "many"\n', "max_episode_steps"),
        ('id = "Bad-v0"\nmax_episode_steps = 0\n', "field `max_episode_steps` = 0: expected at least 1"),
        ('id = "Bad-v0"\nmax_episode_stpes = 40\n', "max_episode_stpes"),
        ('id = "Bad-v0"\n[sensor]\nwidth = 0\n', "sensor.width/height"),
        ('id = "Bad-v0"\nmax_episode_steps = = 3\n', "line 2"),
        ("max_episode_steps = 40\n", "expected a top-level `id"),
        ("id = 3\n", "expected a top-level `id"),
    ],
)
def test_a_malformed_spec_is_a_spec_error_naming_file_and_field(tmp_path, text, expected):
    path = _write(tmp_path, "Bad-v0.toml", text)
    with pytest.raises(usanet.SpecError) as e:
        _native.read_spec_header(path)
    message = str(e.value)
    assert str(path) in message and expected in message, message
    # Registration and the env's constructor report the same.
    with pytest.raises(usanet.SpecError, match="Bad-v0.toml"):
        usanet.register_envs(tmp_path)
    with pytest.raises(usanet.SpecError, match="Bad-v0.toml"):
        usanet.LangNavEnv(str(path))


def test_read_spec_header_of_a_missing_file(tmp_path):
    with pytest.raises(usanet.SpecError, match="absent.toml.*cannot read"):
        _native.read_spec_header(tmp_path / "absent.toml")


def _assert_unit_keys(info):
    for new, old in UNIT_KEYS.items():
        assert new in info, new
        assert old not in info, old
    for key in PLAIN_KEYS:
        assert key in info, key


@pytest.mark.parametrize("env_id", ["usanet/LangNav-v0", "usanet/LangNavWaypoint-v0"])
def test_info_and_config_keys_carry_their_units(env_id):
    env = gym.make(env_id, **SIZE)
    _, info = env.reset(seed=0)
    _assert_unit_keys(info)
    _, _, _, _, info = env.step(env.action_space.sample())
    _assert_unit_keys(info)
    assert info["sim_time_s"] >= 0.0 and info["path_length_m"] >= 0.0
    assert info["distance_to_goal_m"] >= 0.0 and info["start_geodesic_distance_m"] > 0.0
    cfg = env.unwrapped._native.config()
    for new, old in CONFIG_KEYS.items():
        assert new in cfg and old not in cfg, new
    assert cfg["max_depth_m"] == pytest.approx(float(env.observation_space["depth"].high.max()))
    vec = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", **SIZE)
    _, infos = vec.reset(seed=0)
    _assert_unit_keys(infos)
    _, _, _, _, infos = vec.step(vec.action_space.sample())
    _assert_unit_keys(infos)
    for new in UNIT_KEYS:
        assert infos[new].shape == (2,) and infos["_" + new].all(), new
    vec.close()
