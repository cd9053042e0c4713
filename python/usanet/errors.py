"""The exception tree of usanet, rooted at :class:`UsanetError` (itself a
``gymnasium.error.Error``), one subclass per error family.

The Rust extension raises these classes (it imports this module on its first error), so
``except gymnasium.error.InvalidAction`` catches a bad action and ``except
gymnasium.error.ResetNeeded`` a step before reset, as they do for gymnasium's own wrappers.
"""

from __future__ import annotations

from gymnasium import error as _gym


class UsanetError(_gym.Error):
    """Base of every usanet error (a ``gymnasium.error.Error``)."""


class SpecError(UsanetError):
    """An env spec is missing or invalid (names the file and field), or an argument or reset
    option is."""


class SceneError(UsanetError):
    """A scene could not be loaded or built."""


class InvalidActionError(UsanetError, _gym.InvalidAction):
    """An action is NaN, out of range, of the wrong mode, type or shape (also a
    ``gymnasium.error.InvalidAction``)."""


class GoalError(UsanetError):
    """A goal text names no object of the scene, or no start pose or expert plan reaches it."""


class ResetNeededError(UsanetError, _gym.ResetNeeded):
    """``step()`` before ``reset()`` or after the episode ended (also a
    ``gymnasium.error.ResetNeeded``)."""


class InternalError(UsanetError):
    """A bug in usanet (a Rust panic, caught)."""


__all__ = [
    "GoalError",
    "InternalError",
    "InvalidActionError",
    "ResetNeededError",
    "SceneError",
    "SpecError",
    "UsanetError",
]
