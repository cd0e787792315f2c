"""Shortest-time search for one object on its time-varying graph.

Two searches share one interface, :data:`Search`: ``search(obj, graph, timelines)`` gives a
:class:`Found` (the timed arcs and the gap of each hold) or ``None``. :func:`sipp_search`
(planner ``sipp``) is Safe Interval Path Planning, exact and complete; :func:`paper_search`
(planner ``paper``) is the paper's time-dependent A*. Both keep rule V3 through the gaps of
:mod:`mhandling.planning.timeline`. See docs/planners.md#queue-planning.
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from mhandling.options import TIME_TOL
from mhandling.planning.domain import Arc, ObjectSpec, State
from mhandling.planning.graph import SearchGraph
from mhandling.planning.timeline import INF, Gap, Timeline

#: A timed path: each arc with its start time [s].
TimedPath = list[tuple[Arc, float]]


@dataclass(frozen=True)
class Found:
    """A path a search found: its timed arcs, and per arc the gap it was placed in.

    ``gaps[k]`` is the gap of the timeline of ``path[k]``'s *source* end-effector in which the
    object is held when arc ``k`` starts: the gap the search chose for that hold. Whoever
    moves the steps afterwards (:func:`mhandling.planning.planner.shift_late`) must keep each
    hold inside its gap, and takes the gap from here rather than looking it up again by time:
    a start time one rounding step before its gap's ``lo`` would find no gap at all.
    """

    path: TimedPath
    gaps: tuple[Gap, ...]


Search = Callable[[ObjectSpec, SearchGraph, Mapping[str, Timeline]], Found | None]


def _own_release(
    parents: Mapping[object, tuple[object, Arc | None, float]], key: object, ee: str
) -> tuple[float, str] | None:
    """Last time and workspace at which the object itself released ``ee`` on the path so far."""
    while key is not None:
        parent, arc, tau = parents[key]
        if arc is not None and arc.source.ee == ee and arc.target.ee != ee:
            return tau + arc.duration, arc.source.workspace
        key = parent
    return None


def _start_gap(obj: ObjectSpec, timelines: Mapping[str, Timeline]) -> Gap | None:
    return timelines[obj.initial.ee].gap_at(0.0)


def sipp_search(
    obj: ObjectSpec, graph: SearchGraph, timelines: Mapping[str, Timeline]
) -> Found | None:
    """Earliest-arrival path of ``obj`` over (state, gap) pairs; ``None`` if there is none.

    Successors through a grasp transition are generated lazily, one gap of the taker at a time
    in time order (their arrivals, hence their A* keys, only grow): a timeline with hundreds of
    future gaps costs one heap entry per gap actually reached, not one per gap. Keys are
    ``(state id, gap start)`` pairs of numbers. A transition's start is kept as computed, not
    recovered from its arrival by subtraction (``(tau + w) - w`` can be one rounding step below
    ``tau``, hence below the start of the taker's gap).
    """
    h = graph.h_of
    leave = graph.leave
    out = graph.out
    states = graph.states
    if obj.initial not in graph.ids or graph.goal not in graph.ids:
        return None
    goal = graph.ids[graph.goal]
    g0 = _start_gap(obj, timelines)
    if g0 is None:
        return None
    s0 = graph.ids[obj.initial]
    start: _Key = (s0, g0.lo)
    # key -> (parent key, arc into it, start time of that arc)
    parents: dict[object, tuple[object, Arc | None, float]] = {start: (None, None, 0.0)}
    best: dict[_Key, float] = {start: obj.release}
    gap_of: dict[_Key, Gap] = {start: g0}
    # per key, the object's own last release time and workspace of each end-effector so far
    released: dict[_Key, dict[str, tuple[float, str]]] = {start: {}}
    counter = itertools.count()
    # (f, t, tie, key, cursor): a node, or with a cursor (cursor, gap index, start) the next
    # gap of a transition
    heap: list[tuple[float, float, int, _Key, tuple[_Cursor, int, float] | None]] = [
        (obj.release + h[s0], obj.release, next(counter), start, None)
    ]
    closed: set[_Key] = set()
    heappush, heappop = heapq.heappush, heapq.heappop

    def advance(cur: _Cursor, k: int) -> None:
        """Queue the first usable gap of the taker from index ``k`` on, if any."""
        _parent, arc, tid, t, latest, tl_j, own, put = cur
        ws = arc.source.workspace
        gaps_j = tl_j.gaps
        w_dur = arc.duration
        is_goal = tid == goal
        stay = w_dur + leave[tid]  # the shortest hold of the taker, hand-on included
        for k2 in range(k, len(gaps_j)):
            gj = gaps_j[k2]
            if gj.lo > latest + TIME_TOL:
                return
            if is_goal and gj.hi != INF:
                continue
            tau = max(t, tl_j.start_for(gj, ws))
            if own is not None:
                tau = max(tau, own[0] + tl_j.travel(own[1], ws))
            if put and gj.lo < t:
                tau = max(tau, t + tl_j.travel(gj.lo_ws, ws))
            if tau > latest + TIME_TOL or tau + w_dur > gj.hi + TIME_TOL:
                continue
            if not is_goal and tau + stay > gj.hi + TIME_TOL:
                continue  # the taker could not hand it on before its gap closes: a dead end
            arrive = tau + w_dur
            heappush(heap, (arrive + h[tid], arrive, next(counter), (tid, gj.lo), (cur, k2, tau)))
            return

    while heap:
        f, t, _, key, cursor = heappop(heap)
        if cursor is not None:
            cur, k, tau = cursor
            advance(cur, k + 1)
            if key in closed or t >= best.get(key, INF) - TIME_TOL:
                continue
            best[key] = t
            arc = cur[1]
            parents[key] = (cur[0], arc, tau)
            gap_of[key] = cur[5].gaps[k]
            mine = dict(released[cur[0]])  # type: ignore[index]
            mine[arc.source.ee] = (t, arc.source.workspace)
            released[key] = mine
            heappush(heap, (f, t, next(counter), key, None))
            continue
        if key in closed or t > best[key] + TIME_TOL:
            continue
        closed.add(key)
        sid = key[0]
        gap = gap_of[key]
        if sid == goal and gap.hi == INF:
            return _reconstruct(parents, gap_of, key)
        state = states[sid]
        tl_i = timelines[state.ee]
        for arc, tid, same_ee in out[sid]:
            h_t = h[tid]
            if h_t == INF:
                continue
            w_dur = arc.duration
            if same_ee:  # displacement: same hold, same gap
                arrive = t + w_dur
                nkey = (tid, gap.lo)
                if (
                    arrive <= gap.hi + TIME_TOL
                    and nkey not in closed
                    and (arrive < best.get(nkey, INF) - TIME_TOL)
                ):
                    best[nkey] = arrive
                    parents[nkey] = (key, arc, t)
                    gap_of[nkey] = gap
                    released[nkey] = released[key]
                    heappush(heap, (arrive + h_t, arrive, next(counter), nkey, None))
                continue
            latest = tl_i.end_for(gap, state.workspace) - w_dur  # holder keeps it until the end
            if t > latest + TIME_TOL:
                continue
            tl_j = timelines[arc.target.ee]
            own = released[key].get(tl_j.ee.name) if tl_j.tracks_travel else None
            put = put_down_by_other(parents[key][1], arc, timelines)
            advance((key, arc, tid, t, latest, tl_j, own, put), tl_j.first_gap_after(t))
    return None


_Key = tuple[int, float]
#: A lazily expanded transition: (parent key, arc, target id, parent's arrival, latest start,
#: taker's timeline, the object's own last release of the taker or None, whether the taker
#: travels only after the arrival: :func:`put_down_by_other`).
_Cursor = tuple[object, Arc, int, float, float, Timeline, "tuple[float, str] | None", bool]


def put_down_by_other(into: Arc | None, arc: Arc, timelines: Mapping[str, Timeline]) -> bool:
    """Whether transition ``arc`` takes an object that transition ``into`` (the arc that
    brought it to its holder, None at the start) put down in the same workspace, both
    end-effectors drawing back (:attr:`~mhandling.planning.domain.EndEffector.draws_back`)
    and different: the taker then starts its travel there only at the object's arrival."""
    if into is None or into.source.ee == into.target.ee:
        return False
    giver, taker = into.source.ee, arc.target.ee
    return (
        giver != taker
        and into.source.workspace == arc.source.workspace
        and timelines[giver].ee.draws_back
        and timelines[taker].ee.draws_back
    )


def paper_search(
    obj: ObjectSpec, graph: SearchGraph, timelines: Mapping[str, Timeline]
) -> Found | None:
    """The paper's time-dependent A*, then, if it finds nothing, the same search with every
    end-effector taken only once it is free for good (always possible when a path exists
    through end-effectors that earlier objects leave eventually)."""
    path = _paper_search(obj, graph, timelines, conservative=False)
    if path is None:
        path = _paper_search(obj, graph, timelines, conservative=True)
    return path


def _paper_search(
    obj: ObjectSpec, graph: SearchGraph, timelines: Mapping[str, Timeline], conservative: bool
) -> Found | None:
    """One label (arrival, hold gap) per state; see :func:`paper_search`."""
    goal = graph.goal
    h = graph.h
    g0 = _start_gap(obj, timelines)
    if g0 is None:
        return None
    start = obj.initial
    parents: dict[object, tuple[object, Arc | None, float]] = {start: (None, None, 0.0)}
    best: dict[State, float] = {start: obj.release}
    hold_gap: dict[State, Gap] = {start: g0}
    counter = itertools.count()
    heap = [(obj.release + h.get(start, INF), obj.release, next(counter), start)]
    closed: set[State] = set()
    while heap:
        _, t, _, state = heapq.heappop(heap)
        if state in closed or t > best[state] + TIME_TOL:
            continue
        closed.add(state)
        gap = hold_gap[state]
        if state == goal:
            return _reconstruct(parents, hold_gap, state) if gap.hi == INF else None
        tl_i = timelines[state.ee]
        for arc in graph.succ[state]:
            tgt = arc.target
            if tgt in closed or h.get(tgt, INF) == INF:
                continue
            w_dur = arc.duration
            if tgt.ee == state.ee:
                tau, new_gap = t, gap
                if tau + w_dur > gap.hi + TIME_TOL:
                    continue
            else:
                ws = state.workspace
                tl_j = timelines[tgt.ee]
                hold = INF if conservative or tgt == goal else w_dur + graph.stay_time(tgt)
                tau = _penalised_start(tl_j, ws, t, hold)
                own = _own_release(parents, state, tgt.ee) if tl_j.tracks_travel else None
                if own is not None:
                    tau = _penalised_start(
                        tl_j, ws, max(tau, own[0] + tl_j.travel(own[1], ws)), hold
                    )
                found = tl_j.gap_at(tau)
                if (
                    found is not None
                    and found.lo < t
                    and put_down_by_other(parents[state][1], arc, timelines)
                ):
                    later = t + tl_j.travel(found.lo_ws, ws)
                    if later > tau:
                        tau = _penalised_start(tl_j, ws, later, hold)
                        found = tl_j.gap_at(tau)
                if tau + w_dur > tl_i.end_for(gap, ws) + TIME_TOL:
                    continue  # the holder would keep the object into one of its busy intervals
                if found is None or tau + w_dur > found.hi + TIME_TOL:
                    continue
                new_gap = found
            arrive = tau + w_dur
            if arrive < best.get(tgt, INF) - TIME_TOL:
                best[tgt] = arrive
                parents[tgt] = (state, arc, tau)
                hold_gap[tgt] = new_gap
                heapq.heappush(heap, (arrive + h[tgt], arrive, next(counter), tgt))
    return None


def _penalised_start(tl: Timeline, ws: str, t: float, hold: float) -> float:
    """Start time after the penalties of equation (1) for every busy interval, in time order.

    The busy intervals of ``tl`` for taking an object in ``ws`` are the complement of the gaps'
    usable windows ``[start_for(gap, ws), gap.hi)``; ``hold`` is how long the object will stay
    (the arc's ``W``, or ``inf`` for the goal).
    """
    tau = t
    gaps = tl.gaps
    # gaps that end before t cannot push it; start from the one before the first that ends later
    first = max(0, tl.first_gap_after(t) - 1)
    prev_hi = gaps[first - 1].hi if first > 0 else 0.0
    for gap in gaps[first:]:
        t_b = tl.start_for(gap, ws)
        if t_b > prev_hi and prev_hi - hold < tau < t_b:
            tau = t_b
        prev_hi = gap.hi
    if prev_hi < INF and prev_hi - hold < tau:
        return INF  # busy forever after the last gap
    return tau


def _reconstruct(
    parents: Mapping[Any, tuple[Any, Arc | None, float]], gap_of: Mapping[Any, Gap], key: Any
) -> Found:
    """The path to ``key`` with, per arc, the hold gap of the node it leaves."""
    out: TimedPath = []
    gaps: list[Gap] = []
    while key is not None:
        parent, arc, tau = parents[key]
        if arc is not None:
            out.append((arc, tau))
            gaps.append(gap_of[parent])
        key = parent
    out.reverse()
    gaps.reverse()
    return Found(out, tuple(gaps))


SEARCHES: dict[str, Search] = {"sipp": sipp_search, "paper": paper_search}
