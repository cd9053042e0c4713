"""Episodes that travel: an episode naming the env's held scene by id replays on it, wherever
its file says the scene lies (a set written in another checkout); a scene the env does not
hold is still loaded from the episode's path, and a missing one is a SceneError."""

import gzip
import json

import gymnasium as gym
import numpy as np
import pytest

import usanet

SIZE = {"width": 32, "height": 32}


def _moved(ep, folder):
    """``ep`` as written in another checkout: its scene file under ``folder``."""
    ep = dict(ep)
    name = ep["scene_dataset_config"].replace("\\\\", "/").rsplit("/", 1)[-1]
    ep["scene_dataset_config"] = f"{folder}/{name}"
    return ep


def test_an_episode_naming_the_held_scene_replays_wherever_its_file_came_from(tmp_path):
    env = gym.make("usanet/LangNav-v0", **SIZE)
    path = tmp_path / "eval.json.gz"
    env.unwrapped.generate_episodes(str(path), 3, seed=5)
    eps = usanet.read_episodes(str(path))["episodes"]
    for i, ep in enumerate(eps):
        _, want = env.reset(seed=5 + i)
        moved = _moved(ep, "/nonexistent/other-checkout/assets/apartment")
        _, got = env.reset(options={"episode": moved})
        np.testing.assert_allclose(got["true_pose"], want["true_pose"], atol=1e-4)
        assert got["goal_text"] == want["goal_text"]
    # The same by a relative path, as `usanet episodes generate` writes it, read from a file.
    raw = json.loads(gzip.open(path).read())
    raw["episodes"] = [_moved(e, "../../elsewhere/assets/apartment") for e in raw["episodes"]]
    moved_file = tmp_path / "moved.json.gz"
    moved_file.write_bytes(gzip.compress(json.dumps(raw).encode()))
    ep = usanet.read_episodes(str(moved_file))["episodes"][0]
    _, info = env.reset(options={"episode": ep})
    assert info["episode_step"] == 0


def test_an_episode_of_a_scene_the_env_does_not_hold_needs_its_file(tmp_path):
    env = gym.make("usanet/LangNav-v0", **SIZE)
    path = tmp_path / "eval.json.gz"
    env.unwrapped.generate_episodes(str(path), 1, seed=0)
    ep = usanet.read_episodes(str(path))["episodes"][0]
    other = dict(ep, scene_id="apartment_2")
    other = _moved(other, str(tmp_path / "missing"))
    with pytest.raises(usanet.SceneError):
        env.reset(options={"episode": other})
