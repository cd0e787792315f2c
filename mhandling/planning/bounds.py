"""Lower bounds on the makespan of a queue, valid for every planner and every queue order.

:func:`lower_bound` gives the larger of the *path* bound (release plus shortest path) and the
*end-effector* bound (the one-machine bound with heads and tails, over an end-effector's
capacity), with its source; :func:`object_bounds` gives one object's share. Both ignore empty
travel (rule V3). Times in seconds. See docs/planners.md#lower-bounds.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import networkx as nx

from mhandling.planning.domain import Domain, ObjectSpec, State
from mhandling.planning.graph import object_graph


@dataclass(frozen=True)
class ObjectBound:
    """One object's share of the bounds [s]."""

    name: str
    earliest: float  #: release plus the object's own shortest path
    #: per end-effector every path passes through: (head r, hold p, tail q)
    through: tuple[tuple[str, float, float, float], ...]


@dataclass(frozen=True)
class LowerBound:
    """A lower bound [s] on the makespan and where it comes from."""

    value: float
    path: float  #: the path bound
    ee: float  #: the end-effector bound
    ee_name: str | None  #: the end-effector that gives :attr:`ee`
    objects: tuple[ObjectBound, ...]

    @property
    def source(self) -> str:
        if self.ee > self.path and self.ee_name is not None:
            return f"end-effector {self.ee_name}"
        return "shortest paths"

    def gap(self, makespan: float) -> float:
        """Relative gap ``(makespan - bound) / bound`` (0 when the bound is 0)."""
        return (makespan - self.value) / self.value if self.value > 0 else 0.0

    def to_json(self) -> dict[str, object]:
        return {"value": round(self.value, 6), "source": self.source}


def object_bounds(obj: ObjectSpec, graph: nx.DiGraph | None = None) -> ObjectBound:
    """The bounds of one object on its own graph: its release plus its shortest path, and per
    end-effector that every path passes through its head, hold and tail (see
    docs/planners.md#lower-bounds)."""
    if obj.initial == obj.goal:
        return ObjectBound(obj.name, obj.release, ())
    g = graph if graph is not None else object_graph(obj)
    return _object_bound(obj, g)


def _object_bound(obj: ObjectSpec, g: nx.DiGraph) -> ObjectBound:
    fwd = nx.single_source_dijkstra_path_length(g, obj.initial)
    back = nx.single_source_dijkstra_path_length(g.reverse(copy=False), obj.goal)
    shortest = fwd.get(obj.goal, math.inf)
    if shortest == math.inf:  # never delivered: no part of the makespan
        return ObjectBound(obj.name, -math.inf, ())
    through = []
    ees = sorted({s.ee for s in g.nodes} - {obj.initial.ee, obj.goal.ee})
    for ee in ees:
        others = nx.subgraph_view(g, filter_node=lambda s, ee=ee: s.ee != ee)
        if nx.has_path(others, obj.initial, obj.goal):
            continue
        mine = [s for s in g.nodes if s.ee == ee]
        enters = [u for v in mine for u, _ in g.in_edges(v) if u.ee != ee]
        leaves = [v for u in mine for _, v in g.out_edges(u) if v.ee != ee]
        head = min((fwd.get(u, math.inf) for u in enters), default=math.inf)
        tail = min((back.get(v, math.inf) for v in leaves), default=math.inf)
        hold = time_on(g, obj.initial, obj.goal, ee)
        if math.isfinite(head + hold + tail):
            through.append((ee, obj.release + head, hold, tail))
    return ObjectBound(obj.name, obj.release + shortest, tuple(through))


def time_on(g: nx.DiGraph, initial: State, goal: State, ee: str) -> float:
    """The least total time [s] an object spends with ``ee`` on any path from ``initial`` to
    ``goal`` of its graph ``g``: the durations of the arcs that touch ``ee`` (grasp transitions
    onto and away from it, its displacements), the others counting zero."""

    def weight(u: State, v: State, d: dict[str, float]) -> float:
        return d["weight"] if ee in (u.ee, v.ee) else 0.0

    try:
        return float(nx.dijkstra_path_length(g, initial, goal, weight=weight))
    except nx.NetworkXNoPath:
        return math.inf


def lower_bound(domain: Domain, objects: Iterable[ObjectSpec] | None = None) -> LowerBound:
    """The best of the two lower bounds on the makespan of ``domain``'s queue (or ``objects``).

    Objects that share their arcs, initial and goal state (generated and scenario queues do)
    share one computation apart from their release.
    """
    objs = tuple(domain.objects if objects is None else objects)
    cache: dict[tuple[int, State, State], ObjectBound] = {}
    graphs: dict[int, nx.DiGraph] = {}
    bounds = []
    for obj in objs:
        if obj.initial == obj.goal:
            bounds.append(ObjectBound(obj.name, obj.release, ()))
            continue
        key = (id(obj.arcs), obj.initial, obj.goal)
        base = cache.get(key)
        if base is None:
            g = graphs.get(id(obj.arcs))
            if g is None:
                g = graphs[id(obj.arcs)] = object_graph(obj)
            base = _object_bound(_released_at_zero(obj), g)
            cache[key] = base
        bounds.append(
            ObjectBound(
                obj.name,
                obj.release + base.earliest,
                tuple((e, obj.release + r, p, q) for e, r, p, q in base.through),
            )
        )
    path = max((b.earliest for b in bounds), default=0.0)
    capacity = {e.name: e.capacity for e in domain.end_effectors}
    per_ee: dict[str, list[tuple[float, float, float]]] = {}
    for b in bounds:
        for e, r, p, q in b.through:
            per_ee.setdefault(e, []).append((r, p, q))
    ee_value, ee_name = 0.0, None
    for e, jobs in sorted(per_ee.items()):
        value = _heads_tails_bound(jobs, capacity[e])
        if value > ee_value:
            ee_value, ee_name = value, e
    return LowerBound(max(path, ee_value), path, ee_value, ee_name, tuple(bounds))


def _released_at_zero(obj: ObjectSpec) -> ObjectSpec:
    return ObjectSpec(obj.name, 0.0, obj.initial, obj.goal, obj.arcs, obj.type)


def _heads_tails_bound(jobs: list[tuple[float, float, float]], capacity: int) -> float:
    """``max over S of min r + sum p / c + min q``, ``S`` the jobs with a head at least ``r_k``."""
    best = 0.0
    work = 0.0
    tail = math.inf
    for r, p, q in sorted(jobs, reverse=True):  # latest heads first: S grows
        work += p
        tail = min(tail, q)
        best = max(best, r + work / capacity + tail)
    return best
