"""The rules a plan must keep (V0 to V3), checked against its domain.

:func:`validate_plan` lists every violation (:func:`violations`, with the rule of each);
:func:`check_plan` is the planners' self-check (:data:`CHECK_ENV` or ``check=True``), raising
:class:`~mhandling.errors.InvalidPlanError`; :func:`checked_json` writes a plan only when the
plan read back from its JSON keeps the rules. See docs/formats.md#validity-rules-v0-to-v3.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections import Counter
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass

from mhandling.errors import InputError, InvalidPlanError, OutputError
from mhandling.io import jsonout
from mhandling.options import TIME_TOL
from mhandling.planning.domain import Domain, ObjectSpec, State
from mhandling.planning.timeline import INF, Hold
from mhandling.plans.plan import ObjectPlan, Plan, Status, Step, holds_of, plan_from_json

#: how a skip reason names the arcs the kinematic check rejected (mhandling.planning.planner)
REJECTED = "once the arcs rejected by the checker are removed ("
#: a skip reason for an object of more arcs than the checker may reject
TOO_MANY = re.compile(r"more than (\d+) arcs rejected by the checker")
#: times [s] from which a double no longer keeps the microsecond (its spacing is 1e-6 at 2**33)
PRECISE_TIME = 2.0**32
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


def validate_plan(
    plan: Plan,
    domain: Domain,
    rejected: Mapping[str, Iterable[tuple[State, State]]] | None = None,
) -> list[str]:
    """Every violation of rules V0 to V3, one message each; an empty list for a valid plan.

    ``rejected`` maps objects to the arcs a kinematic check rejected while planning (the
    keys ``(source, target)``), which a skipped object may not use; without it, the arcs its
    reason names are taken.
    """
    return [v.message for v in violations(plan, domain, rejected)]


def violations(
    plan: Plan,
    domain: Domain,
    rejected: Mapping[str, Iterable[tuple[State, State]]] | None = None,
    *,
    skips: bool = True,
) -> list[Violation]:
    """Every violation of rules V0 to V3, with the rule it breaks (without ``skips``, V0's
    rule that a skipped object has no open path is left out)."""
    out = _tagged("V0", _check_objects(plan, domain))
    if skips:
        out += _tagged("V0", _check_skips(plan, domain, rejected or {}))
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
    """``plan`` when it keeps the rules for ``domain``, except V0's rule that a skip was
    necessary, which needs the queue and the rejected arcs (:func:`checked_json` checks it
    where a plan is written).

    Raises:
        InvalidPlanError: Naming the planner, the rules broken and the first violations.
    """
    found = violations(plan, domain, skips=False)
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


def _check_skips(
    plan: Plan, domain: Domain, rejected: Mapping[str, Iterable[tuple[State, State]]]
) -> list[str]:
    """V0: each skipped object has no path that its turn, or the end of the plan, leaves open.

    At its turn, the objects before it in the queue (the plan's ``queue``, or else its order)
    are in their final holders and those after it in their initial ones; after the plan, every
    other object is in its final holder (its goal holder, or its initial one when skipped).
    """
    objects = {o.name: o for o in domain.objects}
    entries: dict[str, ObjectPlan] = {}
    for op in plan.objects:
        if op.name in objects:
            entries.setdefault(op.name, op)
    queue = plan.extra.get("queue")
    if not (isinstance(queue, list) and sorted(map(str, queue)) == sorted(entries)):
        queue = list(entries)  # planned in plan order (FIFO) when the plan does not say
    final = Counter(final_holder(objects[n], op) for n, op in entries.items())
    capacity = {e.name: e.capacity for e in domain.end_effectors}
    stranded = _stranded(domain)
    before: Counter[str] = Counter()  # final holders of the objects before in the queue
    after = Counter(objects[name].initial.ee for name in queue)  # initial holders of the rest
    errors = []
    for name in queue:
        obj, op = objects[name], entries[name]
        after[obj.initial.ee] -= 1
        if op.status is Status.SKIPPED and op.reason:
            arcs = set(rejected.get(name, ()))
            turn = stranded | {e for e, cap in capacity.items() if before[e] + after[e] >= cap}
            path = _open_path(obj, turn, op.reason, arcs)
            others = final - Counter([obj.initial.ee])  # every other object where it ends
            last = stranded | {e for e, cap in capacity.items() if others[e] >= cap}
            if path is not None and _open_path(obj, last, op.reason, arcs) is not None:
                errors.append(
                    f"{name}: skipped ({op.reason}), but a path of {len(path)} arc(s) of its "
                    f"graph takes it from {obj.initial} to {obj.goal} through end-effectors "
                    "not held to capacity forever"
                    + (f", starting {path[0][0]} -> {path[0][1]}" if path else "")
                )
        before[final_holder(obj, op)] += 1
    return errors


def _stranded(domain: Domain) -> set[str]:
    """Movable end-effectors whose empty travel does not join every two workspaces they hold
    objects in (or start in): whether one can come to take an object depends on where earlier
    objects left it, so V0 counts no path through them as certainly open."""
    places: dict[str, set[str]] = {}
    for o in domain.objects:
        for a in o.arcs:
            for st in (a.source, a.target):
                places.setdefault(st.ee, set()).add(st.workspace)
    out = set()
    for e in domain.end_effectors:
        if not e.movable:
            continue
        where = places.get(e.name, set()) | ({e.home} if e.home is not None else set())
        if any(math.isinf(domain.travel_time(e.name, a, b)) for a in where for b in where):
            out.add(e.name)
    return out


def final_holder(obj: ObjectSpec, op: ObjectPlan) -> str:
    """The end-effector that holds ``obj`` at the end of a plan: its goal holder when it is
    planned, its initial one when it is skipped."""
    return (obj.goal if op.status is Status.PLANNED else obj.initial).ee


def _open_path(
    obj: ObjectSpec, full: set[str], reason: str, rejected: set[tuple[State, State]]
) -> list[tuple[State, State]] | None:
    """A path of ``obj``'s graph from its initial to its goal state that enters no
    end-effector of ``full`` (its initial one excepted) and uses no rejected arc: those the
    checker rejected, or those ``reason`` names; None when there is none."""
    named = reason.partition(REJECTED)[2].removesuffix(")")
    if named:
        texts = set(named.split(", "))
        rejected = rejected | {a.key for a in obj.arcs if str(a) in texts}
    limit = TOO_MANY.search(reason)
    if limit is not None and max(len(obj.arcs), len(rejected)) > int(limit.group(1)):
        return None  # the checker may have rejected that many: the claim is possible
    succ: dict[State, list[State]] = {}
    for a in obj.arcs:
        if a.key not in rejected and (a.target.ee == obj.initial.ee or a.target.ee not in full):
            succ.setdefault(a.source, []).append(a.target)
    came: dict[State, State | None] = {obj.initial: None}
    todo = [obj.initial]
    while todo and obj.goal not in came:
        s = todo.pop()
        for t in succ.get(s, ()):
            if t not in came:
                came[t] = s
                todo.append(t)
    if obj.goal not in came:
        return None
    path = []
    s = obj.goal
    while (prev := came[s]) is not None:
        path.append((prev, s))
        s = prev
    return path[::-1]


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
    if steps[0].start < obj.release - TIME_TOL:
        errors.append(
            f"{name}: starts at {fmt(steps[0].start)}, before its release at {fmt(obj.release)}"
        )
    for k, step in enumerate(steps):
        arc = arcs.get(step.key)
        label = f"{name}: step {k + 1} ({step.source} -> {step.target})"
        if arc is None:
            errors.append(f"{label} is not an arc of the object's graph")
        elif not math.isclose(step.end - step.start, arc.duration, abs_tol=TIME_TOL):
            errors.append(
                f"{label} lasts {fmt(step.end - step.start)} s, its arc {fmt(arc.duration)} s"
            )
        if k > 0:
            prev = steps[k - 1]
            if prev.target != step.source:
                errors.append(f"{label} does not start where step {k} ended ({prev.target})")
            if step.start < prev.end - TIME_TOL:
                errors.append(
                    f"{label} starts at {fmt(step.start)}, before step {k} ends at {fmt(prev.end)}"
                )
    return errors


def _check_capacity(ee: str, capacity: int, holds: list[Hold]) -> list[str]:
    events = []
    for h in holds:
        events.append((h.start, 1))
        if h.end < INF:
            events.append((h.end - TIME_TOL, -1))  # releases come first at one instant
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
            if h.start < free_at + need - TIME_TOL:
                where = f" in {free_ws}" if free_ws is not None else ""
                errors.append(
                    f"{ee}: takes {h.object} at {fmt(h.start)} in {h.take_ws}, but was free at "
                    f"{fmt(free_at)}{where} and needs {fmt(need)} to get there"
                )
        free_at, free_ws = h.end, h.release_ws
    return errors


# --------------------------------------------------------------------------- writing


def checked_json(
    plan: Plan,
    domain: Domain,
    source: str,
    rejected: Mapping[str, Iterable[tuple[State, State]]] | None = None,
) -> str:
    """The plan file's text (strict JSON), once the plan read back from it is valid.

    ``source`` names the input the plan was made from in messages; ``rejected`` is as for
    :func:`validate_plan`.

    Raises:
        OutputError: ``source: ENTRY: PROBLEM``: a time or another number of the plan that is
            not finite, or a plan that breaks a rule once written to the microsecond and read
            back (times too large for that precision, or a plan invalid already).
    """
    for entry, t in _times(plan):
        if not math.isfinite(t):
            raise OutputError(source, entry, f"time {t} is not a finite number; not written")
    text = jsonout.dumps(plan.to_json(), source)
    try:
        again = plan_from_json(json.loads(text), source)
    except InputError as exc:  # beyond the reader's limits: the file would be refused
        why = f"its file would be refused ({exc.problem}); not written"
        raise OutputError(source, "plan", why) from None
    problems = validate_plan(again, domain, rejected)
    if problems:
        latest = max(abs(t) for t in (*(t for _, t in _times(plan)), *_durations(domain)))
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        why = (
            f"times up to {latest:.4g} s (of the plan or its domain) do not keep the "
            "microsecond of the plan format"
            if latest >= PRECISE_TIME
            else "the plan would be invalid"
        )
        raise OutputError(source, "plan", f"{why}: {problems[0]}{more}; not written")
    return text


def _times(plan: Plan) -> Iterator[tuple[str, float]]:
    """``(entry, time)`` of every time a plan file holds (the makespan, derived, last)."""
    for i, op in enumerate(plan.objects):
        for j, step in enumerate(op.steps):
            yield f"objects[{i}] ({op.name}).steps[{j}].start", step.start
            yield f"objects[{i}] ({op.name}).steps[{j}].end", step.end
    for i, command in enumerate(plan.commands):
        yield f"commands[{i}].start", command.start
        for j, action in enumerate(command.actions):
            yield f"commands[{i}].actions[{j}].start", action.start
            yield f"commands[{i}].actions[{j}].end", action.end
    yield "makespan", plan.makespan


def _durations(domain: Domain) -> Iterator[float]:
    """Every release, arc duration and listed travel time [s] of a domain."""
    for o in domain.objects:
        yield o.release
        yield from (a.duration for a in o.arcs)
    for e in domain.end_effectors:
        yield from e.travel.values()
