"""Multi-object serial planning (Algorithms 1 and 2 of the paper) on time-varying graphs.

Objects are planned in queue (FIFO) order. Each object is searched on its own graph given the
occupation of end-effectors left by the objects before it; its holds are then added to the
timelines. Objects further down the queue are taken to stay in their initial holder until their
own turn, so that no plan can put an object where a queued one still sits.

A *checker* (the ``GraphToCartesian`` / ``GetFailedConversion`` pair of Algorithm 1) can be
plugged in: it sees each candidate path and names an arc it cannot realise; the arc is removed
from that object's graph and the object is searched again (backtracking). An object with no path
even in infinite time is skipped with its reason (Algorithm 2).

Timing: a search gives each step its earliest start. With ``timing="late"`` (the default) the
steps of each object are then shifted as late as possible without delaying its arrival, so that
an object waits in the holder it is in before the bottleneck (typically the table it starts on)
rather than in a robot's hand: robots are held only while they work, which leaves them free for
the objects after it.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from mhandling.commands import merge_commands
from mhandling.domain import Arc, Domain, ObjectSpec, State
from mhandling.errors import PlanningError
from mhandling.graph import SearchGraph
from mhandling.plan import ObjectPlan, Plan, Status, Step, holds_of
from mhandling.search import EPS, SEARCHES, Found, TimedPath
from mhandling.timeline import INF, Hold, Timeline, build_timelines

#: ``checker(object, steps) -> rejected arc or None``.
Checker = Callable[[ObjectSpec, tuple[Step, ...]], Arc | tuple[State, State] | None]

PLANNERS = tuple(SEARCHES)
TIMINGS = ("late", "early")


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
) -> Plan:
    """Plan the whole queue of ``domain`` and merge the result into commands.

    Args:
        domain: The factory and its queue of objects.
        planner: ``"sipp"`` (exact earliest arrival) or ``"paper"`` (time-dependent A*).
        checker: Optional callable that rejects arcs it cannot realise (backtracking).
        timing: ``"late"`` (shift each object's steps as late as its arrival allows) or
            ``"early"`` (every step at its earliest start).
        max_backtracks: Arcs a checker may reject per object before the object is skipped.
        stats: Filled with planning times when given.
        progress: Called as ``progress(done, total, object_name)`` after each object.

    Other queue orders than FIFO: :func:`mhandling.order.plan_ordered`.
    """
    queue = QueuePlanner(
        domain, planner, checker=checker, timing=timing, max_backtracks=max_backtracks
    )
    results: list[ObjectPlan] = []
    for index, obj in enumerate(domain.objects):
        t0 = time.perf_counter()
        results.append(queue.push(obj, stats))
        if stats is not None:
            stats.seconds.append(time.perf_counter() - t0)
        if progress is not None:
            progress(index + 1, len(domain.objects), obj.name)
    return queue.plan(results)


class QueuePlanner:
    """Serial planning of objects one after another, with undo: the state of the timelines.

    :meth:`push` plans one more object against the holds of those pushed before it (objects
    not pushed yet stay in their initial holders) and adds its holds; :meth:`pop` takes the
    last one back. Order search (:mod:`mhandling.order`) explores queue orders with these two.
    """

    def __init__(
        self,
        domain: Domain,
        planner: str = "sipp",
        *,
        checker: Checker | None = None,
        timing: str = "late",
        max_backtracks: int = 1000,
    ) -> None:
        if planner not in SEARCHES:
            raise PlanningError(f"unknown planner {planner!r}; choose one of {', '.join(PLANNERS)}")
        if timing not in TIMINGS:
            raise PlanningError(f"unknown timing {timing!r}; choose one of {', '.join(TIMINGS)}")
        self.domain = domain
        self.planner = planner
        self.search = SEARCHES[planner]
        self.checker = checker
        self.timing = timing
        self.max_backtracks = max_backtracks
        self.timelines = build_timelines(domain.end_effectors, domain.travel_time)
        _reserve_initial_holds(domain, self.timelines)
        # objects that share their arcs (same type) and their goal share one search graph
        self._graphs: dict[tuple[int, State], tuple[tuple[Arc, ...], SearchGraph]] = {}
        #: the pushed objects, in order, with their plans and the end-effectors they hold
        self.stack: list[tuple[ObjectSpec, ObjectPlan, tuple[str, ...]]] = []

    @property
    def makespan(self) -> float:
        """Last delivery [s] of the objects pushed so far."""
        times = [p.delivered_at for _, p, _ in self.stack if p.delivered_at is not None]
        return max(times, default=0.0)

    def push(self, obj: ObjectSpec, stats: PlanStats | None = None) -> ObjectPlan:
        """Plan ``obj`` after the objects pushed so far and add its holds."""
        timelines = self.timelines
        timelines[obj.initial.ee].remove_object(obj.name)
        key = (id(obj.arcs), obj.goal)
        cached = self._graphs.get(key)
        if cached is None or cached[0] is not obj.arcs or cached[1].removed:
            graph = SearchGraph(obj)
            self._graphs[key] = (obj.arcs, graph)
        else:
            graph = cached[1]
        result = _plan_object(
            obj,
            graph,
            timelines,
            self.search,
            self.checker,
            self.timing,
            self.max_backtracks,
            stats,
        )
        if graph.removed:
            self._graphs.pop(key, None)  # a pruned graph belongs to this object alone
            if stats is not None:
                stats.removed_arcs[obj.name] = list(graph.removed)
        if result.status is Status.PLANNED:
            holds = holds_of(obj.initial.ee, obj.name, result.steps)
        else:  # a skipped object stays where it is
            holds = [Hold(obj.initial.ee, obj.name, 0.0, INF, None, None, initial=True)]
        for hold in holds:
            timelines[hold.ee].add(hold)
        self.stack.append((obj, result, tuple(sorted({h.ee for h in holds}))))
        return result

    def pop(self) -> ObjectPlan:
        """Take the last pushed object back: it returns to its initial holder, unplanned."""
        obj, result, ees = self.stack.pop()
        for ee in ees:
            self.timelines[ee].remove_object(obj.name)
        self.timelines[obj.initial.ee].add(
            Hold(obj.initial.ee, obj.name, 0.0, INF, None, None, True)
        )
        return result

    def plan(self, results: list[ObjectPlan] | None = None) -> Plan:
        """The plan of the pushed objects, in the domain's queue order, with its commands."""
        done = (
            {p.name: p for _, p, _ in self.stack}
            if results is None
            else {p.name: p for p in results}
        )
        objects = tuple(done[o.name] for o in self.domain.objects if o.name in done)
        return Plan(
            self.domain.scenario, self.planner, objects, merge_commands(self.domain, objects)
        )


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
    search: Callable[..., Found | None],
    checker: Checker | None,
    timing: str,
    max_backtracks: int,
    stats: PlanStats | None,
) -> ObjectPlan:
    if not graph.has_static_path(obj.initial):
        why = "the goal cannot be reached from the initial state in the object's graph"
        if graph.removed:
            why += (
                " once the arcs rejected by the checker are removed ("
                + ", ".join(str(a) for a in graph.removed)
                + ")"
            )
        return ObjectPlan(obj.name, Status.SKIPPED, (), why)
    for _ in range(max_backtracks + 1):
        if stats is not None:
            stats.searches += 1
        found = search(obj, graph, timelines)
        if found is None:
            if not graph.has_static_path(obj.initial):
                return _plan_object(obj, graph, timelines, search, None, timing, 0, None)
            return ObjectPlan(obj.name, Status.SKIPPED, (), _blocked_reason(obj, graph, timelines))
        path = shift_late(found, timelines) if timing == "late" else found.path
        steps = tuple(Step.of(arc, tau) for arc, tau in path)
        if checker is None:
            return ObjectPlan(obj.name, Status.PLANNED, steps)
        rejected = checker(obj, steps)
        if rejected is None:
            return ObjectPlan(obj.name, Status.PLANNED, steps)
        key = rejected.key if isinstance(rejected, Arc) else rejected
        arc = next((a for a in graph.succ.get(key[0], ()) if a.key == key), None)
        if arc is None:
            raise PlanningError(
                f"checker rejected {key[0]} -> {key[1]}, which is not an arc of {obj.name}"
            )
        graph.remove(arc)
    return ObjectPlan(
        obj.name, Status.SKIPPED, (), f"more than {max_backtracks} arcs rejected by the checker"
    )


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
    the object's own next take of it. The gap is the search's own (:attr:`Found.gaps`), never
    found again from a time: the planner once looked it up with ``gap_at(start of the hold)``,
    and a start one rounding step before its gap's ``lo`` (the search's start recovered as
    ``arrival - duration``) found none, so the shift went unbounded past the next object's take
    of the same robot (two objects on one capacity-1 end-effector, or a take before its
    release plus travel). Arrivals stay as found: the last step does not move.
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
        if new_tau - tau < EPS:
            new_tau = tau
        out[k] = (arc, new_tau)
        if arc.source.ee != arc.target.ee:
            next_take[arc.target.ee] = (new_tau, arc.source.workspace)
        latest_end = new_tau
    return out
