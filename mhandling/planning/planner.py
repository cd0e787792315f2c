"""Multi-object serial planning (Algorithms 1 and 2 of the paper) on time-varying graphs.

:func:`plan_domain` plans the queue in FIFO order with :class:`QueuePlanner`: each object on
its own graph given the holds of those before it, with an optional checker (backtracking) and
skipped objects with their reason. ``timing="late"`` (the default) shifts steps as late as
the arrivals allow (:func:`shift_late`, :func:`shift_plan_late`). See
docs/planners.md#queue-planning.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

from mhandling.errors import PlanningError
from mhandling.options import QUEUE_PLANNERS, TIME_TOL, Planner, Timing
from mhandling.planning.domain import Arc, Domain, ObjectSpec, State
from mhandling.planning.graph import SearchGraph
from mhandling.planning.search import SEARCHES, Found, Search, TimedPath, put_down_by_other
from mhandling.planning.timeline import INF, Hold, Timeline, build_timelines
from mhandling.plans.commands import merge_commands
from mhandling.plans.plan import ObjectPlan, Plan, Status, Step, holds_of
from mhandling.plans.validate import check_plan, checking

#: ``checker(object, steps) -> rejected arc or None``.
Checker = Callable[[ObjectSpec, tuple[Step, ...]], Arc | tuple[State, State] | None]


@dataclass
class PlanStats:
    """What planning cost: wall time per object [s] and searches run (backtracking included)."""

    seconds: list[float] = field(default_factory=list)
    searches: int = 0
    removed_arcs: dict[str, list[Arc]] = field(default_factory=dict)


def plan_domain(
    domain: Domain,
    planner: str = "sipp",
    *,
    checker: Checker | None = None,
    timing: str = "late",
    max_backtracks: int = 1000,
    stats: PlanStats | None = None,
    progress: Callable[[int, int, str], None] | None = None,
    check: bool | None = None,
) -> Plan:
    """Plan the whole queue of ``domain`` and merge the result into commands.

    Args:
        domain: The factory and its queue of objects.
        planner: ``"sipp"`` (exact earliest arrival) or ``"paper"`` (time-dependent A*).
        checker: Optional callable that rejects arcs it cannot realise (backtracking).
        timing: ``"late"`` (steps as late as the arrivals allow, no arrival later than with
            ``"early"``) or ``"early"`` (every step at its earliest start); see
            docs/planners.md#timing.
        max_backtracks: Arcs a checker may reject per object before the object is skipped.
        stats: Filled with planning times when given.
        progress: Called as ``progress(done, total, object_name)`` after each object.
        check: Whether to validate the plan before returning it (default: the environment
            variable ``MHANDLING_CHECK_PLANS``, :func:`mhandling.plans.validate.checking`).

    Raises:
        InvalidPlanError: When checking, for a plan that breaks a rule of
            :mod:`mhandling.plans.validate` (a bug of the planner).

    Other queue orders than FIFO: :func:`mhandling.planning.order.plan_ordered`.
    """
    queue = QueuePlanner(
        domain,
        planner,
        checker=checker,
        timing=timing,
        max_backtracks=max_backtracks,
        check=check,
    )
    for index, obj in enumerate(domain.objects):
        t0 = time.perf_counter()
        queue.push(obj, stats)
        if stats is not None:
            stats.seconds.append(time.perf_counter() - t0)
        if progress is not None:
            progress(index + 1, len(domain.objects), obj.name)
    return queue.plan()


@dataclass(frozen=True)
class Pushed:
    """One object pushed onto a queue: its plan, its timed arcs, the end-effectors it holds."""

    obj: ObjectSpec
    plan: ObjectPlan
    path: tuple[tuple[Arc, float], ...]  #: the arcs of ``plan.steps`` with their starts [s]
    ees: tuple[str, ...]


class _Pass:
    """One serial pass over the queue: the timelines and the objects pushed onto them.

    With ``shift``, each object's steps are shifted late (:func:`shift_late`) as it is
    planned, and the objects after it are planned against the shifted holds.
    """

    def __init__(
        self,
        domain: Domain,
        search: Search,
        checker: Checker | None,
        max_backtracks: int,
        shift: bool,
    ) -> None:
        self.search = search
        self.checker = checker
        self.max_backtracks = max_backtracks
        self.shift = shift
        self.timelines = build_timelines(domain.end_effectors, domain.travel_time)
        _reserve_initial_holds(domain, self.timelines)
        self.stack: list[Pushed] = []

    def push(self, obj: ObjectSpec, graph: SearchGraph, stats: PlanStats | None) -> Pushed:
        timelines = self.timelines
        timelines[obj.initial.ee].remove_object(obj.name)
        result, path = _plan_object(
            obj,
            graph,
            timelines,
            self.search,
            self.checker,
            self.shift,
            self.max_backtracks,
            stats,
        )
        if result.status is Status.PLANNED:
            holds = holds_of(obj.initial.ee, obj.name, result.steps)
        else:  # a skipped object stays where it is
            holds = [Hold(obj.initial.ee, obj.name, 0.0, INF, None, None, initial=True)]
        for hold in holds:
            timelines[hold.ee].add(hold)
        pushed = Pushed(obj, result, tuple(path), tuple(sorted({h.ee for h in holds})))
        self.stack.append(pushed)
        return pushed

    def pop(self) -> Pushed:
        pushed = self.stack.pop()
        obj = pushed.obj
        for ee in pushed.ees:
            self.timelines[ee].remove_object(obj.name)
        self.timelines[obj.initial.ee].add(
            Hold(obj.initial.ee, obj.name, 0.0, INF, None, None, True)
        )
        return pushed


class QueuePlanner:
    """Serial planning of objects one after another, with undo: the state of the timelines.

    :meth:`push` plans one more object against the holds of those pushed before it (objects
    not pushed yet stay in their initial holders) and adds its holds; :meth:`pop` takes the
    last one back. Order search (:mod:`mhandling.planning.order`) explores queue orders with these
    two.

    With ``timing="late"`` two passes run side by side (see docs/planners.md#timing): the early
    one, and the late one as long as none of its objects arrives later than in the early one.
    :attr:`stack` is the late pass's while it keeps up, the early one's after. With ``check``
    (default: :func:`mhandling.plans.validate.checking`), :meth:`plan` validates its plan.
    """

    def __init__(
        self,
        domain: Domain,
        planner: str = "sipp",
        *,
        checker: Checker | None = None,
        timing: str = "late",
        max_backtracks: int = 1000,
        check: bool | None = None,
    ) -> None:
        planner = Planner.parse(planner, PlanningError, among=QUEUE_PLANNERS)
        timing = Timing.parse(timing, PlanningError)
        self.domain = domain
        self.planner = planner
        self.timing = timing
        self.check = checking(check)
        search = SEARCHES[planner]
        self._early = _Pass(domain, search, checker, max_backtracks, shift=False)
        self._late = (
            _Pass(domain, search, checker, max_backtracks, shift=True) if timing == "late" else None
        )
        # objects that share their arcs (same type) and their goal share one search graph
        self._graphs: dict[tuple[int, State], tuple[tuple[Arc, ...], SearchGraph]] = {}

    def _late_pass(self) -> _Pass | None:
        """The late pass while it keeps up: it has every pushed object, none later than early."""
        late = self._late
        return late if late is not None and len(late.stack) == len(self._early.stack) else None

    @property
    def stack(self) -> list[Pushed]:
        """The pushed objects, in order, with their arrivals as the plan will have them."""
        return (self._late_pass() or self._early).stack

    @property
    def makespan(self) -> float:
        """Last delivery [s] of the objects pushed so far."""
        times = [p.plan.delivered_at for p in self.stack if p.plan.delivered_at is not None]
        return max(times, default=0.0)

    def push(self, obj: ObjectSpec, stats: PlanStats | None = None) -> ObjectPlan:
        """Plan ``obj`` after the objects pushed so far and add its holds."""
        key = (id(obj.arcs), obj.goal)
        cached = self._graphs.get(key)
        if cached is None or cached[0] is not obj.arcs or cached[1].removed:
            graph = SearchGraph(obj)
            self._graphs[key] = (obj.arcs, graph)
        else:
            graph = cached[1]
        late = self._late_pass()
        early = self._early.push(obj, graph, stats)
        # the same graph: the arcs the checker rejected in the early pass stay removed
        if late is not None and _arrives_later(late.push(obj, graph, stats).plan, early.plan):
            late.pop()  # the late pass falls behind for good (until this object is popped)
        if graph.removed:
            self._graphs.pop(key, None)  # a pruned graph belongs to this object alone
            if stats is not None:
                stats.removed_arcs[obj.name] = list(graph.removed)
        return self.stack[-1].plan

    def pop(self) -> ObjectPlan:
        """Take the last pushed object back: it returns to its initial holder, unplanned."""
        late = self._late_pass()
        popped = late.pop() if late is not None else None
        early = self._early.pop()
        return (popped or early).plan

    def plan(self) -> Plan:
        """The plan of the pushed objects, in the domain's queue order, with its commands.

        Raises:
            InvalidPlanError: With :attr:`check`, when the plan breaks a rule (checked against
                the domain's pushed objects).
        """
        if self._late is None or self._late_pass() is not None:
            done = {p.obj.name: p.plan for p in self.stack}
        else:
            done = {p.name: p for p in shift_plan_late(self._early.stack, self._early.timelines)}
        queue = tuple(o for o in self.domain.objects if o.name in done)
        objects = tuple(done[o.name] for o in queue)
        plan = Plan(
            self.domain.scenario, self.planner, objects, merge_commands(self.domain, objects)
        )
        if self.check:
            whole = len(queue) == len(self.domain.objects)
            check_plan(plan, self.domain if whole else self.domain.with_objects(queue))
        return plan


def _arrives_later(late: ObjectPlan, early: ObjectPlan) -> bool:
    """Whether ``late`` delivers its object later than ``early`` (or not at all)."""
    if early.delivered_at is None:
        return False
    return late.delivered_at is None or late.delivered_at > early.delivered_at + TIME_TOL


def _reserve_initial_holds(domain: Domain, timelines: Mapping[str, Timeline]) -> None:
    """Every object occupies its initial holder until it is planned; check capacities at t=0."""
    for obj in domain.objects:
        timelines[obj.initial.ee].add(Hold(obj.initial.ee, obj.name, 0.0, INF, None, None, True))
    for name, tl in timelines.items():
        n = tl.count_at(0.0)
        if n > tl.capacity:
            who = ", ".join(h.object for h in tl.holds)
            raise PlanningError(
                f"end-effector {name} holds {n} objects at t=0 ({who}) but its capacity is "
                f"{tl.capacity}"
            )


def _plan_object(
    obj: ObjectSpec,
    graph: SearchGraph,
    timelines: Mapping[str, Timeline],
    search: Search,
    checker: Checker | None,
    shift: bool,
    max_backtracks: int,
    stats: PlanStats | None,
) -> tuple[ObjectPlan, TimedPath]:
    """The object's plan and its timed arcs (none when skipped), steps shifted late with
    ``shift``."""
    if not graph.has_static_path(obj.initial):
        why = "the goal cannot be reached from the initial state in the object's graph"
        if graph.removed:
            why += (
                " once the arcs rejected by the checker are removed ("
                + ", ".join(str(a) for a in graph.removed)
                + ")"
            )
        return ObjectPlan(obj.name, Status.SKIPPED, (), why), []
    for _ in range(max_backtracks + 1):
        if stats is not None:
            stats.searches += 1
        found = search(obj, graph, timelines)
        if found is None:
            if not graph.has_static_path(obj.initial):
                return _plan_object(obj, graph, timelines, search, None, shift, 0, None)
            why = _blocked_reason(obj, graph, timelines)
            return ObjectPlan(obj.name, Status.SKIPPED, (), why), []
        path = shift_late(found, timelines) if shift else found.path
        steps = tuple(Step.of(arc, tau) for arc, tau in path)
        rejected = None if checker is None else checker(obj, steps)
        if rejected is None:
            return ObjectPlan(obj.name, Status.PLANNED, steps), path
        key = rejected.key if isinstance(rejected, Arc) else rejected
        arc = next((a for a in graph.succ.get(key[0], ()) if a.key == key), None)
        if arc is None:
            raise PlanningError(
                f"checker rejected {key[0]} -> {key[1]}, which is not an arc of {obj.name}"
            )
        graph.remove(arc)
    why = f"more than {max_backtracks} arcs rejected by the checker"
    return ObjectPlan(obj.name, Status.SKIPPED, (), why), []


def _blocked_reason(obj: ObjectSpec, graph: SearchGraph, timelines: Mapping[str, Timeline]) -> str:
    """Why a statically reachable goal cannot be reached in time: end-effectors full forever."""
    closed = []
    for ee in sorted({s.ee for s in graph.succ}):
        tl = timelines[ee]
        if not tl.gaps or tl.gaps[-1].hi != INF:
            holders = sorted({h.object for h in tl.holds if h.end == INF})
            closed.append(f"{ee} (held forever by {', '.join(holders)})")
    if closed:
        return "every path needs an end-effector that other objects occupy forever: " + "; ".join(
            closed
        )
    return "no path respects the occupation of the end-effectors by earlier objects"


def shift_late(found: Found, timelines: Mapping[str, Timeline]) -> TimedPath:
    """Shift every step as late as the object's arrival and the holders' gaps allow.

    Steps are taken from the last to the first; each may end no later than the next one
    starts, and a grasp transition, which ends the giver's hold, no later than the giver must
    be free again: the end of the gap the search placed that hold in (less the giver's travel
    to where it is next needed) and, for a movable end-effector of capacity one, its travel to
    the object's own next take of it. The gaps come with the path (:attr:`Found.gaps`: the
    search's own, or those :func:`shift_plan_late` finds around each hold), and every hold has
    one: the planner once looked them up here with ``gap_at(start of the hold)``, and a start
    one rounding step before its gap's ``lo`` (the search's start recovered as
    ``arrival - duration``) found none, so the shift went unbounded past the next object's take
    of the same robot (two objects on one capacity-1 end-effector, or a take before its
    release plus travel). Arrivals stay as found: the last step does not move. A step that
    puts the object down where another arm takes it next
    (:func:`~mhandling.planning.search.put_down_by_other`) stays too: that arm's travel starts
    at its end.
    """
    path = found.path
    out: TimedPath = list(path)
    if not path:
        return out
    latest_end = path[-1][1] + path[-1][0].duration
    next_take: dict[str, tuple[float, str]] = {}
    for k in range(len(path) - 1, -1, -1):
        arc, tau = path[k]
        end = latest_end
        if arc.source.ee != arc.target.ee:
            ws = arc.source.workspace
            tl = timelines[arc.source.ee]
            end = min(end, tl.end_for(found.gaps[k], ws))
            if tl.tracks_travel and arc.source.ee in next_take:
                t2, ws2 = next_take[arc.source.ee]
                end = min(end, t2 - tl.travel(ws, ws2))
        new_tau = max(tau, end - arc.duration)
        if new_tau - tau < TIME_TOL:
            new_tau = tau
        if k + 1 < len(path) and put_down_by_other(arc, path[k + 1][0], timelines):
            new_tau = tau  # the taker's travel there starts at its end: it stays
        out[k] = (arc, new_tau)
        if arc.source.ee != arc.target.ee:
            next_take[arc.target.ee] = (new_tau, arc.source.workspace)
        latest_end = new_tau
    return out


def shift_plan_late(stack: Sequence[Pushed], timelines: Mapping[str, Timeline]) -> list[ObjectPlan]:
    """The objects of a finished early pass with their steps shifted late in place.

    ``timelines`` hold the holds of every object of ``stack`` (and the initial holds of the
    objects not pushed); they are not changed. Objects are shifted in queue order, each against
    the holds of all the others as they then are: the gap of each of its holds is the one that
    the *other* objects' holds leave around it (:meth:`Timeline.gap_holding`). Every arrival
    stays the early one.

    Raises:
        PlanningError: When a hold of the early plan lies in no gap of the others' holds (the
            early plan breaks rule V2 or V3: a bug, never skipped).
    """
    tls = {name: tl.copy() for name, tl in timelines.items()}
    out = []
    for pushed in stack:
        obj, op = pushed.obj, pushed.plan
        if op.status is not Status.PLANNED or not pushed.path:
            out.append(op)
            continue
        for ee in pushed.ees:
            tls[ee].remove_object(obj.name)
        holds = holds_of(obj.initial.ee, obj.name, op.steps)
        hold_gaps = []
        for h in holds:
            gap = tls[h.ee].gap_holding(h.start, h.end)
            if gap is None:
                raise PlanningError(
                    f"{obj.name}: its hold of {h.ee} over [{h.start}, {h.end}) s lies in no gap "
                    "of the other objects' holds"
                )
            hold_gaps.append(gap)
        gaps, j = [], 0
        for arc, _ in pushed.path:  # per arc, the gap of the hold it starts in
            gaps.append(hold_gaps[j])
            j += arc.source.ee != arc.target.ee
        path = shift_late(Found(list(pushed.path), tuple(gaps)), tls)
        steps = tuple(Step.of(arc, tau) for arc, tau in path)
        for h in holds_of(obj.initial.ee, obj.name, steps):
            tls[h.ee].add(h)
        out.append(dataclasses.replace(op, steps=steps))
    return out
