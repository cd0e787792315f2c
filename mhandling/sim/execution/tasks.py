"""The executor's units of work: an action running (:class:`Task`) or waiting (:class:`Queued`).

Times in seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

from mhandling.errors import MhandlingError
from mhandling.plans.plan import Action
from mhandling.sim.motion.paths import Trajectory


class ExecutionError(MhandlingError):
    """A step cannot be started (its end-effectors are busy, or it does not leave the object's
    current state)."""


@dataclass
class Task:
    """One action being executed."""

    action: Action
    step_index: int  # index of the object's step the action belongs to (-1: none)
    start: float
    duration: float
    traj: Trajectory | None = None
    qadr: tuple[int, ...] = ()
    skipped: bool = False
    parking: bool = False  #: a move out of another's way (no plan action)
    direct: bool = False  #: part of a step started with start_step
    delay: float = 0.0  #: the trajectory starts this long [s] after the task (a retreat)

    @property
    def end(self) -> float:
        return self.start + self.duration


@dataclass(frozen=True)
class Queued:
    """An action waiting for its end-effector: ``direct`` when it is part of a step started
    with :meth:`~mhandling.sim.execution.executor.Executor.start_step`, ``group`` the command
    it was dispatched with, ``uid`` its number in a timeline dispatch (-1: none)."""

    action: Action
    direct: bool = False
    group: int = -1
    uid: int = -1

    @property
    def k(self) -> int:
        """The index of its step in its object's steps."""
        if self.action.step is None:
            raise ExecutionError(f"the action '{self.action}' does not know its step")
        return self.action.step
