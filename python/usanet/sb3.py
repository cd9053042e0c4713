"""Stable-Baselines3 over the native vector env: :func:`make_vec_env` and :class:`UsanetVecEnv`.

SB3 is optional (``pip install stable-baselines3``, which pulls torch: about 2.5 min and several
GB with its CUDA wheels from PyPI; a CPU-only torch wheel, where your package index offers one,
is much smaller). Importing this module without SB3 raises ``ImportError`` saying so.

``UsanetVecEnv`` follows SB3's ``VecEnv`` conventions, as its ``DummyVecEnv`` over single
envs does: the step that ends an episode returns the next episode's first observation, the
ended episode's reward and ``done``, and its last info with ``info["terminal_observation"]``
(the last observation) and ``info["TimeLimit.truncated"]``; rewards are float32. It is the
native env in gymnasium's ``SAME_STEP`` autoreset mode, so no transition is an ignored reset
step. ``seed(s)`` seeds env ``i`` with ``s + i`` at the next reset, ``render()`` tiles the
envs' RGB frames (``render_mode="rgb_array"``), ``get_images()`` gives one frame per env.
Given the same seeds and actions it returns what ``DummyVecEnv`` over ``gym.make`` d single
envs returns (tested in ``python/tests/test_sb3.py``).
"""

from __future__ import annotations

from copy import deepcopy
from typing import Any, Iterable, Optional, Sequence

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode

try:
    from stable_baselines3.common.vec_env import VecEnv, VecMonitor
except ImportError as e:  # pragma: no cover - exercised only without SB3
    raise ImportError(
        "usanet.sb3 needs Stable-Baselines3: `pip install stable-baselines3` (it pulls torch)"
    ) from e

from usanet.vector import LangNavVectorEnv

#: The observation defaults :func:`make_vec_env` uses unless given: depth as a uint8 image, so
#: that SB3 sees an image (its CNN policies, ``check_env`` without warnings).
SB3_DEFAULTS = {"depth_format": "uint8"}


def _python(value: Any) -> Any:
    """A numpy scalar as the Python value a single env's info holds; arrays copied."""
    if isinstance(value, np.ndarray):
        return value.copy()
    if isinstance(value, np.generic):
        return value.item()
    return value


def _rows(infos: dict, n: int) -> list[dict]:
    """Gymnasium's batched infos as one dict per env (keys whose ``_key`` mask is set), with
    the Python types a single env's info holds (a column's ``tolist``, arrays copied)."""
    out: list[dict] = [{} for _ in range(n)]
    for key, column in infos.items():
        if key.startswith("_") or key in ("final_obs", "final_info"):
            continue
        mask = infos.get(f"_{key}")
        if isinstance(column, dict):
            values = _rows(column, n)
        elif isinstance(column, np.ndarray) and column.ndim == 1:
            values = column.tolist()
        else:
            values = [_python(v) for v in column]
        for i in range(n):
            if mask is None or mask[i]:
                out[i][key] = values[i]
    return out


class UsanetVecEnv(VecEnv):
    """An SB3 ``VecEnv`` over a :class:`usanet.LangNavVectorEnv` in ``SAME_STEP`` mode (see the
    module docs). ``venv`` is the wrapped vector env (its methods, e.g. ``venv.render()``,
    stay reachable)."""

    def __init__(self, venv: LangNavVectorEnv) -> None:
        if venv.autoreset_mode != AutoresetMode.SAME_STEP:
            raise ValueError(
                f"UsanetVecEnv needs a vector env with autoreset_mode=SAME_STEP (SB3's convention), "
                f"got {venv.autoreset_mode}"
            )
        self.venv = venv
        self._actions: Optional[np.ndarray] = None
        self._obs: Optional[dict] = None
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)

    def reset(self):
        seeds = list(self._seeds)
        options = self._options
        if any(o != options[0] for o in options):
            raise ValueError(
                "UsanetVecEnv.set_options: the native vector env takes one options dict for every "
                "env (per-env episodes go in options['episodes'])"
            )
        obs, infos = self.venv.reset(
            seed=None if all(s is None for s in seeds) else seeds,
            options=deepcopy(options[0]) or None,
        )
        self.reset_infos = _rows(infos, self.num_envs)
        self._reset_seeds()
        self._reset_options()
        self._obs = obs
        return {k: (v if isinstance(v, tuple) else np.array(v)) for k, v in obs.items()}

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait without step_async")
        obs, rewards, terminated, truncated, infos = self.venv.step(self._actions)
        self._actions = None
        dones = np.logical_or(terminated, truncated)
        rows = _rows(infos, self.num_envs)
        finals = _rows(infos["final_info"], self.num_envs) if "final_info" in infos else None
        out = []
        for i in range(self.num_envs):
            if dones[i] and finals is not None:
                info = finals[i]
                info["terminal_observation"] = dict(infos["final_obs"][i])
                self.reset_infos[i] = rows[i]
            else:
                info = rows[i]
            info["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            out.append(info)
        self._obs = obs
        batch = {k: (v if isinstance(v, tuple) else np.array(v)) for k, v in obs.items()}
        return batch, np.asarray(rewards, dtype=np.float32), dones, out

    def close(self) -> None:
        self.venv.close()

    def get_images(self) -> Sequence[Optional[np.ndarray]]:
        """One RGB frame per env (the last observation's), ``None`` s before the first reset."""
        frames = getattr(self.venv, "_native_obs", None)
        if frames is None:
            return [None] * self.num_envs
        return [frame.copy() for frame in frames["rgb"]]

    def _attr(self, attr_name: str) -> Any:
        if attr_name == "observation_space":
            return self.venv.single_observation_space
        if attr_name == "action_space":
            return self.venv.single_action_space
        return getattr(self.venv, attr_name)

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        """The attribute of every env in ``indices``: every env of the native vector env shares
        its settings (``render_mode``, ``spec``, ``metadata``, the single spaces), so each gets
        the vector env's value."""
        value = self._attr(attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        """Sets a shared attribute on the vector env; only for every env at once."""
        if sorted(self._get_indices(indices)) != list(range(self.num_envs)):
            raise ValueError(
                "UsanetVecEnv.set_attr: the native vector env's envs share their attributes; "
                "set one for every env (indices=None)"
            )
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices: Any = None, **method_kwargs) -> list[Any]:
        """Per-env methods: ``render`` (each env's last RGB frame) and ``get_wrapper_attr``
        (as :meth:`get_attr`). The envs live in Rust, not as Python objects: call the vector
        env's own methods on :attr:`venv`; any other name raises ``AttributeError``."""
        idx: Iterable[int] = list(self._get_indices(indices))
        if method_name == "render":
            frames = self.get_images()
            return [frames[i] for i in idx]
        if method_name == "get_wrapper_attr":
            return self.get_attr(*method_args, indices=indices, **method_kwargs)
        raise AttributeError(
            f"UsanetVecEnv.env_method({method_name!r}): the native vector env's envs are stepped "
            "in Rust and have no per-env Python methods but 'render' and 'get_wrapper_attr'; "
            "call the vector env's own methods on `.venv`"
        )

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: Any = None) -> list[bool]:
        """No env is wrapped (episode statistics come from :func:`make_vec_env`'s
        ``VecMonitor``)."""
        return [False for _ in self._get_indices(indices)]


def make_vec_env(
    env_id: str,
    n_envs: int = 1,
    seed: Optional[int] = None,
    monitor: bool = True,
    **env_kwargs: Any,
):
    """An SB3 ``VecEnv`` of ``n_envs`` envs of ``env_id`` (``"usanet/LangNav-v0"`` or a spec id
    or path), stepped in parallel in Rust: a :class:`UsanetVecEnv` over
    ``gym.make_vec(env_id, n_envs, vectorization_mode="vector_entry_point",
    autoreset_mode=SAME_STEP, **env_kwargs)`` (``depth_format="uint8"`` unless given, see
    :data:`SB3_DEFAULTS`), wrapped in SB3's ``VecMonitor`` (episode return and length in
    ``info["episode"]``, as SB3's own ``make_vec_env`` records with ``Monitor``) unless
    ``monitor=False``. ``seed`` seeds env ``i`` with ``seed + i`` at the first reset. Unknown
    keyword arguments raise ``TypeError`` naming the accepted ones."""
    if "autoreset_mode" in env_kwargs:
        mode = env_kwargs.pop("autoreset_mode")
        if str(getattr(mode, "value", mode)).lower().replace("_", "") != "samestep":
            raise ValueError(f"usanet.sb3.make_vec_env: autoreset_mode is SAME_STEP (SB3's convention), got {mode!r}")
    kwargs = {**SB3_DEFAULTS, **env_kwargs}
    if not str(env_id).startswith("usanet/") and not str(env_id).endswith(".toml"):
        env_id = f"usanet/{env_id}"
    if str(env_id).endswith(".toml"):
        venv = LangNavVectorEnv(num_envs=n_envs, env_id=str(env_id), autoreset_mode=AutoresetMode.SAME_STEP, **kwargs)
    else:
        venv = gym.make_vec(
            env_id,
            num_envs=n_envs,
            vectorization_mode="vector_entry_point",
            autoreset_mode=AutoresetMode.SAME_STEP,
            **kwargs,
        )
    env = UsanetVecEnv(venv)
    if seed is not None:
        env.seed(seed)
    return VecMonitor(env) if monitor else env


__all__ = ["SB3_DEFAULTS", "UsanetVecEnv", "make_vec_env"]
