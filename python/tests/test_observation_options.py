"""Observation options: depth as float metres or a scaled uint8 image, one RGB-D image, the
goal as an embedding or as text; each passes gymnasium's ``check_env`` without a warning and
holds what the default observation holds."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env

import usanet

SIZE = {"width": 32, "height": 32}


@pytest.mark.parametrize("kw", [
    {"depth_format": "uint8"},
    {"rgbd": True},
    {"goal_format": "text"},
    {"depth_format": "uint8", "goal_format": "text"},
], ids=str)
def test_check_env_passes_without_warnings(kw):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make("usanet/LangNav-v0", **SIZE, **kw)
        check_env(env.unwrapped, skip_render_check=True)


def test_uint8_depth_is_the_float_depth_scaled():
    plain = gym.make("usanet/LangNav-v0", **SIZE)
    image = gym.make("usanet/LangNav-v0", **SIZE, depth_format="uint8")
    rgbd = gym.make("usanet/LangNav-v0", **SIZE, rgbd=True)
    (o1, _), (o2, _), (o3, _) = plain.reset(seed=3), image.reset(seed=3), rgbd.reset(seed=3)
    max_m = plain.observation_space["depth"].high.max()
    assert image.observation_space["depth"] == spaces.Box(0, 255, (32, 32, 1), np.uint8)
    assert o2["depth"].dtype == np.uint8
    # metres = value * max_depth / 255, within half a step; invalid (0) stays 0.
    np.testing.assert_allclose(o2["depth"] * (max_m / 255.0), o1["depth"], atol=0.5 * max_m / 255 + 1e-6)
    assert (o2["depth"][o1["depth"] == 0] == 0).all()
    assert set(o3) == {"rgbd", "pose", "goal"} and o3["rgbd"].shape == (32, 32, 4)
    np.testing.assert_array_equal(o3["rgbd"][..., :3], o1["rgb"])
    np.testing.assert_array_equal(o3["rgbd"][..., 3:], o2["depth"])


def test_goal_as_text():
    env = gym.make("usanet/LangNav-v0", **SIZE, goal_format="text", goal="go to the sofa")
    obs, info = env.reset(seed=0)
    assert isinstance(env.observation_space["goal"], spaces.Text)
    assert obs["goal"] == "go to the sofa" == info["goal_text"]
    assert env.observation_space["goal"].contains(obs["goal"])
    vec = gym.make_vec("usanet/LangNav-v0", num_envs=2, vectorization_mode="vector_entry_point",
                       **SIZE, goal_format="text")
    obs, infos = vec.reset(seed=0)
    assert obs["goal"] == tuple(infos["goal_text"])
    assert vec.observation_space.contains(obs)


@pytest.mark.parametrize("kw, field", [
    ({"depth_format": "u8"}, "depth_format"),
    ({"goal_format": "words"}, "goal_format"),
    ({"rgbd": "yes"}, "rgbd"),
])
def test_bad_observation_options_name_the_field(kw, field):
    with pytest.raises(usanet.SpecError, match=field):
        gym.make("usanet/LangNav-v0", **SIZE, **kw)
