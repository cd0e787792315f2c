"""Execution backends of the handling environments: who says how long a started arc takes.

The environment (:class:`mhandling.gym_env.HandlingEnv`) decides which arcs start; a
:class:`Backend` runs them. :class:`AbstractBackend` (mode ``abstract``) gives each arc its
duration from the domain, with no MuJoCo. Modes ``kinematic`` and ``physics`` are meant to run
every started arc in MuJoCo through the incremental executor of :mod:`mhandling.sim` (start one
step of one object now, advance the simulation until a started step ends, report its executed
duration); until that executor exists, :func:`make_backend` refuses them with
:class:`ModeUnavailableError`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

from mhandling.decision import Bound
from mhandling.env_errors import ModeUnavailableError

if TYPE_CHECKING:
    from mhandling.gym_env import HandlingEnv


class Backend(Protocol):
    """Runs the arcs that an environment starts."""

    mode: str

    def reset(self, bound: Bound, seed: int) -> None:
        """A new episode on factory ``bound``; ``seed`` seeds every random draw of the run."""

    def start(self, action: int, now: float) -> float:
        """Start arc action ``action`` at ``now`` [s]; return the time [s] it ends."""

    def close(self) -> None:
        """Release what the backend holds (simulations, viewers)."""


class AbstractBackend:
    """Durations are the arcs' estimates: the fast mode for learning."""

    mode = "abstract"

    def __init__(self) -> None:
        self._duration: list[float] = []

    def reset(self, bound: Bound, seed: int) -> None:
        self._duration = bound.duration.tolist()

    def start(self, action: int, now: float) -> float:
        return now + self._duration[action]

    def close(self) -> None:
        pass


def make_backend(mode: str, env: HandlingEnv) -> Backend:
    """The backend of ``mode``; raise :class:`ModeUnavailableError` for one not available."""
    if mode == "abstract":
        return AbstractBackend()
    raise ModeUnavailableError(
        f"mode {mode!r} is not available yet: it needs the incremental Executor of "
        "mhandling.sim.execute, which is not on this branch; use mode 'abstract'"
    )
