"""usanet: gymnasium environments for language-goal robot navigation, simulated in Rust.

Importing the package registers every shipped spec (``usanet/LangNav-v0``,
``usanet/LangNavContinuous-v0``, ``usanet/LangNavWaypoint-v0``, ``usanet/LangNavCustom-v0``:
the shipped kitchen unless given ``scene="path"``; ``usanet/LangNavHouses-v0``: generated houses of
a ``split``, :func:`split_houses`, :func:`generate_scene`) and those of ``$USANET_ENVS_DIR`` with
gymnasium, each with a ``vector_entry_point`` backed by the Rust vector env. The specs and
their scenes are package data (:func:`shipped_envs_dir`, :func:`shipped_assets_dir`).

Errors are :class:`UsanetError` s (a ``gymnasium.error.Error``), one subclass per family
(:mod:`usanet.errors`): :class:`InvalidActionError` is also a
``gymnasium.error.InvalidAction``, :class:`ResetNeededError` a ``gymnasium.error.ResetNeeded``.
"""

from usanet._native import __version__, generate_scene
from usanet.errors import (
    GoalError,
    InternalError,
    InvalidActionError,
    ResetNeededError,
    SceneError,
    SpecError,
    UsanetError,
)
from usanet.env import ENCODERS, ActionScaler, EncoderFallbackWarning, LangNavEnv, read_episodes
from usanet.specs import (
    envs_dir,
    envs_dirs,
    shipped_assets_dir,
    shipped_envs_dir,
    shipped_scene,
    spec_path,
)
from usanet.vector import LangNavVectorEnv
from usanet.houses import split_houses
from usanet.registration import ENV_IDS, register_envs

register_envs()

__all__ = [
    "ActionScaler",
    "ENCODERS",
    "ENV_IDS",
    "EncoderFallbackWarning",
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
    "generate_scene",
    "split_houses",
    "read_episodes",
    "envs_dirs",
    "register_envs",
    "shipped_assets_dir",
    "shipped_envs_dir",
    "shipped_scene",
    "spec_path",
]
