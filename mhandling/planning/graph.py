"""The per-object state graph (section III of the paper): :func:`object_graph` as a networkx
``DiGraph``, and :class:`SearchGraph`, the same adjacency prepared for the searches, from which
a checker's rejected arcs are removed for good. See docs/scenarios.md#the-planning-domain.
"""

from __future__ import annotations

import heapq
import math

import networkx as nx

from mhandling.planning.domain import Arc, ObjectSpec, State


def object_graph(obj: ObjectSpec) -> nx.DiGraph:
    """The graph ``G_o`` of one object: nodes are its :class:`~mhandling.planning.domain.State`
    values; each edge carries its :class:`~mhandling.planning.domain.Arc` (attribute ``arc``),
    its duration ``W`` [s] (``weight``) and its kind (``kind``)."""
    g = nx.DiGraph(object=obj.name)
    for st in obj.states() | {obj.initial, obj.goal}:
        g.add_node(st, ee=st.ee, grasp=st.grasp, workspace=st.workspace)
    for arc in obj.arcs:
        g.add_edge(arc.source, arc.target, arc=arc, weight=arc.duration, kind=arc.kind.value)
    return g


class SearchGraph:
    """Adjacency of one object's graph prepared for the planners, with removable arcs.

    ``succ[state]`` lists the outgoing arcs; ``h[state]`` is the static shortest duration [s] to
    the goal, an admissible A* heuristic that stays admissible when arcs are removed.

    ``ids``, ``states``, ``h_of`` and ``out`` are the same adjacency over integer state ids
    (``out[i]`` lists ``(arc, target id, same end-effector)``), so that the searches hash small
    tuples of numbers rather than states.
    """

    __slots__ = (
        "_stay",
        "goal",
        "graph",
        "h",
        "h_of",
        "ids",
        "leave",
        "out",
        "removed",
        "states",
        "succ",
    )

    def __init__(self, obj: ObjectSpec, graph: nx.DiGraph | None = None) -> None:
        self.graph = graph if graph is not None else object_graph(obj)
        self.goal = obj.goal
        self.succ: dict[State, list[Arc]] = {
            node: [data["arc"] for _, _, data in self.graph.out_edges(node, data=True)]
            for node in self.graph.nodes
        }
        dist = nx.single_source_dijkstra_path_length(self.graph.reverse(copy=False), obj.goal)
        self.h: dict[State, float] = {n: dist.get(n, math.inf) for n in self.graph.nodes}
        self.removed: list[Arc] = []
        self._stay: dict[State, float] | None = None
        self.states: list[State] = sorted(self.graph.nodes)
        self.ids: dict[State, int] = {st: i for i, st in enumerate(self.states)}
        self.h_of: list[float] = [self.h[st] for st in self.states]
        self.out: list[list[tuple[Arc, int, bool]]] = [self._out_of(st) for st in self.states]
        self.leave: list[float] = self._leave_times()

    def _leave_times(self) -> list[float]:
        """Per state id, the shortest time [s] in which its end-effector can hand the object on
        (displacements, then the grasp transition that ends the hold); ``inf`` if it cannot."""
        leave = [math.inf] * len(self.states)
        heap = []
        for i, st in enumerate(self.states):
            for arc in self.succ[st]:
                if arc.target.ee != st.ee:
                    leave[i] = min(leave[i], arc.duration)
            if leave[i] < math.inf:
                heap.append((leave[i], i))
        heapq.heapify(heap)
        into: list[list[tuple[int, float]]] = [[] for _ in self.states]
        for i, st in enumerate(self.states):
            for arc in self.succ[st]:
                if arc.target.ee == st.ee:
                    into[self.ids[arc.target]].append((i, arc.duration))
        while heap:
            d, i = heapq.heappop(heap)
            if d > leave[i]:
                continue
            for j, w in into[i]:
                if d + w < leave[j]:
                    leave[j] = d + w
                    heapq.heappush(heap, (d + w, j))
        return leave

    def _out_of(self, state: State) -> list[tuple[Arc, int, bool]]:
        return [(a, self.ids[a.target], a.target.ee == state.ee) for a in self.succ[state]]

    def stay_time(self, state: State) -> float:
        """How long [s] the object stays with ``state``'s end-effector if it follows its static
        shortest path to the goal from ``state``: until the end of the grasp transition that
        takes it away, ``inf`` when that end-effector holds it at the goal."""
        if self._stay is None:
            self._stay = {}
        memo = self._stay
        chain: list[tuple[State, float]] = []
        s = state
        total = 0.0
        while True:
            if s in memo:
                total += memo[s]
                break
            if s == self.goal or self.h.get(s, math.inf) == math.inf or not self.succ[s]:
                total = math.inf
                break
            arc = min(
                self.succ[s], key=lambda a: (a.duration + self.h.get(a.target, math.inf), str(a))
            )
            chain.append((s, total))
            total += arc.duration
            if arc.source.ee != arc.target.ee:
                break
            s = arc.target
        for node, before in chain:
            memo[node] = total - before
        return total

    def remove(self, arc: Arc) -> None:
        """Drop ``arc`` for the rest of this object's planning (the heuristic stays admissible)."""
        self.succ[arc.source] = [a for a in self.succ[arc.source] if a.key != arc.key]
        self.out[self.ids[arc.source]] = self._out_of(arc.source)
        self.leave = self._leave_times()
        self.removed.append(arc)
        self._stay = None

    def has_static_path(self, start: State) -> bool:
        """Whether the goal is reachable from ``start`` at all, ignoring time."""
        if start == self.goal:
            return True
        seen = {start}
        stack = [start]
        while stack:
            s = stack.pop()
            for arc in self.succ.get(s, ()):
                t = arc.target
                if t == self.goal:
                    return True
                if t not in seen:
                    seen.add(t)
                    stack.append(t)
        return False

    def static_cost(self, start: State) -> float:
        """Shortest duration [s] from ``start`` to the goal ignoring other objects."""
        return self.h.get(start, math.inf)
