"""The native vector env in every gymnasium autoreset mode against gymnasium's own
``SyncVectorEnv`` of single envs in the same mode (same seeds and actions: the same
observations, rewards, flags and infos, ``final_obs`` / ``final_info`` included), and the
constructor's checked and honoured arguments."""

import re

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import usanet

SIZE = {"width": 32, "height": 32}
N = 3
STEPS = 40


def native(env_id, mode, **kw):
    return gym.make_vec(env_id, num_envs=N, vectorization_mode="vector_entry_point",
                        autoreset_mode=mode, **SIZE, **kw)


def sync(env_id, mode, **kw):
    return gym.make_vec(env_id, num_envs=N, vectorization_mode="sync",
                        vector_kwargs={"autoreset_mode": mode}, **SIZE, **kw)


def assert_same(got, want, where):
    """``got`` equals ``want`` (obs dicts, arrays, batched infos, object arrays of obs dicts),
    dtypes of numeric arrays included; NaN equals NaN."""
    if isinstance(want, dict):
        assert isinstance(got, dict), where
        assert set(got) == set(want), (where, sorted(set(got) ^ set(want)))
        for k in want:
            assert_same(got[k], want[k], f"{where}[{k!r}]")
    elif isinstance(want, np.ndarray) and want.dtype == object:
        assert isinstance(got, np.ndarray) and got.shape == want.shape, where
        for i, (g, w) in enumerate(zip(got, want)):
            assert_same(g, w, f"{where}[{i}]")
    elif isinstance(want, (np.ndarray, np.generic)):
        got = np.asarray(got)
        assert got.shape == want.shape, (where, got.shape, want.shape)
        assert got.dtype == want.dtype, (where, got.dtype, want.dtype)
        np.testing.assert_array_equal(got, want, err_msg=where)
    elif isinstance(want, (tuple, list)):
        assert len(got) == len(want), where
        for i, (g, w) in enumerate(zip(got, want)):
            assert_same(g, w, f"{where}[{i}]")
    else:
        assert got == want or (want != want and got != got), (where, got, want)


def compare_rollouts(env_id, mode, seed=5, **kw):
    a, b = native(env_id, mode, **kw), sync(env_id, mode, **kw)
    assert a.metadata["autoreset_mode"] == mode
    assert b.metadata["autoreset_mode"] == mode
    assert_same(a.reset(seed=seed), b.reset(seed=seed), "reset")
    b.action_space.seed(seed)
    ends = 0
    for t in range(STEPS):
        action = b.action_space.sample()
        got, want = a.step(action), b.step(action)
        assert_same(got, want, f"step {t}")
        done = np.logical_or(want[2], want[3])
        ends += int(done.sum())
        if mode == AutoresetMode.SAME_STEP:
            assert ("final_obs" in want[4]) == bool(done.any())
        if mode == AutoresetMode.DISABLED and done.any():
            with pytest.raises(usanet.ResetNeededError, match="reset_mask"):
                a.step(action)
            opts = {"reset_mask": done.copy()}
            assert_same(a.reset(options=dict(opts)), b.reset(options=dict(opts)), f"masked reset {t}")
    assert ends >= 3, f"only {ends} episode ends in {STEPS} steps: the test saw too few autoresets"
    a.close()
    b.close()


@pytest.mark.parametrize("mode", list(AutoresetMode), ids=lambda m: m.name)
@pytest.mark.parametrize("env_id", ["usanet/LangNav-v0", "usanet/LangNavContinuous-v0"])
def test_every_autoreset_mode_equals_sync_vector_env(env_id, mode):
    compare_rollouts(env_id, mode, max_episode_steps=6)


@pytest.mark.parametrize("mode", list(AutoresetMode), ids=lambda m: m.name)
def test_autoreset_mode_with_observation_options_equals_sync(mode):
    compare_rollouts("usanet/LangNav-v0", mode, depth_format="uint8", goal_format="text")


def test_same_step_final_obs_is_the_ended_episode():
    env = native("usanet/LangNav-v0", AutoresetMode.SAME_STEP)
    env.reset(seed=0)
    stop = np.zeros(N, dtype=np.int64)  # STOP ends every episode at once
    obs, rewards, term, trunc, infos = env.step(stop)
    assert term.all() and not trunc.any()
    assert infos["_final_obs"].all() and infos["_final_info"].all()
    # The row is the new episode (step 0); the final info is the ended one (step 1).
    assert (infos["episode_step"] == 0).all()
    assert (infos["final_info"]["episode_step"] == 1).all()
    for i in range(N):
        assert set(infos["final_obs"][i]) == set(obs)
    # The next step is a real step of the new episode, not an ignored reset step.
    _, _, term2, _, infos2 = env.step(np.ones(N, dtype=np.int64))
    assert (infos2["episode_step"] == 1).all() and not term2.any()


def test_reset_mask_shape_and_dtype_are_checked():
    env = native("usanet/LangNav-v0", AutoresetMode.DISABLED)
    env.reset(seed=0)
    with pytest.raises(TypeError, match="numpy array"):
        env.reset(options={"reset_mask": [True] * N})
    with pytest.raises(ValueError, match="shape"):
        env.reset(options={"reset_mask": np.ones(N + 1, bool)})
    with pytest.raises(ValueError, match="at least one True"):
        env.reset(options={"reset_mask": np.zeros(N, bool)})


@pytest.mark.parametrize("mode, want", [
    ("NextStep", AutoresetMode.NEXT_STEP), ("SAME_STEP", AutoresetMode.SAME_STEP),
    ("disabled", AutoresetMode.DISABLED), (AutoresetMode.SAME_STEP, AutoresetMode.SAME_STEP),
])
def test_autoreset_mode_by_value_or_name(mode, want):
    env = native("usanet/LangNav-v0", mode)
    assert env.metadata["autoreset_mode"] is want


def test_bad_autoreset_mode_names_the_accepted_ones():
    with pytest.raises(usanet.SpecError, match="SAME_STEP"):
        native("usanet/LangNav-v0", "sometimes")


@pytest.mark.parametrize("vector", [False, True])
def test_unknown_keyword_is_a_type_error_naming_the_accepted_ones(vector):
    with pytest.raises(TypeError, match="widht") as e:
        if vector:
            gym.make_vec("usanet/LangNav-v0", num_envs=2, vectorization_mode="vector_entry_point", widht=64)
        else:
            gym.make("usanet/LangNav-v0", widht=64)
    accepted = str(e.value).split("accepted: ", 1)[1]
    for name in ("width", "height", "goal", "depth_format", "encoder"):
        assert re.search(rf"\b{name}\b", accepted), (name, accepted)
    assert ("autoreset_mode" in accepted) == vector


def test_goal_is_honoured_by_the_vector_env_in_every_reset():
    goal = "go to the sofa"
    for mode in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
        env = native("usanet/LangNav-v0", mode, goal=goal)
        _, infos = env.reset(seed=0)
        assert list(infos["goal_text"]) == [goal] * N
        env.action_space.seed(0)
        ends = 0
        for _ in range(20):
            _, _, term, trunc, infos = env.step(env.action_space.sample())
            ends += int(np.logical_or(term, trunc).sum())
            assert list(infos["goal_text"]) == [goal] * N
            assert set(infos["goal_label"]) == {"sofa"}
        assert ends > 0


@pytest.mark.parametrize("vector", [False, True])
def test_sizes_and_sensors_are_honoured(vector):
    kw = {"width": 24, "height": 16, "depth_format": "uint8", "rgbd": False}
    if vector:
        env = gym.make_vec("usanet/LangNav-v0", num_envs=2, vectorization_mode="vector_entry_point", **kw)
        obs, _ = env.reset(seed=0)
        assert obs["rgb"].shape == (2, 16, 24, 3) and obs["depth"].shape == (2, 16, 24, 1)
    else:
        env = gym.make("usanet/LangNav-v0", **kw)
        obs, _ = env.reset(seed=0)
        assert obs["rgb"].shape == (16, 24, 3) and obs["depth"].shape == (16, 24, 1)
    assert obs["depth"].dtype == np.uint8


def test_vector_infos_are_float_arrays_with_nan_not_none():
    env = native("usanet/LangNav-v0", AutoresetMode.NEXT_STEP)
    _, infos = env.reset(seed=0)
    for key in ("geodesic_distance_m", "start_geodesic_distance_m", "distance_to_goal_m", "spl", "soft_spl"):
        assert infos[key].dtype == np.float64, key
    single = gym.make("usanet/LangNav-v0", **SIZE)
    _, info = single.reset(seed=0)
    assert isinstance(info["geodesic_distance_m"], float)


def test_vector_render_tiles_the_envs_frames():
    env = gym.make_vec("usanet/LangNav-v0", num_envs=3, vectorization_mode="vector_entry_point",
                       render_mode="rgb_array", **SIZE)
    assert env.render() is None  # before reset
    obs, _ = env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (64, 64, 3) and frame.dtype == np.uint8
    np.testing.assert_array_equal(frame[:32, :32], obs["rgb"][0])
    np.testing.assert_array_equal(frame[:32, 32:], obs["rgb"][1])
    np.testing.assert_array_equal(frame[32:, :32], obs["rgb"][2])
    assert not frame[32:, 32:].any()


def test_list_seeds_seed_each_env():
    seeds = [11, 4, 9]
    a = native("usanet/LangNav-v0", AutoresetMode.NEXT_STEP)
    b = sync("usanet/LangNav-v0", AutoresetMode.NEXT_STEP)
    assert_same(a.reset(seed=seeds), b.reset(seed=seeds), "list seeds")
