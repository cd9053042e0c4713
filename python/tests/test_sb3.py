"""``usanet.sb3``: the SB3 ``VecEnv`` over the native vector env against SB3's own
``DummyVecEnv`` over single envs (same seeds and actions: the same observations, rewards,
dones and infos, ``terminal_observation`` included), its methods, and SB3's ``check_env``.

Skipped when Stable-Baselines3 is not installed, unless ``USANET_REQUIRE_SB3`` is set (CI sets
it: there a missing SB3 fails)."""

import os
import warnings

import gymnasium as gym
import numpy as np
import pytest

try:
    import stable_baselines3  # noqa: F401
    from stable_baselines3.common.env_checker import check_env as sb3_check_env
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor
except ImportError:
    if os.environ.get("USANET_REQUIRE_SB3"):
        raise
    pytest.skip("Stable-Baselines3 is not installed (pip install stable-baselines3; CI sets "
                "USANET_REQUIRE_SB3=1 and installs it)", allow_module_level=True)

import usanet
from usanet.sb3 import UsanetVecEnv, make_vec_env

SIZE = {"width": 32, "height": 32}
N = 3


def dummy(env_id, **kw):
    kw = {"depth_format": "uint8", **SIZE, **kw}
    return DummyVecEnv([lambda: gym.make(env_id, **kw) for _ in range(N)])


def same(got, want, where):
    if isinstance(want, dict):
        assert set(got) == set(want), (where, sorted(set(got) ^ set(want)))
        for k in want:
            same(got[k], want[k], f"{where}[{k!r}]")
    elif isinstance(want, (np.ndarray, np.generic)):
        got = np.asarray(got)
        assert got.shape == want.shape and got.dtype == want.dtype, (where, got.dtype, want.dtype)
        np.testing.assert_array_equal(got, want, err_msg=where)
    elif isinstance(want, list):
        assert len(got) == len(want), where
        for i, (g, w) in enumerate(zip(got, want)):
            same(g, w, f"{where}[{i}]")
    else:
        assert got == want or (want != want and got != got), (where, got, want)


@pytest.mark.parametrize("env_id", ["usanet/LangNav-v0", "usanet/LangNavContinuous-v0"])
def test_adapter_equals_dummy_vec_env(env_id):
    a = make_vec_env(env_id, N, monitor=False, **SIZE, max_episode_steps=6)
    b = dummy(env_id, max_episode_steps=6)
    assert isinstance(a, UsanetVecEnv)
    assert a.observation_space == b.observation_space and a.action_space == b.action_space
    assert a.seed(21) == b.seed(21)
    same(a.reset(), b.reset(), "reset")
    same(a.reset_infos, b.reset_infos, "reset_infos")
    b.action_space.seed(3)
    dones, terminal = 0, 0
    for t in range(30):
        actions = np.stack([b.action_space.sample() for _ in range(N)])
        got, want = a.step(actions), b.step(actions)
        for k, (g, w) in enumerate(zip(got, want)):
            same(g, w, f"step {t} part {k}")
        same(a.reset_infos, b.reset_infos, f"step {t} reset_infos")
        dones += int(want[2].sum())
        terminal += sum("terminal_observation" in i for i in got[3])
    assert dones >= 3, "too few episode ends to compare terminal observations"
    assert terminal == dones


def test_adapter_methods():
    env = make_vec_env("usanet/LangNav-v0", 2, monitor=False, render_mode="rgb_array", **SIZE)
    assert env.get_attr("render_mode") == ["rgb_array", "rgb_array"]
    assert env.get_attr("observation_space", indices=[1]) == [env.observation_space]
    assert env.env_is_wrapped(gym.Wrapper) == [False, False]
    obs = env.reset()
    frames = env.env_method("render")
    np.testing.assert_array_equal(frames[1], obs["rgb"][1])
    tiled = env.render()
    assert tiled.shape[2] == 3 and tiled.shape[0] >= 32
    with pytest.raises(AttributeError, match="venv"):
        env.env_method("plan")
    monitored = make_vec_env("usanet/LangNav-v0", 2, seed=0, **SIZE)
    assert isinstance(monitored, VecMonitor)
    monitored.reset()
    stop = np.zeros(2, dtype=np.int64)
    _, _, dones, infos = monitored.step(stop)
    assert dones.all() and all(i["episode"]["l"] == 1 for i in infos)


def test_sb3_check_env_without_warnings_on_uint8_depth():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # 64x64: SB3's CNN needs at least 36x36 (it warns below that).
        sb3_check_env(gym.make("usanet/LangNav-v0", width=64, height=64, depth_format="uint8"), warn=True)


def test_ppo_learns_a_few_steps_on_the_adapter():
    from stable_baselines3 import PPO

    env = make_vec_env("usanet/LangNav-v0", 2, seed=0, width=64, height=64)
    model = PPO("MultiInputPolicy", env, n_steps=16, batch_size=16, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=64)
    assert model.num_timesteps >= 64
