"""Arm motion planning: :func:`plan_arm`, a collision-free path in an arm's seven joints.

The straight segment first, else OMPL (RRT-Connect or RRT*) with OMPL's simplifier and greedy
shortcutting; every segment of the result is re-checked as a whole
(:meth:`~mhandling.sim.motion.validity.ArmValidity.segment_valid`). Units: radians, seconds.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Literal

import mujoco
import numpy as np
import ompl.base as ob

from mhandling.options import MotionPlanner
from mhandling.sim.motion.errors import MotionError
from mhandling.sim.motion.paths import JointPath
from mhandling.sim.motion.sampling import (
    RETRIES,
    ompl_quiet,
    real_vector_space,
    seed_ompl,
    shortcut,
    solve_path,
)
from mhandling.sim.motion.timing import time_optimal
from mhandling.sim.motion.validity import ArmValidity
from mhandling.sim.scene.builder import Scene

#: planners :func:`plan_arm` knows
Planner = Literal["rrtconnect", "rrtstar"]


#: paths the executor and the motion durations plan for one arm motion (``tries``) and how
#: they simplify them: the best of a few fully simplified paths, so that a run's motion takes
#: about what the plan's durations say whatever the motion planner's seed (fully simplified
#: paths skim obstacles: in dynamics the tracking lag makes some touch by 0.2-0.8 mm)
RUN_TRIES = 3
RUN_SIMPLIFY: Literal["reduce", "full"] = "full"
#: how the executor simplifies arm paths in dynamics (physics mode): OMPL's cheap reduction,
#: whose paths keep more distance from what they pass (the plan's durations stay those of the
#: fully simplified paths, so a physics run may take a little longer than planned)
PHYSICS_SIMPLIFY: Literal["reduce", "full"] = "reduce"
#: seed offset between the paths of one query (``tries``)
TRY_SEED_STEP = 1000

#: joint step [rad] of the quick discrete test that rules out colliding shortcuts before the
#: whole-segment test
QUICK_STEP = 0.05


def plan_arm(
    scene: Scene | mujoco.MjModel,
    data: mujoco.MjData,
    ee: str,
    q_goal: Sequence[float] | np.ndarray,
    *,
    q_start: Sequence[float] | np.ndarray | None = None,
    planner: Planner = "rrtconnect",
    timeout: float = 1.0,
    seed: int = 0,
    held_object: str | None = None,
    take_object: str | None = None,
    ignore_objects: Sequence[str] = (),
    resolution: float = 0.01,
    validity: ArmValidity | None = None,
    verify_step: float | None = None,
    simplify: Literal["reduce", "full"] = "reduce",
    tries: int = 1,
) -> JointPath:
    """A collision-free path of arm ``ee`` from ``q_start`` to ``q_goal`` (joint angles [rad]).

    The straight segment is tried first. Otherwise OMPL plans over the seven joints (a
    :class:`ompl.base.RealVectorStateSpace` bounded by the joint limits, the Python validity
    checker :meth:`ArmValidity.is_valid`, motions checked at ``resolution``) with RRT-Connect,
    or RRT* (which always spends its whole ``timeout``); OMPL's simplifier shortens the path,
    and a greedy shortcutting pass removes the waypoints a straight segment can skip. Every
    segment of the result is checked as a whole (:meth:`ArmValidity.segment_valid`): OMPL's
    motion check only samples configurations, and a path can cross a thin obstacle (a table
    top, a tray's rim, a finger's pad) between two samples. Such a path is planned again once,
    with the resolution divided by 4 (and again ``timeout``); when that path crosses an
    obstacle too, or none is found, the query fails.

    Args:
        scene: The scene (or its model).
        data: Where everything else stands; also the start when ``q_start`` is ``None``.
        ee: The arm's end-effector name.
        q_goal: Goal joint angles [rad], 7 values.
        q_start: Start joint angles [rad]; the arm's angles in ``data`` when ``None``.
        planner: ``"rrtconnect"`` or ``"rrtstar"``.
        timeout: Time given to the OMPL planner [s] (simplification and checks come on top,
            usually a few milliseconds).
        seed: Seed of OMPL's random numbers (the same query gives the same path with
            RRT-Connect; RRT*'s result depends on how many iterations its time allows).
        held_object: An object the gripper holds (see :class:`ArmValidity`).
        take_object: The object the arm goes to grasp: no obstacle to its gripper, an
            obstacle to its links (see :class:`ArmValidity`).
        ignore_objects: Objects that are no obstacle to any geom of the arm.
        resolution: OMPL's state validity checking resolution, as a fraction of the joint
            space's largest extent (0.01: about 0.14 rad for the LWR's limits).
        validity: A checker built before (for many queries in the same situation); it must be
            for ``ee``; ``held_object``, ``take_object`` and ``ignore_objects`` are then not
            used.
        verify_step: ``None`` to check the returned segments by conservative advancement, or
            a joint step [rad] to check configurations along them every ``verify_step``.
        simplify: OMPL's simplification: ``"reduce"`` (``PathSimplifier.reduceVertices`` and
            ``collapseCloseVertices``, cheap; the greedy pass does the rest) or ``"full"``
            (``SimpleSetup.simplifySolution``: shorter paths, about ten times the checks).
        tries: With RRT-Connect, plan this many paths (seeds ``seed``, ``seed +``
            :data:`TRY_SEED_STEP`, ...) and keep the fastest one (its time-optimal duration
            within the limits): one sampled path's length varies a lot with its seed, and the
            best of a few varies much less (see :data:`RUN_TRIES`).

    Returns:
        The path; its first row is ``q_start``, its last ``q_goal``.

    Raises:
        MotionError: Start or goal outside the limits or in collision (with the contacts), an
            unknown planner, or no path within ``timeout``.
    """
    started = time.perf_counter()
    if planner not in tuple(MotionPlanner):
        raise MotionError(ee, f"unknown planner {planner!r} (known: {', '.join(MotionPlanner)})")
    if validity is None:
        validity = ArmValidity(
            scene,
            data,
            ee,
            held_object=held_object,
            take_object=take_object,
            ignore_objects=ignore_objects,
        )
    elif validity.ee != ee:
        raise MotionError(ee, f"the validity checker given is for {validity.ee}")
    calls0 = validity.calls
    n = len(validity.joints)
    start = validity.q0.copy() if q_start is None else np.array(q_start, dtype=float)
    goal = np.array(q_goal, dtype=float)
    for what, q in (("start", start), ("goal", goal)):
        if q.shape != (n,):
            raise MotionError(ee, f"the {what} has shape {q.shape}, expected ({n},)")
        _require_in_limits(ee, what, q, validity)
        if not validity.is_valid(q):
            raise MotionError(ee, f"the {what} configuration is in collision", validity.contacts(q))

    def finish(points: Sequence[np.ndarray], how: str) -> JointPath:
        return JointPath(
            validity.joints,
            np.array(points),
            how,
            time.perf_counter() - started,
            validity.calls - calls0,
        )

    def segment_ok(a: np.ndarray, b: np.ndarray) -> bool:
        return validity.segment_valid(a, b, verify_step)

    def quick_ok(a: np.ndarray, b: np.ndarray) -> bool:  # rules out most colliding segments
        return validity.segment_valid(a, b, QUICK_STEP)

    if quick_ok(start, goal) and segment_ok(start, goal):
        return finish([start, goal], "direct")

    found: list[Sequence[np.ndarray]] = []
    failure: MotionError | None = None
    for k in range(max(1, tries if planner == "rrtconnect" else 1)):
        try:
            found.append(
                _sampled(
                    ee, validity, start, goal, planner, timeout, seed + TRY_SEED_STEP * k,
                    resolution, simplify, segment_ok, quick_ok,
                )
            )  # fmt: skip
        except MotionError as e:
            failure = failure or e
    if not found:
        assert failure is not None
        raise failure
    if len(found) == 1:
        return finish(found[0], planner)

    def duration(points: Sequence[np.ndarray]) -> float:
        return time_optimal(JointPath(validity.joints, np.array(points))).duration

    return finish(min(found, key=duration), planner)


def _sampled(
    ee: str,
    validity: ArmValidity,
    start: np.ndarray,
    goal: np.ndarray,
    planner: Planner,
    timeout: float,
    seed: int,
    resolution: float,
    simplify: Literal["reduce", "full"],
    segment_ok: Callable[[np.ndarray, np.ndarray], bool],
    quick_ok: Callable[[np.ndarray, np.ndarray], bool],
) -> list[np.ndarray]:
    """One path of OMPL's ``planner`` seeded ``seed``, simplified and shortcut, its segments
    checked as a whole (see :func:`plan_arm`): its waypoints."""
    calls0 = validity.calls
    n = len(validity.joints)
    space = real_vector_space(validity.lower, validity.upper)
    is_valid = validity.is_valid

    def valid(state: ob.State) -> bool:
        return is_valid([state[i] for i in range(n)])

    for attempt in range(RETRIES + 1):
        with ompl_quiet():
            seed_ompl(seed + attempt)
            s, g = space.allocState(), space.allocState()
            for i in range(n):
                s[i] = float(start[i])
                g[i] = float(goal[i])
            path = solve_path(
                space,
                valid,
                s,
                g,
                planner=planner,
                timeout=timeout,
                resolution=resolution / 4**attempt,
                simplify=simplify,
            )
        if path is None:
            why = f"no path found within {timeout:g} s ({planner}"
            if attempt:
                why += ", after a path that crossed obstacles between OMPL's checks"
            raise MotionError(ee, f"{why}, {validity.calls - calls0} checks)")
        points = [
            np.array([path.getState(k)[i] for i in range(n)]) for k in range(path.getStateCount())
        ]
        points[0], points[-1] = start, goal
        kept = shortcut(points, segment_ok, quick_ok)
        if kept is not None:
            return kept
    raise MotionError(
        ee,
        f"every path found crossed obstacles between OMPL's checks ({planner}, "
        f"{RETRIES + 1} attempts, the last at resolution {resolution / 4**RETRIES:g})",
    )


def _require_in_limits(ee: str, what: str, q: np.ndarray, validity: ArmValidity) -> None:
    if validity.in_limits(q):
        return
    bad = [
        f"{j} = {v:.3f} rad not in [{lo:.3f}, {hi:.3f}]"
        for j, v, lo, hi in zip(validity.joints, q, validity.lower, validity.upper, strict=True)
        if not lo - 1e-9 <= v <= hi + 1e-9
    ]
    raise MotionError(ee, f"the {what} is outside the joint limits", bad)
