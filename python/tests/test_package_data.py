"""The installed package ships every scene its env specs name, and every shipped scene dataset
of the repository (apartment, kitchen, office), each loadable by name."""


from pathlib import Path

import gymnasium as gym
import pytest

import usanet

tomllib = pytest.importorskip("tomllib")


def test_every_spec_scene_is_package_data():
    for spec in sorted(usanet.shipped_envs_dir().glob("*.toml")):
        scene = tomllib.loads(spec.read_text()).get("scene", {})
        if "path" in scene:
            path = (spec.parent / scene["path"]).resolve()
            assert path.is_file(), f"{spec.name} names {scene['path']}, missing from the package"


@pytest.mark.parametrize("name", ["apartment", "kitchen", "office"])
def test_every_shipped_scene_loads(name):
    path, scene_name = usanet.shipped_scene(name)
    assert Path(path).is_file()
    env = gym.make("usanet/LangNavCustom-v0", scene=str(path), scene_name=scene_name, width=16, height=16)
    _, info = env.reset(seed=0)
    assert info["goal_label"]
