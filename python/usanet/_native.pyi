"""Type stubs of the Rust extension ``usanet._native``."""

from os import PathLike
from typing import Any, Optional, Sequence, Union

import numpy as np

__version__: str

class UsanetError(Exception): ...
class SpecError(UsanetError): ...
class SceneError(UsanetError): ...
class InvalidActionError(UsanetError): ...
class GoalError(UsanetError): ...
class ResetNeededError(UsanetError): ...
class InternalError(UsanetError): ...

_Obs = dict[str, np.ndarray]
_Info = dict[str, Any]

class NativeEnv:
    def __init__(
        self,
        spec_path: Union[str, PathLike[str]],
        scene: Optional[str] = None,
        scene_name: Optional[str] = None,
        width: Optional[int] = None,
        height: Optional[int] = None,
        max_episode_steps: Optional[int] = None,
    ) -> None: ...
    def config(self) -> dict[str, Any]: ...
    def reset(
        self,
        seed: Optional[int] = None,
        goal: Optional[str] = None,
        scene: Optional[str] = None,
        scene_name: Optional[str] = None,
    ) -> tuple[_Obs, _Info]: ...
    def step_discrete(self, action: int) -> tuple[_Obs, float, bool, bool, _Info]: ...
    def step_velocity(self, action: Sequence[float]) -> tuple[_Obs, float, bool, bool, _Info]: ...
    def step_waypoint(self, action: Sequence[float]) -> tuple[_Obs, float, bool, bool, _Info]: ...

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
    ) -> None: ...
    def config(self) -> dict[str, Any]: ...
    def reset(
        self,
        seed: Optional[int] = None,
        goal: Optional[str] = None,
        scene: Optional[str] = None,
        scene_name: Optional[str] = None,
    ) -> tuple[_Obs, np.ndarray, np.ndarray, np.ndarray, list[_Info]]: ...
    def step_discrete(self, actions: Sequence[int]) -> tuple[_Obs, np.ndarray, np.ndarray, np.ndarray, list[_Info]]: ...
    def step_velocity(
        self, actions: Sequence[Sequence[float]]
    ) -> tuple[_Obs, np.ndarray, np.ndarray, np.ndarray, list[_Info]]: ...
    def step_waypoint(
        self, actions: Sequence[Sequence[float]]
    ) -> tuple[_Obs, np.ndarray, np.ndarray, np.ndarray, list[_Info]]: ...

def shipped_envs_dir() -> str: ...
def _panic_for_tests() -> None: ...
