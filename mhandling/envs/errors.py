"""Errors of the handling environments, Gymnasium errors and :class:`MhandlingError` at once."""

from __future__ import annotations

import gymnasium as gym

from mhandling.errors import MhandlingError


class EnvConfigError(MhandlingError, gym.error.Error, ValueError):
    """An environment cannot be made with these arguments (raised at ``make``)."""


class ModeUnavailableError(EnvConfigError):
    """An execution mode that this installation cannot run yet."""
