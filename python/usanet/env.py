"""The gymnasium ``Env`` over the Rust ``NavEnv``."""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any, Optional

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from usanet import _native
from usanet._native import InvalidActionError


def envs_dir() -> Path:
    """The directory of the env specs: ``$USANET_ENVS_DIR`` or the repository's ``envs/``."""
    return Path(os.environ.get("USANET_ENVS_DIR", _native.shipped_envs_dir()))


def spec_path(env_id: str) -> Path:
    """The spec file declaring ``env_id`` (with or without the ``usanet/`` prefix)."""
    env_id = env_id[len("usanet/"):] if env_id.startswith("usanet/") else env_id
    for path, (found, _) in _spec_files():
        if found == env_id:
            return path
    raise _native.SpecError(f"no env spec with id `{env_id}` in {envs_dir()}")


def _spec_files() -> list[tuple[Path, tuple[str, int]]]:
    out = []
    for path in sorted(envs_dir().glob("*.toml")):
        text = path.read_text()
        m = re.search(r'^id\s*=\s*"([^"]+)"', text, re.M)
        s = re.search(r"^max_episode_steps\s*=\s*(\d+)", text, re.M)
        if m:
            out.append((path, (m.group(1), int(s.group(1)) if s else 500)))
    return out


def read_spec_ids() -> list[tuple[str, int]]:
    """``(id, max_episode_steps)`` of every spec."""
    return [ids for _, ids in _spec_files()]


def make_spaces(cfg: dict) -> tuple[spaces.Space, spaces.Dict]:
    """The action and observation spaces of an env config from ``_native``."""
    h, w, d = cfg["height"], cfg["width"], cfg["embedding_dim"]
    if cfg["action_mode"] == "discrete":
        action_space: spaces.Space = spaces.Discrete(4)
    elif cfg["action_mode"] == "waypoint":
        xlo, ylo, xhi, yhi = cfg["bounds"]
        action_space = spaces.Box(
            low=np.array([xlo, ylo, 0.0], dtype=np.float32),
            high=np.array([xhi, yhi, 1.0], dtype=np.float32),
            dtype=np.float32,
        )
    else:
        lo = np.array([-cfg["max_linear"], -cfg["max_angular"], 0.0], dtype=np.float32)
        action_space = spaces.Box(low=lo, high=-lo + np.array([0, 0, 1], np.float32), dtype=np.float32)
    obs = spaces.Dict(
        {
            "rgb": spaces.Box(0, 255, (h, w, 3), np.uint8),
            "depth": spaces.Box(0.0, np.float32(cfg["max_depth"]), (h, w, 1), np.float32),
            "pose": spaces.Box(-np.inf, np.inf, (3,), np.float32),
            "goal": spaces.Box(-1.0, 1.0, (d,), np.float32),
        }
    )
    return action_space, obs


RESET_OPTIONS = ("scene", "scene_name", "goal")


def reset_kwargs(options: Optional[dict], default_goal: Optional[str] = None) -> dict:
    """The ``_native`` reset arguments of gymnasium ``options`` (keys ``scene``: a scene path in
    any supported format, ``scene_name``: the scene inside a dataset, ``goal``: the goal text);
    any other key raises :class:`usanet.SpecError`."""
    options = dict(options or {})
    unknown = sorted(set(options) - set(RESET_OPTIONS))
    if unknown:
        raise _native.SpecError(f"unknown reset option(s) {unknown}: expected any of {list(RESET_OPTIONS)}")
    scene = options.get("scene")
    if options.get("scene_name") is not None and scene is None:
        raise _native.SpecError("reset option `scene_name` needs `scene` (the dataset's path)")
    return {
        "goal": options.get("goal", default_goal),
        "scene": None if scene is None else str(scene),
        "scene_name": options.get("scene_name"),
    }


def check_action(action_space: spaces.Space, action: Any) -> Any:
    """Validates an action's type and shape (values are checked in Rust): returns the plain
    Python value to hand to ``_native``; raises :class:`usanet.InvalidActionError`."""
    if isinstance(action_space, spaces.Discrete):
        a = np.asarray(action)
        if a.shape != () or not np.issubdtype(a.dtype, np.integer):
            raise InvalidActionError(
                f"discrete action must be an integer scalar in 0..4, got {action!r}"
            )
        return int(a)
    a = np.asarray(action, dtype=np.float64)
    if a.shape != (3,):
        raise InvalidActionError(
            f"continuous and waypoint actions must have shape (3,) [linear_mps, angular_radps, stop] "
            f"or [x_m, y_m, stop], got shape {a.shape}"
        )
    if not np.all(np.isfinite(a)):
        raise InvalidActionError(f"continuous action must be finite, got {a.tolist()}")
    if not (0.0 <= a[2] <= 1.0):
        raise InvalidActionError(f"stop component must be in [0, 1], got {a[2]}")
    return [float(x) for x in a.astype(np.float32)]


class LangNavEnv(gym.Env):
    """Language-goal navigation (ObjectNav with text goals) in a Rust-simulated scene.

    ## Action space
    ``Discrete(4)``: 0 stop, 1 forward 0.25 m, 2 turn left 30°, 3 turn right 30° (Habitat
    ObjectNav); for continuous envs ``Box([-0.3, -1.9, 0], [0.3, 1.9, 1], float32)``:
    linear m/s, angular rad/s, stop (>= 0.5 ends the episode); for waypoint envs
    (``LangNavWaypoint-v0``) ``Box([xmin, ymin, 0], [xmax, ymax, 1], float32)``: a target
    point in the world frame (within the scene's floor bounds) and stop — the robot turns in
    place towards it, then drives straight to it at the Stretch limits, stopping at the
    first contact (e.g. the next waypoint of a planner's path). Out-of-range or
    NaN actions raise :class:`usanet.InvalidActionError` (never clamped).

    ## Observation space
    ``Dict(rgb: uint8 (H, W, 3), depth: float32 (H, W, 1) metres in [0, max_depth], 0 =
    invalid, pose: float32 (3,) [x, y, yaw] the reported pose (with the spec's pose noise;
    the true pose is ``info["true_pose"]``), goal: float32 (D,) goal text embedding, D = 384
    for both encoders ``hashed`` and ``minilm`` chosen in the env file)``.

    ## Rewards
    Geodesic progress towards the goal region (metres), +2.5 on success, -0.01 per step, -0.01
    per step with a collision (weights from the spec).

    ## Episode end
    Terminated on stop (``info["success"]`` if within 1.0 m of the goal object's surface);
    truncated after ``max_episode_steps``.

    ## Arguments
    ``env_id`` (spec id), ``scene`` / ``scene_name`` (a scene for ``LangNavCustom-v0``),
    ``width`` / ``height``, ``goal`` (fixed goal text), ``render_mode`` (``"rgb_array"``).
    The goal text is in ``info["goal_text"]``.

    ``reset(seed=None, options=None)``: ``options`` may hold ``scene`` (a scene path, any
    supported format; the env stays on it), ``scene_name`` (the scene inside a dataset) and
    ``goal`` (goal text; one naming no object of the scene raises :class:`usanet.GoalError`).
    The observation space does not depend on the scene, but a waypoint env's action bounds
    are those of the scene it was made with.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(
        self,
        env_id: str = "LangNav-v0",
        scene: Optional[str] = None,
        scene_name: Optional[str] = None,
        width: Optional[int] = None,
        height: Optional[int] = None,
        goal: Optional[str] = None,
        render_mode: Optional[str] = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise _native.SpecError(f"render_mode {render_mode!r}: expected 'rgb_array' or None")
        self.render_mode = render_mode
        self._native = _native.NativeEnv(
            str(spec_path(env_id)),
            scene=None if scene is None else str(scene),
            scene_name=scene_name,
            width=width,
            height=height,
        )
        self._cfg = self._native.config()
        self._goal = goal
        self.action_space, self.observation_space = make_spaces(self._cfg)
        self._last_rgb: Optional[np.ndarray] = None
        self._closed = False

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        obs, info = self._native.reset(seed=seed, **reset_kwargs(options, self._goal))
        self._last_rgb = obs["rgb"]
        return obs, info

    def step(self, action):
        a = check_action(self.action_space, action)
        if isinstance(a, int):
            out = self._native.step_discrete(a)
        elif self._cfg["action_mode"] == "waypoint":
            out = self._native.step_waypoint(a)
        else:
            out = self._native.step_velocity(a)
        obs, reward, terminated, truncated, info = out
        self._last_rgb = obs["rgb"]
        return obs, float(reward), bool(terminated), bool(truncated), info

    def render(self):
        if self.render_mode == "rgb_array" and self._last_rgb is not None:
            return self._last_rgb.copy()
        return None

    def close(self) -> None:
        self._closed = True
