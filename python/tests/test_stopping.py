"""Deliberate stopping (the env file's ``[task] stop_hold_steps`` / ``success_on_arrival``, or
the constructor's overrides): stops short of the streak keep the robot in place, the k-th
ends the episode; arriving ends it with success when asked; a bad value names the field."""

import gymnasium as gym
import numpy as np
import pytest

import usanet

SIZE = {"width": 32, "height": 32}


def test_default_is_habitats_single_stop():
    env = gym.make("usanet/LangNav-v0", **SIZE)
    env.reset(seed=0)
    _, _, term, _, info = env.step(0)
    assert term and info["episode_step"] == 1


@pytest.mark.parametrize("vector", [False, True])
def test_stop_must_be_held_for_k_steps(vector):
    k = 3
    if vector:
        env = gym.make_vec("usanet/LangNav-v0", num_envs=2, vectorization_mode="vector_entry_point",
                           stop_hold_steps=k, **SIZE)
        stop, move = np.zeros(2, np.int64), np.ones(2, np.int64)
    else:
        env = gym.make("usanet/LangNav-v0", stop_hold_steps=k, **SIZE)
        stop, move = 0, 1
    _, info = env.reset(seed=1)
    pose = np.array(info["true_pose"])
    # k - 1 stops: no motion, no end; a move breaks the streak.
    for _ in range(k - 1):
        _, _, term, _, info = env.step(stop)
        assert not np.any(term)
        np.testing.assert_array_equal(info["true_pose"], pose)
    env.step(move)
    for i in range(k):
        _, _, term, _, info = env.step(stop)
        assert np.all(term) == (i == k - 1)
    assert np.all(info["episode_step"] == 2 * k)


def test_success_on_arrival_ends_without_a_stop():
    env = gym.make("usanet/LangNavWaypoint-v0", success_on_arrival=True, action_scale="physical", **SIZE)
    _, info = env.reset(seed=0)
    un = env.unwrapped
    for _ in range(40):
        path = un.plan()
        target = path[min(1, len(path) - 1)]
        _, reward, term, trunc, info = env.step(np.array([target[0], target[1], 0.0], np.float32))
        if term or trunc:
            break
    assert term and info["success"] and reward > 2.0
    assert info["distance_to_goal_m"] <= 1.0


@pytest.mark.parametrize("bad", [0, 5000])
def test_bad_stop_hold_steps_names_the_field(bad):
    with pytest.raises(usanet.SpecError, match="stop_hold_steps"):
        gym.make("usanet/LangNav-v0", stop_hold_steps=bad, **SIZE)
