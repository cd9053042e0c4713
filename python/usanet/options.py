"""Constructor options shared by :class:`usanet.LangNavEnv` and :class:`usanet.LangNavVectorEnv`:
checked keyword arguments and the observation formats (depth as float metres or a uint8 image,
an RGB-D image, the goal as an embedding or as text)."""

from __future__ import annotations

import string
from typing import Any, Iterable, Optional

import numpy as np
from gymnasium import spaces

from usanet.errors import SpecError

#: Depth formats (``depth_format=``): ``"float"`` — float32 metres in ``[0, max_depth_m]``, 0 =
#: invalid (the default) — or ``"uint8"`` — ``round(depth_m / max_depth_m * 255)`` as a uint8
#: ``(H, W, 1)`` image (metres = value * max_depth_m / 255, 0 = invalid; the form SB3's CNN
#: policies and ``check_env`` take as an image).
DEPTH_FORMATS = ("float", "uint8")

#: Goal formats (``goal_format=``): ``"embedding"`` — the float32 text embedding (the default) —
#: or ``"text"`` — the goal text itself, a :class:`gymnasium.spaces.Text` of up to
#: :data:`GOAL_TEXT_MAX` printable ASCII characters (space included).
GOAL_FORMATS = ("embedding", "text")

#: Longest goal text of ``goal_format="text"``.
GOAL_TEXT_MAX = 256

#: The characters of a ``goal_format="text"`` goal: printable ASCII, space included.
GOAL_CHARSET = "".join(c for c in string.printable if c == " " or not c.isspace())


def check_kwargs(cls_name: str, unknown: dict, accepted: Iterable[str]) -> None:
    """Raises ``TypeError`` naming every unknown keyword argument and the accepted ones."""
    if unknown:
        names = ", ".join(repr(k) for k in sorted(unknown))
        raise TypeError(
            f"{cls_name}() got unexpected keyword argument(s) {names}; accepted: "
            f"{', '.join(sorted(accepted))}"
        )


def _choice(name: str, value: Any, allowed: tuple) -> str:
    if value not in allowed:
        raise SpecError(f"{name} {value!r}: expected one of {list(allowed)}")
    return value


class ObservationFormat:
    """How the native observation dict (``rgb``, float ``depth``, ``pose``, embedding ``goal``,
    optional ``semantic`` / ``class``) is handed to the user.

    ``depth_format``: see :data:`DEPTH_FORMATS`; ``rgbd``: ``True`` replaces ``rgb`` and
    ``depth`` with one uint8 ``rgbd`` image ``(H, W, 4)`` (RGB, then depth scaled as
    ``depth_format="uint8"``); ``goal_format``: see :data:`GOAL_FORMATS`.
    """

    def __init__(self, depth_format: str = "float", rgbd: bool = False, goal_format: str = "embedding") -> None:
        self.depth_format = _choice("depth_format", depth_format, DEPTH_FORMATS)
        self.goal_format = _choice("goal_format", goal_format, GOAL_FORMATS)
        if not isinstance(rgbd, (bool, np.bool_)):
            raise SpecError(f"rgbd {rgbd!r}: expected True or False")
        self.rgbd = bool(rgbd)
        self.max_depth_m = 1.0

    @property
    def identity(self) -> bool:
        """Whether observations pass unchanged."""
        return self.depth_format == "float" and not self.rgbd and self.goal_format == "embedding"

    def space(self, native: spaces.Dict, max_depth_m: float) -> spaces.Dict:
        """The observation space of the native space ``native``."""
        self.max_depth_m = float(max_depth_m)
        out = dict(native.spaces)
        rgb = out["rgb"]
        h, w = rgb.shape[:2]
        if self.rgbd:
            del out["rgb"], out["depth"]
            out = {"rgbd": spaces.Box(0, 255, (h, w, 4), np.uint8), **out}
        elif self.depth_format == "uint8":
            out["depth"] = spaces.Box(0, 255, (h, w, 1), np.uint8)
        if self.goal_format == "text":
            out["goal"] = spaces.Text(max_length=GOAL_TEXT_MAX, min_length=0, charset=GOAL_CHARSET)
        return spaces.Dict(out)

    def depth_u8(self, depth_m: np.ndarray) -> np.ndarray:
        """Float depth in metres (any shape) as uint8, ``round(d / max_depth_m * 255)``."""
        scaled = np.rint(np.asarray(depth_m, np.float32) * np.float32(255.0 / self.max_depth_m))
        return np.clip(scaled, 0, 255).astype(np.uint8)

    def apply(self, obs: dict, goal_text: Any) -> dict:
        """One env's (or, with arrays batched on a first axis and ``goal_text`` a sequence, a
        batch's) native observation in this format."""
        if self.identity:
            return obs
        obs = dict(obs)
        if self.rgbd:
            rgb, depth = obs.pop("rgb"), obs.pop("depth")
            obs = {"rgbd": np.concatenate([rgb, self.depth_u8(depth)], axis=-1), **obs}
        elif self.depth_format == "uint8":
            obs["depth"] = self.depth_u8(obs["depth"])
        if self.goal_format == "text":
            if isinstance(goal_text, str):
                obs["goal"] = goal_text[:GOAL_TEXT_MAX]
            else:
                obs["goal"] = tuple(str(t)[:GOAL_TEXT_MAX] for t in goal_text)
        return obs


def observation_kwargs(depth_format: Optional[str], rgbd: Optional[bool], goal_format: Optional[str]) -> ObservationFormat:
    """The :class:`ObservationFormat` of constructor arguments (``None``: the default)."""
    return ObservationFormat(
        depth_format="float" if depth_format is None else depth_format,
        rgbd=False if rgbd is None else rgbd,
        goal_format="embedding" if goal_format is None else goal_format,
    )
