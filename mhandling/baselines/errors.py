"""Errors of the RL baselines (all :class:`~mhandling.errors.MhandlingError`: exit status 2)."""

from __future__ import annotations

from mhandling.errors import InputError, MhandlingError


class BaselineConfigError(InputError):
    """A baseline configuration (``baselines/<algo>.yml``) has an unknown key or a bad value."""


class RunError(MhandlingError):
    """A training run or saved policy cannot be used: unknown algorithm, missing folder or
    model, nothing to resume."""
