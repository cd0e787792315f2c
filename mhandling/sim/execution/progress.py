"""Where a run stands, in the planner's terms: per object its state, its steps and how far they
are, per end-effector the workspace it last went to, and the transfers under way.

Times in seconds.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from mhandling.planning.domain import Domain, State
from mhandling.plans.plan import Step
from mhandling.sim.grasp.conversion import StepConversion


@dataclass
class Progress:
    """The state of the objects and end-effectors of a run (see the module docstring).

    Attributes:
        convert: The conversion of a step of an object.
        state: Per object, its state.
        ee_ws: Per end-effector, the workspace it last went to (its home at first).
        steps: Per object, the steps being executed.
        progress_k: Per object, the index of its first step not done.
        failed: Per object whose handling ended early, why.
        transfer_times: Per transfer ``(object, step index)``, when its actions started and
            ended [s].
        done_transfer: The transfers whose object has changed holder.
    """

    convert: Callable[[str, Step], StepConversion]
    state: dict[str, State]
    ee_ws: dict[str, str | None]
    steps: dict[str, list[Step]] = field(default_factory=dict)
    progress_k: dict[str, int] = field(default_factory=dict)
    failed: dict[str, str] = field(default_factory=dict)
    transfer_times: dict[tuple[str, int], list[float]] = field(default_factory=dict)
    done_transfer: set[tuple[str, int]] = field(default_factory=set)
    _convs: dict[tuple[str, int], StepConversion] = field(default_factory=dict, repr=False)

    @classmethod
    def start(cls, domain: Domain, convert: Callable[[str, Step], StepConversion]) -> Progress:
        """Every object in its initial state, every end-effector at home."""
        return cls(
            convert,
            {o.name: o.initial for o in domain.objects},
            {e.name: e.home for e in domain.end_effectors},
        )

    def conversion(self, obj: str, k: int) -> StepConversion:
        """The conversion of step ``k`` of ``obj`` (converted once per plan)."""
        key = (obj, k)
        if key not in self._convs:
            self._convs[key] = self.convert(obj, self.steps[obj][k])
        return self._convs[key]

    def adopt(self, obj: str, steps: list[Step]) -> None:
        """``obj`` is to follow ``steps`` from their first."""
        self.steps[obj] = steps
        self.progress_k[obj] = 0

    def complete(self, obj: str, k: int) -> Step:
        """Step ``k`` of ``obj`` is done; returns it."""
        step = self.steps[obj][k]
        self.state[obj] = step.target
        self.progress_k[obj] = max(self.progress_k.get(obj, 0), k + 1)
        return step

    def remaining(self, domain: Domain) -> dict[str, list[Step]]:
        """The steps still to do of every object being handled, not failed, not at its goal
        (in the domain's order)."""
        return {
            o.name: self.steps[o.name][self.progress_k[o.name] :]
            for o in domain.objects
            if o.name in self.steps and o.name not in self.failed and self.state[o.name] != o.goal
        }

    def restart(self) -> None:
        """A new plan replaces the steps: forget the conversions and transfers under way."""
        self._convs.clear()
        self.done_transfer.clear()
        self.transfer_times.clear()
