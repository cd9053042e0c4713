"""The gymnasium ``VectorEnv`` over the Rust ``VecEnv`` (envs stepped in parallel in Rust)."""

from __future__ import annotations

from typing import Optional

import numpy as np
from gymnasium.spaces import Box
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from usanet import _native
from usanet.errors import InvalidActionError, SpecError
from usanet.env import (
    ActionScaler,
    check_action,
    episode_pair,
    make_spaces,
    physical_action_space,
    reset_kwargs,
    warn_encoder,
    warn_if_outside,
)
from usanet.specs import spec_path

class LangNavVectorEnv(VectorEnv):
    """``num_envs`` :class:`usanet.LangNavEnv` s stepped in parallel in Rust (rayon), one
    batched buffer per observation key, autoreset ``NEXT_STEP``; env ``i`` is seeded
    ``seed + i``, so it equals a ``SyncVectorEnv`` of single envs. ``reset(options=...)``
    takes the options of :meth:`usanet.LangNavEnv.reset` and, as gymnasium's
    ``SyncVectorEnv`` does with options, applies them to every env (a scene is loaded once
    for all envs; a goal or an ``episode`` applies to every env), plus ``episodes``: one
    episode per env (a list of ``num_envs`` episode dicts, indices into the env file's set,
    or ``None`` for a sampled episode), e.g. a slice of ``usanet.read_episodes(path)
    ["episodes"]`` to evaluate a fixed set ``num_envs`` at a time. Autoreset after the end of
    an episode samples a fresh one (or walks the env file's set). ``action_scale`` and
    ``encoder`` are those of :class:`usanet.LangNavEnv`."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        env_id: str = "LangNav-v0",
        scene: Optional[str] = None,
        scene_name: Optional[str] = None,
        width: Optional[int] = None,
        height: Optional[int] = None,
        render_mode: Optional[str] = None,
        max_episode_steps: Optional[int] = None,
        action_scale: str = "normalized",
        encoder: Optional[str] = None,
        phrasings: Optional[str] = None,
        **_: object,
    ) -> None:
        self.num_envs = num_envs
        self.render_mode = render_mode
        self._native = _native.NativeVecEnv(
            str(spec_path(env_id)),
            num_envs,
            scene=None if scene is None else str(scene),
            scene_name=scene_name,
            width=width,
            height=height,
            max_episode_steps=max_episode_steps,
            encoder=encoder,
            phrasings=phrasings,
        )
        cfg = self._native.config()
        warn_encoder(cfg)
        self.single_action_space, self.single_observation_space = make_spaces(cfg, action_scale)
        physical = physical_action_space(cfg)
        self._scaler = (
            ActionScaler(physical)
            if isinstance(physical, Box) and action_scale == "normalized"
            else None
        )
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self._discrete = cfg["action_mode"] == "discrete"

    def reset(self, *, seed=None, options=None):
        if isinstance(seed, (list, tuple)):
            seed = seed[0]
        super().reset(seed=seed)
        obs, _, _, _, infos = self._native.reset(seed=seed, **self._reset_kwargs(options))
        if options and options.get("scene") is not None:
            warn_if_outside(self._native.config())
        return obs, infos

    def _reset_kwargs(self, options) -> dict:
        """The ``_native`` reset arguments: those of :func:`usanet.env.reset_kwargs` with the
        episode(s) as one ``(episode_json, episode_index)`` pair per env."""
        options = dict(options or {})
        episodes = options.pop("episodes", None)
        if episodes is not None and options.get("episode") is not None:
            raise SpecError("reset options `episode` (every env) and `episodes` (one per env) exclude each other")
        kwargs = reset_kwargs(options)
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
        return kwargs

    def step(self, actions):
        if self._discrete:
            a = np.asarray(actions)
            if a.shape != (self.num_envs,) or not np.issubdtype(a.dtype, np.integer):
                raise InvalidActionError(
                    f"expected {self.num_envs} integer actions, got shape {a.shape} dtype {a.dtype}"
                )
            physical = [int(x) for x in a]
        else:
            a = np.asarray(actions)
            if a.shape != (self.num_envs, 3):
                raise InvalidActionError(f"expected actions of shape ({self.num_envs}, 3), got {a.shape}")
            checked = [check_action(self.single_action_space, x) for x in a]
            if self._scaler is not None:
                checked = [self._scaler.to_physical(x) for x in checked]
            physical = [x.tolist() for x in checked]
        # One native step for every action mode: Rust dispatches on the env's mode.
        obs, rewards, terminated, truncated, infos = self._native.step(physical)
        return obs, rewards, terminated, truncated, infos

    def close_extras(self, **kwargs) -> None:
        pass
