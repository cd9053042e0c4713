"""The gymnasium ``VectorEnv`` over the Rust ``VecEnv`` (envs stepped in parallel in Rust)."""

from __future__ import annotations

from typing import Any, Optional

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from usanet import _native
from usanet.errors import ResetNeededError, SpecError
from usanet.env import (
    LangNavEnv,
    episode_pair,
    make_spaces,
    plain_action,
    reset_kwargs,
    warn_encoder,
    warn_if_outside,
)
from usanet.options import check_kwargs, observation_kwargs
from usanet.specs import spec_path


def autoreset_mode_of(value: Any) -> AutoresetMode:
    """gymnasium's :class:`~gymnasium.vector.AutoresetMode` of ``value``: a member, its value
    (``"NextStep"``) or its name (``"NEXT_STEP"``, any case); raises :class:`usanet.SpecError`
    naming the accepted ones otherwise."""
    if isinstance(value, AutoresetMode):
        return value
    if isinstance(value, str):
        for mode in AutoresetMode:
            if value in (mode.value, mode.name) or value.upper() == mode.name:
                return mode
    accepted = ", ".join(f"AutoresetMode.{m.name} ({m.value!r})" for m in AutoresetMode)
    raise SpecError(f"autoreset_mode {value!r}: expected one of {accepted}")


def _seeds(seed: Any, n: int) -> Optional[list]:
    """One seed (or ``None``) per env of gymnasium's ``seed`` argument: ``None``, an int
    (env ``i`` gets ``seed + i``) or a list of ``n`` ints or ``None`` s."""
    if seed is None:
        return None
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        return [int(seed) + i for i in range(n)]
    if isinstance(seed, (list, tuple, np.ndarray)):
        if len(seed) != n:
            raise ValueError(
                f"If seeds are passed as a list the length must match num_envs={n} but got length={len(seed)}."
            )
        return [None if s is None else int(s) for s in seed]
    raise TypeError(f"seed {seed!r}: expected None, an int or a list of {n} ints")


def _reset_mask(options: dict, n: int) -> Optional[np.ndarray]:
    """``options["reset_mask"]`` (removed from ``options``) checked as gymnasium's
    ``SyncVectorEnv`` checks it, or ``None``."""
    if "reset_mask" not in options:
        return None
    mask = options.pop("reset_mask")
    if not isinstance(mask, np.ndarray):
        raise TypeError(f"`options['reset_mask']` must be a numpy array, got {type(mask)}")
    if mask.shape != (n,):
        raise ValueError(f"`options['reset_mask']` must have shape `({n},)`, got {mask.shape}")
    if mask.dtype != np.bool_:
        raise TypeError(f"`options['reset_mask']` must have `dtype=np.bool_`, got {mask.dtype}")
    if not np.any(mask):
        raise ValueError(
            f"`options['reset_mask']` must contain a boolean array with at least one True value, got reset_mask={mask}"
        )
    return mask

class LangNavVectorEnv(VectorEnv):
    """``num_envs`` :class:`usanet.LangNavEnv` s stepped in parallel in Rust (rayon), one
    batched buffer per observation key; env ``i`` is seeded ``seed + i`` (or ``seed[i]`` for a
    list), so it equals a ``SyncVectorEnv`` of single envs in the same autoreset mode.

    ``autoreset_mode`` (a :class:`gymnasium.vector.AutoresetMode`, its value or name; declared
    in ``metadata["autoreset_mode"]``): ``NEXT_STEP`` (the default) — the step after an
    episode ended resets that env, its action ignored, reward 0, flags false; ``SAME_STEP`` —
    the step that ends an episode resets the env at once: its row holds the new episode's
    observation (and info) with the ended episode's reward and flags, and
    ``infos["final_obs"]`` (an object array, the last observation where ``_final_obs`` is
    true, ``None`` elsewhere) and ``infos["final_info"]`` (the last infos, batched with their
    ``_key`` masks) hold the ended episode's end; ``DISABLED`` — nothing resets by itself, a
    step while an env's episode has ended raises :class:`usanet.ResetNeededError`, and
    ``reset(options={"reset_mask": mask})`` (a bool array, one per env) resets only the envs
    where ``mask`` is true (the others keep their observation; their info masks are false).

    ``reset(options=...)`` takes the options of :meth:`usanet.LangNavEnv.reset` and, as
    gymnasium's ``SyncVectorEnv`` does with options, applies them to every env (a scene is
    loaded once for all envs; a goal or an ``episode`` applies to every env; ``scene`` may also
    be a list of ``num_envs`` scenes — paths or house names — one per env), plus
    ``episodes``: one episode per env (a list of ``num_envs`` episode dicts, indices into the
    env file's set, or ``None`` for a sampled episode), e.g. a slice of
    ``usanet.read_episodes(path)["episodes"]`` to evaluate a fixed set ``num_envs`` at a time,
    and ``reset_mask``. Autoreset after the end of an episode samples a fresh one (or walks
    the env file's set) with the constructor's ``goal`` when one is given.

    Every other constructor argument is that of :class:`usanet.LangNavEnv` (``goal``, sizes,
    ``action_scale``, ``encoder``, ``phrasings``, ``depth_format``, ``rgbd``, ``goal_format``,
    ``max_episode_steps``); an unknown one is a ``TypeError`` naming the accepted ones.
    ``render()`` with ``render_mode="rgb_array"`` tiles the envs' last RGB frames in a grid
    (``ceil(sqrt(num_envs))`` columns, row-major). An episode's last step at
    ``max_episode_steps`` is truncated even when it also terminated (a stop), as gymnasium's
    ``TimeLimit`` flags it on single envs."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4, "autoreset_mode": AutoresetMode.NEXT_STEP}

    #: Every keyword argument the constructor takes (any other is a ``TypeError``).
    ARGUMENTS = ("num_envs", "autoreset_mode", *LangNavEnv.ARGUMENTS)

    def __init__(
        self,
        num_envs: int = 1,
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
        autoreset_mode: Any = AutoresetMode.NEXT_STEP,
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
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise SpecError(f"num_envs {num_envs!r}: expected an integer >= 1")
        mode = autoreset_mode_of(autoreset_mode)
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.autoreset_mode = mode
        self.num_envs = int(num_envs)
        self.render_mode = render_mode
        self._format = observation_kwargs(depth_format, rgbd, goal_format)
        self._goal = goal
        self._native = _native.NativeVecEnv(
            str(spec_path(env_id)),
            self.num_envs,
            scene=None if scene is None else str(scene),
            scene_name=scene_name,
            width=width,
            height=height,
            max_episode_steps=max_episode_steps,
            encoder=encoder,
            phrasings=phrasings,
            autoreset_mode=mode.value,
            goal=goal,
            stop_hold_steps=stop_hold_steps,
            success_on_arrival=success_on_arrival,
            split=split,
            action_scale=action_scale,
        )
        cfg = self._native.config()
        warn_encoder(cfg)
        self.single_action_space, native_space, _ = make_spaces(self._native.space_spec())
        self.single_observation_space = self._format.space(native_space, cfg["max_depth_m"])
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._discrete = cfg["action_mode"] == "discrete"
        self._max_steps = int(cfg["max_episode_steps"])
        self._native_obs: Optional[dict] = None
        self._goal_texts = np.full(self.num_envs, "", dtype=object)

    def reset(self, *, seed=None, options=None):
        seeds = _seeds(seed, self.num_envs)
        super().reset(seed=None if seeds is None else seeds[0])
        options = dict(options or {})
        mask = _reset_mask(options, self.num_envs)
        if mask is not None and self._native_obs is None:
            raise ResetNeededError("reset with a `reset_mask` before the first full reset")
        kwargs = self._reset_kwargs(options)
        obs, _, _, _, infos, _ = self._native.reset(
            seeds=seeds, mask=None if mask is None else mask.tolist(), **kwargs
        )
        if options.get("scene") is not None:
            warn_if_outside(self._native.config())
        if mask is None:
            self._native_obs = obs
            self._goal_texts = np.array(infos["goal_text"], dtype=object)
            return self._format.apply(obs, self._goal_texts), infos
        rows = np.flatnonzero(mask)
        merged = {}
        for key, value in self._native_obs.items():
            column = value.copy()
            column[rows] = obs[key]
            merged[key] = column
        self._native_obs = merged
        self._goal_texts = self._goal_texts.copy()
        self._goal_texts[rows] = infos["goal_text"]
        return self._format.apply(merged, self._goal_texts), self._scatter_infos(infos, rows)

    def _scatter_infos(self, infos: dict, rows: np.ndarray) -> dict:
        """The infos of the envs ``rows`` (one row each) as gymnasium batches a partial reset's
        infos: arrays over every env, zero (or ``None``) where the ``_key`` mask is false."""
        out = {}
        for key, value in infos.items():
            if key.startswith("_"):
                continue
            value = np.asarray(value)
            if value.dtype == object:
                column = np.full((self.num_envs, *value.shape[1:]), None, dtype=object)
            else:
                column = np.zeros((self.num_envs, *value.shape[1:]), dtype=value.dtype)
            column[rows] = value
            mask = np.zeros(self.num_envs, dtype=np.bool_)
            mask[rows] = True
            out[key], out[f"_{key}"] = column, mask
        return out

    def _reset_kwargs(self, options) -> dict:
        """The ``_native`` reset arguments: those of :func:`usanet.env.reset_kwargs` with the
        episode(s) as one ``(episode_json, episode_index)`` pair per env."""
        options = dict(options or {})
        episodes = options.pop("episodes", None)
        scenes = None
        if isinstance(options.get("scene"), (list, tuple)):
            scenes = [str(s) for s in options.pop("scene")]
            if len(scenes) != self.num_envs:
                raise SpecError(
                    f"reset option `scene` has {len(scenes)} entries: expected one scene per env ({self.num_envs})"
                )
            if options.get("scene_name") is not None:
                raise SpecError("reset option `scene_name` needs one `scene` (a list of scenes takes none)")
        if episodes is not None and options.get("episode") is not None:
            raise SpecError("reset options `episode` (every env) and `episodes` (one per env) exclude each other")
        kwargs = reset_kwargs(options, self._goal)
        single = (kwargs.pop("episode_json", None), kwargs.pop("episode_index", None))
        if episodes is not None:
            if isinstance(episodes, (str, bytes, dict)) or not hasattr(episodes, "__len__"):
                raise SpecError(
                    f"reset option `episodes` must be a list of {self.num_envs} episodes "
                    f"(dicts, indices or None), got {type(episodes).__name__}"
                )
            if len(episodes) != self.num_envs:
                raise SpecError(
                    f"reset option `episodes` has {len(episodes)} entries: expected one per env ({self.num_envs})"
                )
            kwargs["episodes"] = [episode_pair(e, f"episodes[{i}]") for i, e in enumerate(episodes)]
        elif single != (None, None):
            kwargs["episodes"] = [single] * self.num_envs
        if scenes is not None:
            kwargs["scenes"] = scenes
        return kwargs

    def step(self, actions):
        # Converted, scaled and checked in Rust (the count, and each env's action by name).
        physical = plain_action(actions)
        if self.autoreset_mode != AutoresetMode.NEXT_STEP:
            ended = np.flatnonzero(self._native.needs_reset())
            if len(ended):
                raise ResetNeededError(
                    f"envs {ended.tolist()} must be reset before they step (autoreset "
                    f"{self.autoreset_mode.name}): call reset(options={{'reset_mask': mask}}) "
                    "with mask true there"
                )
        # One native step for every action mode: Rust dispatches on the env's mode.
        obs, rewards, terminated, truncated, infos, finals = self._native.step(physical)
        # As gymnasium's TimeLimit (on every gym.make'd single env): an episode that reaches
        # max_episode_steps is truncated even when its last step also terminated it.
        ended_steps = infos["episode_step"].copy()
        for i, _, last_info in finals:
            ended_steps[i] = last_info["episode_step"]
        truncated = truncated | (terminated & (ended_steps >= self._max_steps))
        self._native_obs = obs
        self._goal_texts = np.array(infos["goal_text"], dtype=object)
        for i, last_obs, last_info in finals:
            self._add_info(
                infos,
                {"final_obs": self._format.apply(last_obs, last_info["goal_text"]), "final_info": last_info},
                i,
            )
        return self._format.apply(obs, self._goal_texts), rewards, terminated, truncated, infos

    def render(self):
        """The envs' last RGB frames tiled in a grid (``ceil(sqrt(num_envs))`` columns, black
        where the grid has no env) with ``render_mode="rgb_array"``; ``None`` otherwise or
        before the first reset."""
        if self.render_mode != "rgb_array" or self._native_obs is None:
            return None
        frames = self._native_obs["rgb"]
        n, h, w, c = frames.shape
        cols = int(np.ceil(np.sqrt(n)))
        rows = int(np.ceil(n / cols))
        tiled = np.zeros((rows * h, cols * w, c), dtype=frames.dtype)
        for i in range(n):
            r, k = divmod(i, cols)
            tiled[r * h:(r + 1) * h, k * w:(k + 1) * w] = frames[i]
        return tiled

    def close_extras(self, **kwargs) -> None:
        pass
