"""usanet: gymnasium environments for language-goal robot navigation, simulated in Rust.

Importing the package registers ``usanet/LangNav-v0``, ``usanet/LangNavContinuous-v0`` and
``usanet/LangNavCustom-v0`` (pass ``scene="path"``) with gymnasium, each with a
``vector_entry_point`` backed by the Rust vector env.
"""

from usanet._native import (
    GoalError,
    InternalError,
    InvalidActionError,
    ResetNeededError,
    SceneError,
    SpecError,
    UsanetError,
    __version__,
)
from usanet.env import LangNavEnv, envs_dir, spec_path
from usanet.vector import LangNavVectorEnv
from usanet.registration import ENV_IDS, register_envs

register_envs()

__all__ = [
    "ENV_IDS",
    "GoalError",
    "InternalError",
    "InvalidActionError",
    "LangNavEnv",
    "LangNavVectorEnv",
    "ResetNeededError",
    "SceneError",
    "SpecError",
    "UsanetError",
    "__version__",
    "envs_dir",
    "register_envs",
    "spec_path",
]
