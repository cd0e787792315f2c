"""Occupation timelines of end-effectors: who holds what, when, and the free gaps between.

A :class:`Timeline` stores the :class:`Hold` values of one end-effector and answers, for the
planners, in which :class:`Gap` one more object can be held (for a movable end-effector of
capacity one, with the travel between workspaces: rule V3). Times in seconds. See
docs/planners.md#queue-planning.
"""

from __future__ import annotations

import bisect
import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

from mhandling.options import TIME_TOL
from mhandling.planning.domain import EndEffector

INF = math.inf

#: ``travel(source, target) -> seconds``; ``source`` ``None`` means "anywhere" (0 s).
TravelFn = Callable[[str | None, str], float]


@dataclass(frozen=True)
class Hold:
    """Object ``object`` held by end-effector ``ee`` over ``[start, end)`` [s]."""

    ee: str
    object: str
    start: float
    end: float
    take_ws: str | None  #: workspace where it was taken (None: held from the start)
    release_ws: str | None  #: workspace where it is released (None: never)
    initial: bool = False  #: held from time 0 as the object's initial state


@dataclass(frozen=True)
class Gap:
    """A free interval ``[lo, hi)`` of one end-effector [s].

    ``lo_ws`` is where the end-effector is at ``lo`` and ``hi_ws`` where it must be at ``hi``
    (``None``: no travel constraint).
    """

    lo: float
    hi: float
    lo_ws: str | None
    hi_ws: str | None


def _time_order(hold: Hold) -> tuple[float, float]:
    return (hold.start, hold.end)


class Timeline:
    """Holds of one end-effector, in time order (start, then end), and the gaps they leave."""

    __slots__ = (
        "_gap_his",
        "_gaps",
        "_memo",
        "_travel",
        "capacity",
        "ee",
        "holds",
        "tracks_travel",
    )

    def __init__(self, ee: EndEffector, travel: TravelFn) -> None:
        self.ee = ee
        self.capacity = ee.capacity
        self.tracks_travel = ee.movable and ee.capacity == 1
        self._travel = travel
        self.holds: list[Hold] = []
        self._gaps: list[Gap] | None = None
        self._gap_his: list[float] = []
        self._memo: dict[tuple[str | None, str], float] = {}  # travel times, asked often

    def copy(self) -> Timeline:
        """A timeline of the same end-effector with the same holds; edits stay apart."""
        twin = Timeline(self.ee, self._travel)
        twin.holds = list(self.holds)
        twin._memo = self._memo
        if self._gaps is not None:
            twin._gaps, twin._gap_his = list(self._gaps), list(self._gap_his)
        return twin

    # ---------------------------------------------------------------- edits

    def add(self, hold: Hold) -> None:
        bisect.insort(self.holds, hold, key=_time_order)
        if self._gaps is not None and self.tracks_travel and not hold.initial:
            self._split_gap(hold)
        else:
            self._gaps = None

    def _split_gap(self, hold: Hold) -> None:
        """Cut ``hold`` out of the one gap that contains it, in place (``O(log n)`` to find it;
        the list insert moves pointers only). Anything else rebuilds the gaps when next asked."""
        gaps = self._gaps
        assert gaps is not None
        i = bisect.bisect_right(self._gap_his, hold.start)
        if i >= len(gaps) or not (gaps[i].lo <= hold.start and hold.end <= gaps[i].hi):
            self._gaps = None
            return
        g = gaps[i]
        pieces = []
        if hold.start > g.lo:
            pieces.append(Gap(g.lo, hold.start, g.lo_ws, hold.take_ws))
        if g.hi > hold.end:
            pieces.append(Gap(hold.end, g.hi, hold.release_ws, g.hi_ws))
        gaps[i : i + 1] = pieces
        self._gap_his[i : i + 1] = [p.hi for p in pieces]

    def remove_object(self, name: str) -> list[Hold]:
        """Remove and return every hold of object ``name``."""
        gone = [h for h in self.holds if h.object == name]
        if gone and self._gaps is not None and self.tracks_travel:
            for hold in gone:
                self._merge_gaps(hold)
        elif gone:
            self.holds = [h for h in self.holds if h.object != name]
            self._gaps = None
        return gone

    def _merge_gaps(self, hold: Hold) -> None:
        """Remove ``hold`` and join the gaps on either side of it in place (the inverse of
        :meth:`_split_gap`). Holds that overlap it rebuild the gaps when next asked."""
        holds = self.holds
        p = bisect.bisect_left(holds, _time_order(hold), key=_time_order)
        while holds[p] is not hold:
            p += 1
        prev = holds[p - 1] if p > 0 else None
        nxt = holds[p + 1] if p + 1 < len(holds) else None
        del holds[p]
        gaps = self._gaps
        if gaps is None:  # an earlier hold of the same object was not merged in place
            return
        i = bisect.bisect_left(self._gap_his, hold.start)  # the gap before it, else after it
        before = gaps[i] if i < len(gaps) and gaps[i].hi == hold.start else None
        k = i + (before is not None)
        after = gaps[k] if k < len(gaps) and gaps[k].lo == hold.end else None
        if before is not None:
            lo, lo_ws = before.lo, before.lo_ws
        elif prev is None and hold.start == 0.0:
            lo, lo_ws = 0.0, self.ee.home
        elif prev is not None and prev.end == hold.start:
            lo, lo_ws = hold.start, prev.release_ws
        else:
            self._gaps = None
            return
        if after is not None:
            hi, hi_ws = after.hi, after.hi_ws
        elif nxt is None and hold.end == INF:
            hi, hi_ws = INF, None
        elif nxt is not None and nxt.start == hold.end:
            hi, hi_ws = hold.end, None if nxt.initial else nxt.take_ws
        else:
            self._gaps = None
            return
        merged = [Gap(lo, hi, lo_ws, hi_ws)] if lo < hi else []
        j = k + (after is not None)
        gaps[i:j] = merged
        self._gap_his[i:j] = [g.hi for g in merged]

    # ---------------------------------------------------------------- queries

    def travel(self, source: str | None, target: str) -> float:
        key = (source, target)
        t = self._memo.get(key)
        if t is None:
            t = self._memo[key] = self._travel(source, target)
        return t

    def start_for(self, gap: Gap, ws: str) -> float:
        """Earliest time [s] at which this end-effector can take an object in ``ws``."""
        if gap.lo_ws is None:
            return gap.lo
        return gap.lo + self.travel(gap.lo_ws, ws)

    def end_for(self, gap: Gap, ws: str) -> float:
        """Latest time [s] by which it must have released an object in ``ws``."""
        if gap.hi_ws is None or gap.hi == INF:
            return gap.hi
        return gap.hi - self.travel(ws, gap.hi_ws)

    @property
    def gaps(self) -> list[Gap]:
        if self._gaps is None:
            self._gaps = self._build_gaps()
            self._gap_his = [g.hi for g in self._gaps]
        return self._gaps

    def first_gap_after(self, t: float) -> int:
        """Index in :attr:`gaps` of the first gap that ends after time ``t``."""
        gaps = self.gaps  # builds the cache
        return bisect.bisect_right(self._gap_his, t) if gaps else 0

    def gaps_from(self, t: float) -> list[Gap]:
        """Gaps that end after time ``t``, in time order."""
        return self.gaps[self.first_gap_after(t) :]

    def gap_at(self, t: float) -> Gap | None:
        """The gap containing time ``t`` (``lo <= t < hi``), if any."""
        for gap in self.gaps_from(t):
            return gap if gap.lo <= t else None
        return None

    def gap_holding(self, start: float, end: float) -> Gap | None:
        """The gap that a hold over ``[start, end)`` [s] lies in, up to :data:`TIME_TOL` at either
        end (a start computed as ``end - duration`` can fall a rounding step before ``lo``);
        ``None`` when there is none."""
        gaps = self.gaps
        i = bisect.bisect_left(self._gap_his, start - TIME_TOL)
        for gap in gaps[i : i + 2]:
            if gap.lo <= start + TIME_TOL and end <= gap.hi + TIME_TOL:
                return gap
        return None

    def count_at(self, t: float) -> int:
        return sum(1 for h in self.holds if h.start <= t < h.end)

    # ---------------------------------------------------------------- building

    def _build_gaps(self) -> list[Gap]:
        if self.tracks_travel:
            return self._gaps_single()
        return self._gaps_counting()

    def _gaps_single(self) -> list[Gap]:
        holds = sorted(self.holds, key=lambda h: (h.start, h.end))
        gaps: list[Gap] = []
        lo, lo_ws = 0.0, self.ee.home
        for h in holds:
            take_ws = h.take_ws
            if h.initial:
                take_ws = None  # held from the start: wherever it is, it is there at t=0
            if h.start > lo:
                gaps.append(Gap(lo, h.start, lo_ws, take_ws))
            lo, lo_ws = max(lo, h.end), h.release_ws
        if lo < INF:
            gaps.append(Gap(lo, INF, lo_ws, None))
        return gaps

    def _gaps_counting(self) -> list[Gap]:
        events: list[tuple[float, int]] = []
        for h in self.holds:
            events.append((h.start, 1))
            if h.end < INF:
                events.append((h.end, -1))
        events.sort(key=lambda e: (e[0], e[1]))
        gaps: list[Gap] = []
        count = 0
        free_from: float | None = 0.0
        i = 0
        n = len(events)
        while i < n:
            t = events[i][0]
            while i < n and events[i][0] == t:
                count += events[i][1]
                i += 1
            if count >= self.capacity:
                if free_from is not None and t > free_from:
                    gaps.append(Gap(free_from, t, None, None))
                free_from = None
            elif free_from is None:
                free_from = t
        if free_from is not None:
            gaps.append(Gap(free_from, INF, None, None))
        return gaps


def build_timelines(
    end_effectors: tuple[EndEffector, ...], travel: Callable[[str, str | None, str], float]
) -> dict[str, Timeline]:
    """One empty timeline per end-effector; ``travel(ee, a, b)`` gives empty-travel times."""
    return {e.name: Timeline(e, functools.partial(travel, e.name)) for e in end_effectors}
