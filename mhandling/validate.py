"""The rules a plan must keep (V1 to V3), checked against its domain.

* V0: every object of the domain appears in the plan exactly once, planned or skipped with a
  reason; no other object appears.
* V1: each planned object's steps go from its initial state to its goal state along arcs of its
  own graph, each lasting exactly its arc's duration, the first starting no earlier than the
  object's release and each no earlier than the end of the one before.
* V2: an object occupies an end-effector from the start of the step that hands it to that
  end-effector (time 0 for its initial holder) to the end of the step that takes it away
  (forever for its goal holder); during a grasp transition both end-effectors are occupied; no
  end-effector is ever occupied by more objects than its capacity. Occupation intervals are
  half-open, ``[start, end)``: one object may be taken at the instant another is released.
* V3: a movable end-effector of capacity one that releases an object in workspace ``a`` and
  next takes one in workspace ``b`` gets at least its travel time from ``a`` to ``b`` in
  between, and before its first object, at least its travel time from its home. An object held
  from time 0 (its initial state) is exempt: the end-effector starts where that object is.

Times are compared with a tolerance of 1 µs (plans are written to the microsecond).

The planners check their own plans with :func:`check_plan` before returning them when
:data:`CHECK_ENV` is set (``MHANDLING_CHECK_PLANS=1``; the tests set it) or when asked to with
``check=True``: an invalid plan is then an :class:`~mhandling.errors.InvalidPlanError` naming
the rules it breaks, never a result.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from dataclasses import dataclass

from mhandling.domain import Domain
from mhandling.errors import InvalidPlanError
from mhandling.plan import Plan, Status, Step, holds_of
from mhandling.timeline import INF, Hold

TOL = 1e-6
#: The environment variable that makes the planners check their own plans (any value but
#: empty, ``0``, ``false`` or ``no``).
CHECK_ENV = "MHANDLING_CHECK_PLANS"


@dataclass(frozen=True)
class Violation:
    """One broken rule of a plan: ``V0`` to ``V3``, or ``makespan`` (a declared makespan that
    is not the last delivery), and what breaks it."""

    rule: str
    message: str

    def __str__(self) -> str:
        return f"{self.rule}: {self.message}"


def fmt(t: float) -> str:
    """A time or duration [s] for messages: three decimals at most, ``inf`` as such."""
    if t == INF:
        return "inf"
    text = f"{t:.3f}".rstrip("0").rstrip(".")
    return "0" if text in ("", "-0") else text


def validate_plan(plan: Plan, domain: Domain) -> list[str]:
    """Every violation of rules V0 to V3, one message each; an empty list for a valid plan."""
    return [v.message for v in violations(plan, domain)]


def violations(plan: Plan, domain: Domain) -> list[Violation]:
    """Every violation of rules V0 to V3, with the rule it breaks."""
    out = _tagged("V0", _check_objects(plan, domain))
    holds: list[Hold] = []
    for op in plan.objects:
        if op.status is not Status.PLANNED:
            continue
        try:
            obj = domain.object(op.name)
        except KeyError:
            continue
        problems = _check_path(op.name, op.steps, domain)
        out += _tagged("V1", problems)
        if not problems:
            holds += holds_of(obj.initial.ee, op.name, op.steps)
    if plan.declared_makespan is not None and abs(plan.declared_makespan - plan.makespan) > 1e-3:
        out.append(
            Violation(
                "makespan",
                f"plan: makespan {fmt(plan.declared_makespan)} is not the last delivery at "
                f"{fmt(plan.makespan)}",
            )
        )
    for ee in domain.end_effectors:
        mine = sorted((h for h in holds if h.ee == ee.name), key=lambda h: (h.start, h.end))
        out += _tagged("V2", _check_capacity(ee.name, ee.capacity, mine))
        if ee.movable and ee.capacity == 1:
            out += _tagged("V3", _check_travel(domain, ee.name, ee.home, mine))
    return out


def _tagged(rule: str, messages: Iterable[str]) -> list[Violation]:
    return [Violation(rule, m) for m in messages]


def checking(check: bool | None = None) -> bool:
    """Whether a planner checks its own plan: ``check`` when given, else :data:`CHECK_ENV`."""
    if check is not None:
        return check
    return os.environ.get(CHECK_ENV, "").strip().lower() not in ("", "0", "false", "no")


def check_plan(plan: Plan, domain: Domain) -> Plan:
    """``plan`` when it is valid for ``domain``.

    Raises:
        InvalidPlanError: Naming the planner, the rules broken and the first violations.
    """
    found = violations(plan, domain)
    if found:
        raise InvalidPlanError(
            plan.planner, domain.scenario, [v.rule for v in found], [v.message for v in found]
        )
    return plan


def _check_objects(plan: Plan, domain: Domain) -> list[str]:
    errors = []
    known = {o.name for o in domain.objects}
    seen: set[str] = set()
    for op in plan.objects:
        if op.name not in known:
            errors.append(f"{op.name}: not an object of the domain")
        elif op.name in seen:
            errors.append(f"{op.name}: appears more than once in the plan")
        seen.add(op.name)
        if op.status is Status.SKIPPED and not op.reason:
            errors.append(f"{op.name}: skipped without a reason")
    for name in sorted(known - seen):
        errors.append(f"{name}: missing from the plan (neither planned nor skipped)")
    return errors


def _check_path(name: str, steps: tuple[Step, ...], domain: Domain) -> list[str]:
    obj = domain.object(name)
    arcs = {a.key: a for a in obj.arcs}
    errors = []
    if not steps:
        if obj.initial != obj.goal:
            errors.append(f"{name}: planned with no steps but its initial state is not its goal")
        return errors
    if steps[0].source != obj.initial:
        errors.append(
            f"{name}: first step starts at {steps[0].source}, "
            f"not at the initial state {obj.initial}"
        )
    if steps[-1].target != obj.goal:
        errors.append(
            f"{name}: last step ends at {steps[-1].target}, not at the goal state {obj.goal}"
        )
    if steps[0].start < obj.release - TOL:
        errors.append(
            f"{name}: starts at {fmt(steps[0].start)}, before its release at {fmt(obj.release)}"
        )
    for k, step in enumerate(steps):
        arc = arcs.get(step.key)
        label = f"{name}: step {k + 1} ({step.source} -> {step.target})"
        if arc is None:
            errors.append(f"{label} is not an arc of the object's graph")
        elif not math.isclose(step.end - step.start, arc.duration, abs_tol=TOL):
            errors.append(
                f"{label} lasts {fmt(step.end - step.start)} s, its arc {fmt(arc.duration)} s"
            )
        if k > 0:
            prev = steps[k - 1]
            if prev.target != step.source:
                errors.append(f"{label} does not start where step {k} ended ({prev.target})")
            if step.start < prev.end - TOL:
                errors.append(
                    f"{label} starts at {fmt(step.start)}, before step {k} ends at {fmt(prev.end)}"
                )
    return errors


def _check_capacity(ee: str, capacity: int, holds: list[Hold]) -> list[str]:
    events = []
    for h in holds:
        events.append((h.start, 1))
        if h.end < INF:
            events.append((h.end - TOL, -1))  # releases come first at one instant
    events.sort()
    errors = []
    count = 0
    for t, d in events:
        before = count
        count += d
        if count > capacity >= before:
            errors.append(f"{ee}: holds {count} objects at t={fmt(t)}, capacity {capacity}")
    return errors


def _check_travel(domain: Domain, ee: str, home: str | None, holds: list[Hold]) -> list[str]:
    errors = []
    free_at, free_ws = 0.0, home
    for h in holds:
        if not h.initial and free_at < INF and h.take_ws is not None:
            need = domain.travel_time(ee, free_ws, h.take_ws)
            if h.start < free_at + need - TOL:
                where = f" in {free_ws}" if free_ws is not None else ""
                errors.append(
                    f"{ee}: takes {h.object} at {fmt(h.start)} in {h.take_ws}, but was free at "
                    f"{fmt(free_at)}{where} and needs {fmt(need)} to get there"
                )
        free_at, free_ws = h.end, h.release_ws
    return errors
