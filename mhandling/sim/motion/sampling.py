"""The OMPL plumbing shared by the arm and base planners.

Quiet logging, seeding OMPL's generator for every query (so that results repeat), a bounded
real vector space, one planning call with OMPL's simplifier (:func:`solve_path`), greedy
shortcutting of a path, and the coarse-to-fine order in which a segment's samples are checked.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager

import numpy as np
import ompl.base as ob
import ompl.geometric as og
import ompl.util as ou

#: how many times a path that fails the fine re-check is planned again (resolution / 4 each)
RETRIES = 1


def bisection_order(n: int) -> list[int]:
    """``0 .. n`` ordered ends first, then midpoints coarse to fine (a collision in the middle
    of a segment is found early)."""
    order = [n, 0]
    seen = {0, n}
    queue = [(0, n)]
    while queue:
        nxt = []
        for lo, hi in queue:
            if hi - lo < 2:
                continue
            mid = (lo + hi) // 2
            if mid not in seen:
                seen.add(mid)
                order.append(mid)
            nxt += [(lo, mid), (mid, hi)]
        queue = nxt
    return order


@contextmanager
def ompl_quiet() -> Iterator[None]:
    """OMPL at warning level (no information lines) for the duration."""
    previous = ou.getLogLevel()
    if previous.value < ou.LogLevel.LOG_WARN.value:
        ou.setLogLevel(ou.LogLevel.LOG_WARN)
    try:
        yield
    finally:
        ou.setLogLevel(previous)


def seed_ompl(seed: int) -> None:
    """Seed OMPL's generator of random seeds: the samplers and simplifiers made afterwards
    draw the same numbers. OMPL logs an error when numbers were drawn before (they were, by
    an earlier query: harmless here, as every query makes its own), and refuses 0."""
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    try:
        ou.RNG.setSeed(int(seed) % (2**31 - 1) + 1)
    finally:
        ou.setLogLevel(level)


def real_vector_space(lower: np.ndarray, upper: np.ndarray) -> ob.RealVectorStateSpace:
    space = ob.RealVectorStateSpace(len(lower))
    bounds = ob.RealVectorBounds(len(lower))
    for i, (lo, hi) in enumerate(zip(lower, upper, strict=True)):
        bounds.setLow(i, float(lo))
        bounds.setHigh(i, float(hi))
    space.setBounds(bounds)
    return space


def solve_path(
    space: ob.StateSpace,
    valid: Callable[[ob.State], bool],
    start: ob.State,
    goal: ob.State,
    *,
    planner: str,
    timeout: float,
    resolution: float,
    simplify: str,
) -> og.PathGeometric | None:
    """Plan with OMPL and simplify with OMPL's simplifier; the path, or ``None`` without an
    exact solution. ``simplify``: ``"reduce"`` (``PathSimplifier.reduceVertices`` and
    ``collapseCloseVertices``: cheap) or ``"full"`` (``SimpleSetup.simplifySolution``: also
    shortcuts and B-spline smoothing until nothing improves)."""
    ss = og.SimpleSetup(space)
    ss.setStateValidityChecker(valid)
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(resolution)
    ss.setStartAndGoalStates(start, goal)
    ss.setPlanner(og.RRTstar(si) if planner == "rrtstar" else og.RRTConnect(si))
    status = ss.solve(timeout)
    if status.getStatus() != ob.PlannerStatus.EXACT_SOLUTION:
        return None
    if simplify == "full":
        ss.simplifySolution()
        return ss.getSolutionPath()
    path = ss.getSolutionPath()
    simplifier = og.PathSimplifier(si)
    simplifier.reduceVertices(path)
    simplifier.collapseCloseVertices(path)
    return path


def shortcut(
    points: list[np.ndarray],
    segment_ok: Callable[[np.ndarray, np.ndarray], bool],
    quick_ok: Callable[[np.ndarray, np.ndarray], bool] | None = None,
) -> list[np.ndarray] | None:
    """Greedy shortcutting: from each kept waypoint, jump to the farthest later one that is
    reachable by a free straight segment (``quick_ok``, a cheap test that may accept a
    colliding segment, rules out most candidates before ``segment_ok`` decides). ``None`` when
    two consecutive waypoints are not joined by a free segment."""
    out = [points[0]]
    i = 0
    last = len(points) - 1
    while i < last:
        j = last
        while j > i + 1 and not (
            (quick_ok is None or quick_ok(points[i], points[j]))
            and segment_ok(points[i], points[j])
        ):
            j -= 1
        if j == i + 1 and not segment_ok(points[i], points[j]):
            return None
        out.append(points[j])
        i = j
    return out
