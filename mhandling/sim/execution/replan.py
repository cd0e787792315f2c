"""Algorithm 2 of the paper: replanning after a failed motion, behind an injected replanner.

:class:`Replanning` holds what failures have taught (removed arcs, broken end-effectors, each
object's failed motions, the failure waiting for the line to stop) and plans the undelivered
objects again from their current states: *local* (the failed object on the end-effectors of its
remaining path, the others on their remaining paths), then *global* (every undelivered object on
its whole graph). Planning itself is the :class:`Replanner` it is given;
:class:`DomainReplanner`, the default, is the time-varying planner with the kinematic check of
every arc. See docs/execution.md.

Times in seconds.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Protocol

from mhandling.errors import MhandlingError
from mhandling.planning.domain import Arc, Domain, ObjectSpec, State
from mhandling.plans.plan import Plan, Step
from mhandling.sim.execution.failures import FailureRule
from mhandling.sim.execution.report import Replan
from mhandling.sim.execution.retries import PERSISTENT
from mhandling.sim.grasp.checker import KinematicChecker
from mhandling.sim.scene.builder import Scene

#: replans per run at most (each removes at least one arc, so this only bounds the work)
MAX_REPLANS = 50


class Replanner(Protocol):
    """Plans a domain again (its objects start from their current states, now)."""

    def __call__(self, domain: Domain) -> Plan: ...


@dataclass
class DomainReplanner:
    """The default :class:`Replanner`: :func:`~mhandling.planning.solve.solve` with
    ``planner`` and the kinematic check of every arc (``checker``; made for ``scene`` when
    first needed)."""

    scene: Scene
    planner: str = "sipp"
    checker: KinematicChecker | None = None

    def __call__(self, domain: Domain) -> Plan:
        from mhandling.planning.solve import solve

        return solve(domain, self.planner, checker=self.kinematic_checker(), annotate=False)

    def kinematic_checker(self) -> KinematicChecker:
        """The checker (made when first needed)."""
        if self.checker is None:
            from mhandling.sim.grasp.checker import make_checker

            self.checker = make_checker(self.scene)
        return self.checker


@dataclass
class Failure:
    """A failed motion waiting for the running actions to end before replanning; ``kind`` is
    ``"persistent"`` or ``"out_of_order"`` (:mod:`~mhandling.sim.execution.retries`)."""

    object: str
    step: Step
    reason: str
    rule: FailureRule | None
    kind: str = PERSISTENT


@dataclass
class Outcome:
    """What a replanning decided: the new plan (None: the planner failed), the objects it was
    for, and why those it did not plan failed."""

    plan: Plan | None
    names: list[str]
    failed: dict[str, str]


@dataclass
class Replanning:
    """Algorithm 2's state and its replanning (see the module docstring).

    Attributes:
        domain: The planning domain.
        replanner: How to plan again.
        enabled: Replan at all (else a failure ends the failed object's handling).
        pending: The failure waiting for the running actions to end.
        removed: Per object, the arcs failures removed.
        broken: End-effectors out of order.
        history: Per object, its failed motions.
        records: The replannings, in time order.
    """

    domain: Domain
    replanner: Replanner
    enabled: bool = True
    pending: Failure | None = None
    removed: dict[str, set[tuple[State, State]]] = field(default_factory=dict)
    broken: set[str] = field(default_factory=set)
    history: dict[str, list[str]] = field(default_factory=dict)
    records: list[Replan] = field(default_factory=list)

    def note(self, failure: Failure) -> bool:
        """Record ``failure``; whether it will be replanned (else the object's handling ends)."""
        if not self.enabled or len(self.records) >= MAX_REPLANS:
            return False
        self.history.setdefault(failure.object, []).append(failure.reason)
        if self.pending is None:
            self.pending = failure
        return True

    def usable(self, spec: ObjectSpec) -> list[Arc]:
        """The arcs of ``spec`` that no failure has removed."""
        removed = self.removed.get(spec.name, set())
        return [
            a
            for a in spec.arcs
            if (a.source, a.target) not in removed
            and a.source.ee not in self.broken
            and a.target.ee not in self.broken
        ]

    def replan(
        self,
        t: float,
        rest: Mapping[str, Sequence[Step]],
        state: Mapping[str, State],
        ee_ws: Mapping[str, str | None],
        say: Callable[[str], None],
    ) -> Outcome:
        """Replan after the pending failure at ``t`` [s], for the objects of ``rest`` (their
        remaining steps) from ``state`` (per object) and ``ee_ws`` (where each end-effector
        last went)."""
        failure = self.pending
        assert failure is not None
        self.pending = None
        obj = failure.object
        self.removed.setdefault(obj, set()).add(failure.step.key)
        if failure.rule is not None and failure.rule.breaks_ee and failure.rule.ee:
            self.broken.add(failure.rule.ee)
        names = list(rest)
        same = {s.source.ee for s in rest[obj]} | {s.target.ee for s in rest[obj]}

        def local(spec: ObjectSpec) -> list[Arc]:
            if spec.name == obj:
                return [a for a in self.usable(spec) if {a.source.ee, a.target.ee} <= same]
            keys = {s.key for s in rest[spec.name]}
            return [a for a in spec.arcs if (a.source, a.target) in keys]

        plan = None
        for kind, arcs in (("local", local), ("global", self.usable)):
            plan = self._plan(names, arcs, state, ee_ws, say)
            ok = plan is not None and obj in {o.name for o in plan.planned}
            reason = ""
            if plan is not None and not ok:
                reason = plan.object(obj).reason or "skipped"
            elif plan is None:
                reason = "the planner failed"
            makespan = plan.makespan if plan is not None and ok else math.inf
            self.records.append(
                Replan(
                    t, kind, obj, failure.reason, ok, tuple(names), makespan, reason, failure.kind
                )
            )
            say(str(self.records[-1]))
            if ok:
                break
        planned = {o.name for o in plan.planned} if plan is not None else set()
        failed = {
            n: "; ".join(
                [
                    *self.history.get(n, []),
                    "no path after replanning" if n == obj else "skipped by the replan",
                ]
            )
            for n in names
            if n not in planned
        }
        return Outcome(plan, names, failed)

    def _plan(
        self,
        names: list[str],
        arcs: Callable[[ObjectSpec], list[Arc]],
        state: Mapping[str, State],
        ee_ws: Mapping[str, str | None],
        say: Callable[[str], None],
    ) -> Plan | None:
        """Plan ``names`` from their current states with the arcs ``arcs`` gives, from now."""
        objects = [
            replace(
                self.domain.object(n),
                release=0.0,
                initial=state[n],
                arcs=tuple(arcs(self.domain.object(n))),
            )
            for n in names
        ]
        ees = tuple(
            replace(e, home=ee_ws.get(e.name)) if e.movable else e
            for e in self.domain.end_effectors
        )
        domain = Domain(self.domain.scenario, ees, self.domain.workspaces, tuple(objects))
        try:
            return self.replanner(domain)
        except MhandlingError as e:
            say(f"replan failed: {e}")
            return None
