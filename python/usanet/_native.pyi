"""Type stubs of the Rust extension ``usanet._native``.

Its errors are the classes of :mod:`usanet.errors` (imported by the extension on first use).
"""

from os import PathLike
from typing import Any, Optional, Sequence, Union

import numpy as np

__version__: str

_Obs = dict[str, np.ndarray]
_Info = dict[str, Any]
#: A discrete index, or ``[linear_mps, angular_radps, stop]`` / ``[x_m, y_m, stop]``.
_Action = Union[int, Sequence[float]]

class NativeEnv:
    def __init__(
        self,
        spec_path: Union[str, PathLike[str]],
        scene: Optional[str] = None,
        scene_name: Optional[str] = None,
        width: Optional[int] = None,
        height: Optional[int] = None,
        max_episode_steps: Optional[int] = None,
        encoder: Optional[str] = None,
        phrasings: Optional[str] = None,
        stop_hold_steps: Optional[int] = None,
        success_on_arrival: Optional[bool] = None,
        split: Optional[str] = None,
        action_scale: Optional[str] = None,
    ) -> None: ...
    def config(self) -> dict[str, Any]: ...
    def space_spec(self) -> str:
        """The env's spaces (Rust's ``SpaceSpec``) as JSON: ``observation`` (a list of ``key``,
        ``shape``, ``dtype``, ``low``, ``high``), ``action_mode``, ``action_scale``, ``action``
        and ``physical_action``."""
        ...
    def to_physical(self, action: _Action) -> _Action:
        """The physical action of a value of the declared action space, checked as ``step``
        checks it."""
        ...
    def to_normalized(self, action: Sequence[float]) -> list[float]: ...
    def reset(
        self,
        seed: Optional[int] = None,
        goal: Optional[str] = None,
        scene: Optional[str] = None,
        scene_name: Optional[str] = None,
        episode_json: Optional[str] = None,
        episode_index: Optional[int] = None,
    ) -> tuple[_Obs, _Info]: ...
    def step(self, action: _Action) -> tuple[_Obs, float, bool, bool, _Info]:
        """One step in the env's action mode and scale (``action_scale``; physical units by
        default): an ``int`` 0..4 for a discrete env, ``[linear_mps, angular_radps, stop]`` or
        ``[x_m, y_m, stop]`` (stop >= 0.5) for a continuous or waypoint one (normalised:
        ``[u, v, s]`` in [-1, 1], ``s > 0`` stops); raises ``InvalidActionError`` otherwise."""
        ...
    def plan(self) -> np.ndarray: ...
    def planner_name(self) -> str: ...
    def episode_count(self) -> int: ...
    def class_labels(self) -> list[tuple[int, str]]: ...
    def instance_labels(self) -> list[tuple[int, str, int]]: ...
    def generate_episodes(self, path: str, count: int, seed: int) -> None: ...
    def render_frames(self, frames: int, depth_only: bool = False) -> None: ...

class NativeVecEnv:
    def __init__(
        self,
        spec_path: Union[str, PathLike[str]],
        num_envs: int,
        scene: Optional[str] = None,
        scene_name: Optional[str] = None,
        width: Optional[int] = None,
        height: Optional[int] = None,
        max_episode_steps: Optional[int] = None,
        encoder: Optional[str] = None,
        phrasings: Optional[str] = None,
        autoreset_mode: Optional[str] = None,
        goal: Optional[str] = None,
        stop_hold_steps: Optional[int] = None,
        success_on_arrival: Optional[bool] = None,
        split: Optional[str] = None,
        action_scale: Optional[str] = None,
    ) -> None: ...
    def config(self) -> dict[str, Any]: ...
    def space_spec(self) -> str: ...
    def autoreset_mode(self) -> str:
        """gymnasium's AutoresetMode value: ``"NextStep"``, ``"SameStep"`` or ``"Disabled"``."""
        ...
    def needs_reset(self) -> list[bool]: ...
    def reset(
        self,
        seeds: Optional[Sequence[Optional[int]]] = None,
        goal: Optional[str] = None,
        scene: Optional[str] = None,
        scene_name: Optional[str] = None,
        episodes: Optional[Sequence[tuple[Optional[str], Optional[int]]]] = None,
        mask: Optional[Sequence[bool]] = None,
        scenes: Optional[Sequence[str]] = None,
    ) -> tuple[_Obs, np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray], list[Any]]:
        """A row per reset env (every env, or those where ``mask`` is true)."""
        ...
    def step(
        self, actions: Sequence[_Action]
    ) -> tuple[_Obs, np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray], list[tuple[int, _Obs, dict[str, Any]]]]:
        """One step of every env, one action per env as :meth:`NativeEnv.step` takes it; the
        last element holds ``(env, final_obs, final_info)`` of each episode a SAME_STEP step
        ended and reset."""
        ...

def read_episodes(path: str) -> str: ...
def spec_search_dirs(shipped: str) -> list[str]:
    """The folders an env id is looked up in: ``$USANET_ENVS_DIR``'s, then ``shipped``."""
    ...

def locate_spec(id_or_path: str, shipped: str) -> str:
    """The spec file of a ``.toml`` path or an id looked up in :func:`spec_search_dirs`; raises
    ``SpecError`` naming the folders and the known ids."""
    ...

def read_spec_header(path: Union[str, PathLike[str]]) -> tuple[str, int]:
    """``(id, max_episode_steps)`` of a spec file, read and checked by the Rust loader; raises
    ``SpecError`` naming the file and field."""
    ...
def generate_scene(
    preset: str, seed: int, out: Optional[Union[str, PathLike[str]]] = None, force: bool = False
) -> dict[str, Any]:
    """A generated house (``name``, ``preset``, ``seed``, ``rooms``, ``doors``, ``objects``,
    ``triangles``), written as a Habitat scene dataset into ``out`` when given
    (``dataset_config``: its path)."""
    ...
def split_houses(spec_path: str, split: str, count: Optional[int] = None) -> list[str]: ...
def rollout_mapping(
    spec_path: str,
    episodes: int = 1,
    seed: int = 0,
    split: Optional[str] = None,
    config_json: Optional[str] = None,
) -> str: ...
def _panic_for_tests() -> None: ...

#: Bound of the pose observation's x and y, metres (``usanet::env::POSE_LIMIT_M``).
POSE_LIMIT_M: float

def action_to_physical(low: Sequence[float], high: Sequence[float], uv: Sequence[float]) -> list[float]: ...
def action_from_physical(low: Sequence[float], high: Sequence[float], ab: Sequence[float]) -> list[float]: ...
