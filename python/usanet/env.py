"""The gymnasium ``Env`` over the Rust ``NavEnv``."""

from __future__ import annotations

import json
import warnings
from typing import Any, Optional

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from usanet import _native
from usanet.errors import SpecError
from usanet.options import ObservationFormat, check_kwargs, observation_kwargs
from usanet.specs import envs_dirs, spec_files, spec_path


#: Bound of the pose observation's x and y, metres: the world frame within +-1 km, the same
#: for every scene (so that a scene switched in ``reset`` keeps the space). Rust's
#: ``usanet::env::POSE_LIMIT_M``.
POSE_LIMIT_M = float(_native.POSE_LIMIT_M)

#: Action parameterisations: ``"normalized"`` (every component in [-1, 1], the default of
#: the registered ids) or ``"physical"`` (SI units, as the Rust env takes them).
ACTION_SCALES = ("normalized", "physical")


def read_spec_ids() -> list[tuple[str, int]]:
    """``(id, max_episode_steps)`` of every spec in :func:`usanet.envs_dirs` (first wins)."""
    seen: dict[str, int] = {}
    for folder in envs_dirs():
        for _, env_id, steps in spec_files(folder):
            seen.setdefault(env_id, steps)
    return list(seen.items())


def _box(shape, dtype: str, low: list, high: list) -> spaces.Box:
    """A gymnasium ``Box`` of a Rust ``ObservationSpace`` / action box: one bound for every
    element, or one per element of the last axis."""
    dt = np.dtype(dtype)

    def bound(values: list):
        if len(values) == 1:
            return int(values[0]) if np.issubdtype(dt, np.integer) else dt.type(values[0])
        return np.broadcast_to(np.array(values, dtype=dt), tuple(shape)).copy()

    return spaces.Box(low=bound(low), high=bound(high), shape=tuple(shape), dtype=dt)


def _action_space(desc: dict) -> spaces.Space:
    if desc["type"] == "discrete":
        return spaces.Discrete(desc["n"])
    return _box((3,), "float32", desc["low"], desc["high"])


def make_spaces(space_spec: str) -> tuple[spaces.Space, spaces.Dict, spaces.Space]:
    """The gymnasium spaces of the JSON of a Rust ``SpaceSpec`` (``_native.NativeEnv.space_spec``,
    the one description of the spaces, the pose bounds and the action scaling): the declared
    action space (``Box(-1, 1, (3,))`` for normalised continuous and waypoint actions), the
    observation space and the physical action space."""
    spec = json.loads(space_spec)
    obs = spaces.Dict(
        {o["key"]: _box(o["shape"], o["dtype"], o["low"], o["high"]) for o in spec["observation"]}
    )
    return _action_space(spec["action"]), obs, _action_space(spec["physical_action"])


class ActionScaler:
    """Maps normalised continuous/waypoint actions to physical ones and back.

    Normalised actions are ``[u, v, s]`` in [-1, 1]: for velocity control linear =
    ``u * max_linear_mps``, angular = ``v * max_angular_radps``; for waypoints ``u, v`` span
    the scene's floor bounds (-1 the low edge, 1 the high edge); ``s > 0`` stops (so an
    all-zero action keeps going). Physical actions are ``[linear_mps, angular_radps, stop]``
    or ``[x_m, y_m, stop]`` with stop >= 0.5.

    The scaling is Rust's (``usanet::env::ActionSpace::to_physical``), the one the envs
    step with; nothing is checked here (the env's step checks the physical action).
    """

    def __init__(self, physical: spaces.Box) -> None:
        self.low = [float(x) for x in physical.low]
        self.high = [float(x) for x in physical.high]

    def to_physical(self, action: np.ndarray) -> np.ndarray:
        """A normalised action (float, shape (3,)) as a physical float32 action."""
        a = [float(x) for x in np.asarray(action, dtype=np.float64)]
        x, y = _native.action_to_physical(self.low, self.high, a[:2])
        return np.array([x, y, 1.0 if a[2] > 0.0 else 0.0], dtype=np.float32)

    def from_physical(self, action: np.ndarray) -> np.ndarray:
        """A physical action as a normalised float32 one (stop as 1 or -1)."""
        a = [float(x) for x in np.asarray(action, dtype=np.float64)]
        u, v = _native.action_from_physical(self.low, self.high, a[:2])
        return np.array([u, v, 1.0 if a[2] >= 0.5 else -1.0], dtype=np.float32)


def warn_if_outside(cfg: dict) -> None:
    """Warns when a scene switched in ``reset`` reaches beyond the pose bounds."""
    xlo, ylo, xhi, yhi = cfg["bounds_m"]
    if max(-xlo, -ylo, xhi, yhi) > POSE_LIMIT_M:
        warnings.warn(
            f"the scene switched in reset has floor bounds {cfg['bounds_m']} beyond the pose "
            f"observation's bounds (+-{POSE_LIMIT_M} m): poses there are outside the space",
            UserWarning,
            stacklevel=3,
        )


RESET_OPTIONS = ("scene", "scene_name", "goal", "episode")


def read_episodes(path: str) -> dict:
    """An episode set (``usanet episodes generate``; Habitat's ObjectNav format, gzipped or
    plain JSON) as a dict ``{"episodes": [...], "goals_by_category": {...}, ...}``, validated,
    with scene paths made absolute: each of its episodes can be passed to
    ``reset(options={"episode": ep})``. Raises :class:`usanet.SpecError` naming the file and
    field of a malformed set."""
    return json.loads(_native.read_episodes(str(path)))


def episode_pair(episode: Any, what: str = "episode") -> tuple[Optional[str], Optional[int]]:
    """``(episode_json, episode_index)`` of a reset option's episode: a dict in Habitat's
    format, an index into the env's set (>= 0), or ``None`` (both ``None``: a sampled
    episode); raises :class:`usanet.SpecError` naming ``what`` otherwise."""
    if episode is None:
        return None, None
    if isinstance(episode, dict):
        return json.dumps(episode), None
    if isinstance(episode, (int, np.integer)) and not isinstance(episode, bool):
        if int(episode) < 0:
            raise SpecError(f"reset option `{what}` = {episode}: expected an index >= 0")
        return None, int(episode)
    raise SpecError(
        f"reset option `{what}` = {episode!r}: expected an episode dict or an index into the env's set"
    )


class EncoderFallbackWarning(UserWarning):
    """An env encodes goal texts with the hashed n-gram encoder (``encoder="hashed"`` or
    ``type = "hashed"`` in its env file): similarities follow spelling, not meaning."""


#: Goal encoders an env can be made with (``encoder=``): ``"minilm"`` (the default of every
#: shipped id, fetched on first use), ``"mpnet"`` (all-mpnet-base-v2: resolves more phrasings,
#: 6-7 times the compute, 405 MB fetched on first use) or ``"hashed"`` (the named fallback; warns).
ENCODERS = ("minilm", "mpnet", "hashed")


def warn_encoder(cfg: dict, stacklevel: int = 3) -> None:
    """Warns (:class:`EncoderFallbackWarning`) when the env's goal encoder is the hashed
    fallback."""
    message = cfg.get("encoder_warning")
    if message:
        warnings.warn(message, EncoderFallbackWarning, stacklevel=stacklevel)


def reset_kwargs(
    options: Optional[dict], default_goal: Optional[str] = None, allow_episode: bool = True
) -> dict:
    """The ``_native`` reset arguments of gymnasium ``options`` (keys ``scene``: a scene path in
    any supported format, ``scene_name``: the scene inside a dataset, ``goal``: the goal text,
    ``episode``: an episode dict in Habitat's format or an index into the env's episode set);
    any other key raises :class:`usanet.SpecError`."""
    options = dict(options or {})
    allowed = RESET_OPTIONS if allow_episode else tuple(k for k in RESET_OPTIONS if k != "episode")
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise SpecError(f"unknown reset option(s) {unknown}: expected any of {list(allowed)}")
    episode_json, episode_index = episode_pair(options.get("episode"), "episode")
    kwargs: dict = {}
    if episode_json is not None:
        kwargs["episode_json"] = episode_json
    if episode_index is not None:
        kwargs["episode_index"] = episode_index
    scene = options.get("scene")
    if options.get("scene_name") is not None and scene is None:
        raise SpecError("reset option `scene_name` needs `scene` (the dataset's path)")
    return {
        "goal": options.get("goal", default_goal),
        "scene": None if scene is None else str(scene),
        "scene_name": options.get("scene_name"),
        **kwargs,
    }


def plain_action(action: Any) -> Any:
    """An action as the native step takes it: arrays and numpy scalars as Python lists and
    numbers (the type, shape and values are checked in Rust)."""
    if isinstance(action, (np.ndarray, np.generic)):
        return action.tolist()
    return action


class LangNavEnv(gym.Env):
    """Language-goal navigation (ObjectNav with text goals) in a Rust-simulated scene.

    ## Action space
    ``Discrete(4)``: 0 stop, 1 forward 0.25 m, 2 turn left 30°, 3 turn right 30° (Habitat
    ObjectNav). Continuous and waypoint envs take ``Box(-1, 1, (3,), float32)`` by default
    (``action_scale="normalized"``, see :class:`ActionScaler`): ``[u, v, s]`` with ``s > 0``
    stopping; velocity control maps ``u, v`` to ``u * 0.3`` m/s and ``v * 1.9`` rad/s (the
    spec's limits), waypoint control (``LangNavWaypoint-v0``) to a target point spanning the
    scene's floor bounds — the robot turns in place towards it, then drives straight to it at
    the Stretch limits, stopping at the first contact. With ``action_scale="physical"`` the
    box is in SI units: ``Box([-0.3, -1.9, 0], [0.3, 1.9, 1])`` (linear m/s, angular rad/s,
    stop >= 0.5) or ``Box([xmin, ymin, 0], [xmax, ymax, 1])`` (a world-frame target point
    and stop); :meth:`to_physical_action` / :meth:`from_physical_action` convert (e.g. to
    step to an expert waypoint). Out-of-range or NaN actions raise
    :class:`usanet.InvalidActionError` (a ``gymnasium.error.InvalidAction``; never clamped),
    a step before ``reset`` :class:`usanet.ResetNeededError` (a
    ``gymnasium.error.ResetNeeded``).

    ## Observation space
    ``Dict(rgb: uint8 (H, W, 3), depth: float32 (H, W, 1) metres in [0, max_depth], 0 =
    invalid, pose: float32 (3,) [x, y, yaw] the reported pose (with the spec's pose noise;
    the true pose is ``info["true_pose"]``), x and y within +-1000 m, yaw in [-pi, pi], goal: float32 (D,) goal text embedding, D = 384 for
    ``minilm`` (the default) and ``hashed``, 768 for ``mpnet`` (see ``encoder``))``, plus, when the env file's
    ``[sensor]`` sets ``semantic = true`` / ``class = true``, ``semantic: uint32 (H, W, 1)``
    (the instance id of the object seen, 0 = nothing; labels in :attr:`instance_labels`) and
    ``class: uint32 (H, W, 1)`` (its category id through the scene's lexicon; labels in
    :attr:`class_labels`). Every bound is finite.

    ## Rewards
    Geodesic progress towards the goal region (metres), +2.5 on success, -0.01 per step, -0.01
    per step with a collision (weights from the spec).

    ## Episode end
    Terminated on stop (``info["success"]`` if within 1.0 m of the goal object's surface);
    truncated after ``max_episode_steps``.

    ## Arguments
    ``env_id`` (a spec id looked up in :func:`usanet.envs_dirs`, or the path of a spec
    ``.toml`` file), ``scene`` / ``scene_name`` (another scene, e.g. for
    ``LangNavCustom-v0``, which defaults to the shipped kitchen), ``width`` / ``height``,
    ``goal`` (fixed goal text), ``render_mode`` (``"rgb_array"``), ``action_scale``
    (``"normalized"`` or ``"physical"``), ``encoder`` (the goal text encoder: the env file's,
    which is ``"minilm"`` for every shipped id — all-MiniLM-L6-v2, fetched once into
    ``~/.cache/usanet/models`` on first use as ``usanet models fetch`` does, then loaded once
    per process — or ``"hashed"``, the weight-free n-gram fallback, which follows spelling
    rather than meaning and warns with :class:`EncoderFallbackWarning`), ``phrasings``
    (``"train"`` or ``"heldout"``: sampled goal texts come from the shipped phrasing set of
    that name — ``assets/queries/paraphrases.jsonl`` or ``paraphrases-heldout.jsonl``, "a
    place to take a nap" — instead of the templates, so a policy trained on one set can be
    measured on the other), ``max_episode_steps`` (the spec's unless given; ``gym.make``
    takes it itself), ``depth_format`` (``"float"``: float32 metres, the default, or
    ``"uint8"``: ``round(depth_m / max_depth_m * 255)``, 0 = invalid, an image for SB3's CNN
    policies), ``rgbd`` (``True``: one uint8 ``rgbd`` image ``(H, W, 4)`` instead of ``rgb`` and
    ``depth``, depth scaled as ``"uint8"``), ``goal_format`` (``"embedding"``, the default, or
    ``"text"``: ``goal`` is the goal text, a ``gymnasium.spaces.Text`` of up to 256 printable
    ASCII characters), ``stop_hold_steps`` / ``success_on_arrival`` (the env file's ``[task]``
    stopping rule: ``k`` stops in a row end an episode, the first ``k - 1`` keep the robot in
    place — 1, Habitat's STOP, by default; ``True`` ends an episode with success on arriving
    within the success distance, no stop needed), ``split`` (``"train"``, ``"val"`` or
    ``"test"``: the house split of an env file with ``[scene.houses]``, e.g.
    ``usanet/LangNavHouses-v0``; its resets draw generated houses of that split). Any other
    keyword argument is a ``TypeError`` naming the accepted ones.
    The goal text is in ``info["goal_text"]``; ``info`` also holds ``goal_label``,
    ``geodesic_distance_m`` (NaN where the goal region is unreachable),
    ``start_geodesic_distance_m``, ``distance_to_goal_m``, ``collisions`` (steps with a
    contact), ``contacts`` (every contact), ``step_contacts``, ``success``, ``spl``,
    ``soft_spl``, ``episode_step``, ``path_length_m``, ``sim_time_s`` (seconds driven at the
    Stretch limits), ``true_pose`` and ``reported_pose`` (float32 ``[x_m, y_m, yaw_rad]``),
    ``scene_id`` (a generated house's name, ``apartment-val-7``, a dataset scene's name or a
    scene file's path) and ``split`` (a house's split; ``""`` in a scene file).
    Habitat-Lab's measures map as: its ``distance_to_goal`` (geodesic, to the goal's view
    points) is ``geodesic_distance_m`` (geodesic, to the goal region: the free space within
    the success distance of the goal object); ``distance_to_goal_m`` here is the
    straight-line distance to the object's surface that ``success`` is judged by; ``spl`` =
    ``success * l / max(l, p)`` and ``soft_spl`` = ``max(0, 1 - d / l) * l / max(l, p)`` with
    ``l`` = ``start_geodesic_distance_m``, ``p`` = ``path_length_m``, ``d`` =
    ``geodesic_distance_m`` (computed in Rust, as ``usanet rollout`` reports them).

    ``reset(seed=None, options=None)``: ``options`` may hold ``scene`` (a scene path, any
    supported format, or a generated house's name such as ``"apartment-test-3"``; the env
    stays on it), ``scene_name`` (the scene inside a dataset) and
    ``goal`` (goal text, resolved by meaning: "go to the fridge", "the couch", "somewhere to
    take a nap" find the scene's ``refrigerator``, ``sofa``, ``bed``; one matching nothing well
    enough raises :class:`usanet.GoalError` naming the nearest labels and their scores)
    and ``episode``: a fixed episode to replay (its scene, start pose, goal category and
    text) — a dict in Habitat's ObjectNav format (an element of
    ``usanet.read_episodes(path)["episodes"]``) or an index into the env file's episode set.
    An env file with ``[task] episodes_file = "set.json.gz"`` (relative to the file;
    written by ``usanet episodes generate``) makes plain resets walk that set in order
    (``reset(seed=s)`` goes to episode ``s % len``); :attr:`episode_count` is its length.
    The observation space does not depend on the scene, but a waypoint env's action bounds
    are those of the scene it was made with.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    #: Every keyword argument the constructor takes (any other is a ``TypeError``).
    ARGUMENTS = (
        "env_id", "scene", "scene_name", "width", "height", "goal", "render_mode",
        "max_episode_steps", "action_scale", "encoder", "phrasings", "depth_format", "rgbd",
        "goal_format", "stop_hold_steps", "success_on_arrival", "split",
    )

    def __init__(
        self,
        env_id: str = "LangNav-v0",
        scene: Optional[str] = None,
        scene_name: Optional[str] = None,
        width: Optional[int] = None,
        height: Optional[int] = None,
        goal: Optional[str] = None,
        render_mode: Optional[str] = None,
        max_episode_steps: Optional[int] = None,
        action_scale: str = "normalized",
        encoder: Optional[str] = None,
        phrasings: Optional[str] = None,
        depth_format: Optional[str] = None,
        rgbd: Optional[bool] = None,
        goal_format: Optional[str] = None,
        stop_hold_steps: Optional[int] = None,
        success_on_arrival: Optional[bool] = None,
        split: Optional[str] = None,
        **unknown: Any,
    ) -> None:
        check_kwargs(type(self).__name__, unknown, self.ARGUMENTS)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise SpecError(f"render_mode {render_mode!r}: expected 'rgb_array' or None")
        self.render_mode = render_mode
        self._format = observation_kwargs(depth_format, rgbd, goal_format)
        self._native = _native.NativeEnv(
            str(spec_path(env_id)),
            scene=None if scene is None else str(scene),
            scene_name=scene_name,
            width=width,
            height=height,
            max_episode_steps=max_episode_steps,
            encoder=encoder,
            phrasings=phrasings,
            stop_hold_steps=stop_hold_steps,
            success_on_arrival=success_on_arrival,
            split=split,
            action_scale=action_scale,
        )
        self._cfg = self._native.config()
        warn_encoder(self._cfg)
        self._goal = goal
        self.action_space, native_space, _ = make_spaces(self._native.space_spec())
        self.observation_space = self._format.space(native_space, self._cfg["max_depth_m"])
        self._normalized = isinstance(self.action_space, spaces.Box) and action_scale == "normalized"
        self._last_rgb: Optional[np.ndarray] = None
        self._closed = False

    def generate_episodes(self, path: str, count: int, seed: int = 0) -> None:
        """Writes ``count`` episodes drawn with this env's own reset sampling to ``path``
        (gzipped JSON in Habitat's ObjectNav format, written atomically; what
        ``usanet episodes generate`` writes): episode ``i`` starts where ``reset(seed=seed + i)``
        starts, with the same goal. The same seed gives the same bytes. The env's current
        episode is left as it was, its generator re-seeded."""
        self._native.generate_episodes(str(path), int(count), int(seed))

    @property
    def class_labels(self) -> dict[int, str]:
        """Category id -> label of the current scene: the table of the ``class`` observation
        (the ids of the scene's Habitat semantic lexicon where it has one, then fresh ids for
        the other labels; 0 = nothing)."""
        return dict(self._native.class_labels())

    @property
    def instance_labels(self) -> dict[int, tuple[str, int]]:
        """Instance id -> ``(label, category id)`` of every object of the current scene: the
        table of the ``semantic`` observation (0 = nothing)."""
        return {i: (label, c) for i, label, c in self._native.instance_labels()}

    @property
    def episode_count(self) -> int:
        """Episodes in the env file's episode set (``[task] episodes_file``; 0 without one)."""
        return self._native.episode_count()

    def to_physical_action(self, action: Any) -> Any:
        """The physical action (SI units, as the Rust env takes it) of a valid action of
        :attr:`action_space` (an ``int``, or a float32 array of shape (3,)), converted and
        checked in Rust as ``step`` does; raises :class:`usanet.InvalidActionError`."""
        a = self._native.to_physical(plain_action(action))
        return a if isinstance(a, int) else np.asarray(a, dtype=np.float32)

    def from_physical_action(self, action: Any) -> Any:
        """The action of :attr:`action_space` for a physical one (e.g. ``[x_m, y_m, 0]`` to
        drive to a waypoint of :meth:`plan`)."""
        if not self._normalized:
            return action
        a = [float(x) for x in np.asarray(action, np.float64)]
        return np.array(self._native.to_normalized(a), dtype=np.float32)

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        obs, info = self._native.reset(seed=seed, **reset_kwargs(options, self._goal))
        if options and options.get("scene") is not None:
            warn_if_outside(self._native.config())
        self._last_rgb = obs["rgb"]
        return self._format.apply(obs, info["goal_text"]), info

    def step(self, action):
        # One native step for every action mode and scale: Rust converts, scales and checks.
        obs, reward, terminated, truncated, info = self._native.step(plain_action(action))
        self._last_rgb = obs["rgb"]
        obs = self._format.apply(obs, info["goal_text"])
        return obs, float(reward), bool(terminated), bool(truncated), info

    def plan(self) -> np.ndarray:
        """The expert's path from the robot to the goal region: float32 ``(N, 2)`` world-frame
        waypoints (metres), planned on the grid of the env file's expert source
        (``[expert] source = "ground_truth"`` or ``"map"``: the scene's USA-Net map, trained
        once and kept in the artefact store ``~/.cache/usanet/store/``). In a waypoint env,
        stepping to ``[*plan()[1], 0]`` follows it. Raises :class:`usanet.ResetNeededError` before
        ``reset``, :class:`usanet.GoalError` when no plan exists."""
        return self._native.plan()

    def render(self):
        if self.render_mode == "rgb_array" and self._last_rgb is not None:
            return self._last_rgb.copy()
        return None

    def close(self) -> None:
        self._closed = True
