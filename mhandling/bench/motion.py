"""The arm motion benchmark: planning times of :func:`~mhandling.sim.motion.arm.plan_arm` and the
cost of a validity check, for every arm of the bundled scenes, as rich tables.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
import ompl.base as ob
from rich import box
from rich.console import Console
from rich.table import Table

from mhandling.sim.motion.arm import QUICK_STEP, plan_arm
from mhandling.sim.motion.errors import MotionError
from mhandling.sim.motion.sampling import ompl_quiet, real_vector_space
from mhandling.sim.motion.validity import ArmValidity
from mhandling.sim.scene import names
from mhandling.sim.scene.builder import Scene

#: target of the benchmark: median RRT-Connect planning time [ms]
TARGET_PLAN_MS = 20.0


@dataclass(frozen=True)
class MotionBench:
    """Planning figures of one arm of one scene (wall-clock, one core).

    Attributes:
        scene: Scene name.
        ee: The arm.
        queries: Queries tried (:func:`arm_queries`); ``solved`` of them found a path,
            ``direct`` by the straight segment.
        median_ms, p90_ms, max_ms: :func:`plan_arm` time of the solved queries [ms].
        blocked: Queries among them whose straight segment collides, so that RRT-Connect
            plans; ``blocked_solved`` of them found a path.
        blocked_median_ms, blocked_p90_ms: Planning time of the solved blocked queries [ms].
        waypoints: Mean number of waypoints of the paths found.
        checks: Mean configurations checked per solved query.
        bare_us: One ``mj_kinematics`` + ``mj_collision`` on the filtered copy [µs] (median).
        check_us: One :meth:`ArmValidity.is_valid` from Python [µs] (median).
        ompl_us: One check through OMPL (``SpaceInformation.isValid`` calling back into
            Python) [µs] (median).
        per_check_us: Planning time of the blocked queries divided by their checks [µs]: the
            check with the planner's, the simplifier's and the segment test's own work.
    """

    scene: str
    ee: str
    queries: int
    solved: int
    direct: int
    median_ms: float
    p90_ms: float
    max_ms: float
    blocked: int
    blocked_solved: int
    blocked_median_ms: float
    blocked_p90_ms: float
    waypoints: float
    checks: float
    bare_us: float
    check_us: float
    ompl_us: float
    per_check_us: float


def bundled_scenes() -> dict[str, Scene]:
    """Every bundled scenario's scene, by name."""
    from mhandling.io.resources import bundled_scenarios
    from mhandling.io.scenario import load_scenario
    from mhandling.sim.scene.builder import build_scene

    return {n: build_scene(load_scenario(p)) for n, p in bundled_scenarios().items()}


def arm_queries(
    scene: Scene,
    ee: str,
    validity: ArmValidity,
    *,
    count: int,
    blocked: int = 0,
    seed: int = 0,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """(start, goal) pairs for arm ``ee``: the home pose to each inverse-kinematics solution
    at the centres of the workspaces it reaches (:func:`~mhandling.sim.kinematics.reachability.
    check_workspaces`) and back, pairs of those solutions, then random collision-free
    configurations, ``count`` in all; then ``blocked`` pairs of random collision-free
    configurations whose straight segment collides."""
    from mhandling.sim.kinematics.reachability import check_workspaces

    home = validity.q0
    solutions = []
    for check in check_workspaces(scene):
        if check.ee == ee and check.ok and check.q is not None:
            q = np.asarray(check.q)[validity._index]
            if validity.in_limits(q) and validity.is_valid(q):
                solutions.append(np.array(q, dtype=float))
    pairs: list[tuple[np.ndarray, np.ndarray]] = []
    for q in solutions:
        pairs += [(home, q), (q, home)]
    pairs += [(a, b) for i, a in enumerate(solutions) for b in solutions[i + 1 :]]
    pairs = pairs[:count]
    rng = np.random.default_rng(seed)
    wanted = count + blocked
    tries = 0
    while len(pairs) < wanted and tries < 50 * wanted:
        tries += 1
        a, b = validity.random_valid(rng), validity.random_valid(rng)
        if a is None or b is None:
            break
        if len(pairs) < count or not validity.segment_valid(a, b, QUICK_STEP):
            pairs.append((a, b))
    return pairs


def _median_us(call: Callable[[], object], n: int) -> float:
    times = np.empty(n)
    clock = time.perf_counter_ns
    for i in range(n):
        t0 = clock()
        call()
        times[i] = clock() - t0
    return float(np.median(times)) / 1e3


def check_costs(
    validity: ArmValidity, *, n: int = 2000, seed: int = 0
) -> tuple[float, float, float]:
    """Median cost [µs] of one check: bare MuJoCo on the filtered copy, :meth:`is_valid`, and
    through OMPL's ``SpaceInformation.isValid``; random configurations within the limits."""
    rng = np.random.default_rng(seed)
    qs = [rng.uniform(validity.lower, validity.upper) for _ in range(n)]
    model, data, index = validity.model, validity.data, validity._index
    it = iter(qs * 3)

    def bare() -> None:
        data.qpos[index] = next(it)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)

    bare_us = _median_us(bare, n)
    check_us = _median_us(lambda: validity.is_valid(next(it)), n)
    space = real_vector_space(validity.lower, validity.upper)
    nj = len(validity.joints)
    with ompl_quiet():
        # (SimpleSetup.setup() without start and goal crashes: a bare SpaceInformation)
        si = ob.SpaceInformation(space)
        si.setStateValidityChecker(lambda st: validity.is_valid([st[i] for i in range(nj)]))
        si.setup()
        states = []
        for q in qs:
            st = space.allocState()
            for i in range(nj):
                st[i] = float(q[i])
            states.append(st)
        sit = iter(states)
        ompl_us = _median_us(lambda: si.isValid(next(sit)), n)
    return bare_us, check_us, ompl_us


def _stats(times: Sequence[float]) -> tuple[float, float, float]:
    if not times:
        return math.nan, math.nan, math.nan
    t = np.asarray(times)
    return float(np.median(t)), float(np.percentile(t, 90)), float(t.max())


def bench_motion(
    scenes: Mapping[str, Scene] | None = None,
    *,
    queries: int = 20,
    blocked: int = 10,
    seed: int = 0,
    timeout: float = 1.0,
    checks: int = 2000,
    console: Console | None = None,
) -> list[MotionBench]:
    """RRT-Connect planning times and validity-check costs for every arm of the scenes.

    Objects are not obstacles in these queries (they are where arms go to grasp them). The
    figures are printed as two rich tables (:func:`motion_table`, :func:`check_cost_table`);
    the target (reported, not enforced) is a median under :data:`TARGET_PLAN_MS`.

    Args:
        scenes: Scene name -> scene; every bundled scenario when ``None``.
        queries: Workspace and random queries per arm (:func:`arm_queries`).
        blocked: More random queries per arm whose straight segment collides.
        seed: Seed of the random configurations and of the planner.
        timeout: Planner budget per query [s].
        checks: Configurations timed for the check costs.
        console: Where the tables go; standard output when ``None``.
    """
    scenes = bundled_scenes() if scenes is None else scenes
    rows = []
    for name, scene in scenes.items():
        data = scene.data_at_home()
        for ee, info in scene.end_effectors.items():
            if info.model not in names.ARM_MODELS:
                continue
            validity = ArmValidity(scene, data, ee, ignore_objects=tuple(scene.objects))
            pairs = arm_queries(scene, ee, validity, count=queries, blocked=blocked, seed=seed)
            times, hard_times = [], []
            n_hard, direct, hard_time, hard_checks = 0, 0, 0.0, 0
            wps, nchecks = [], []
            for k, (a, b) in enumerate(pairs):
                is_hard = not validity.segment_valid(a, b)
                n_hard += is_hard
                try:
                    path = plan_arm(
                        scene, data, ee, b, q_start=a, timeout=timeout, seed=seed + k,
                        validity=validity,
                    )  # fmt: skip
                except MotionError:
                    continue
                times.append(path.planning_time * 1e3)
                wps.append(len(path.waypoints))
                nchecks.append(path.validity_checks)
                direct += path.planner == "direct"
                if is_hard:
                    hard_times.append(path.planning_time * 1e3)
                    hard_time += path.planning_time
                    hard_checks += path.validity_checks
            bare_us, check_us, ompl_us = check_costs(validity, n=checks, seed=seed)
            median, p90, worst = _stats(times)
            hard_median, hard_p90, _ = _stats(hard_times)
            rows.append(
                MotionBench(
                    name,
                    ee,
                    len(pairs),
                    len(times),
                    direct,
                    median,
                    p90,
                    worst,
                    n_hard,
                    len(hard_times),
                    hard_median,
                    hard_p90,
                    float(np.mean(wps)) if wps else math.nan,
                    float(np.mean(nchecks)) if nchecks else math.nan,
                    bare_us,
                    check_us,
                    ompl_us,
                    hard_time * 1e6 / hard_checks if hard_checks else math.nan,
                )
            )
    console = console if console is not None else Console()
    console.print(motion_table(rows))
    console.print(check_cost_table(rows))
    return rows


def _table(title: str, caption: str) -> Table:
    table = Table(
        title=title, box=box.SIMPLE_HEAD, pad_edge=False, collapse_padding=True, caption=caption
    )
    table.add_column("scene", overflow="fold", max_width=14)
    table.add_column("arm", overflow="fold", max_width=9)
    return table


def motion_table(rows: Sequence[MotionBench]) -> Table:
    """Planning figures of :func:`bench_motion` as a rich table (fits 80 columns); medians
    above :data:`TARGET_PLAN_MS` in red."""
    table = _table(
        "arm motion planning (plan_arm, RRT-Connect)",
        "times per solved query; blocked: solved/queries whose straight segment collides "
        f"(RRT-Connect plans); target: median < {TARGET_PLAN_MS:.0f} ms",
    )
    for title in (
        "solved",
        "median\n\\[ms]",
        "p90\n\\[ms]",
        "blocked",
        "median\n\\[ms]",
        "p90\n\\[ms]",
        "max\n\\[ms]",
    ):
        table.add_column(title, justify="right", no_wrap=True)

    def ms(x: float, target: bool = False) -> str:
        text = f"{x:.1f}" if x < 100 else f"{x:.0f}"
        return f"[red]{text}[/red]" if target and x > TARGET_PLAN_MS else text

    for r in rows:
        table.add_row(
            r.scene,
            r.ee,
            f"{r.solved}/{r.queries}",
            ms(r.median_ms, True),
            ms(r.p90_ms),
            f"{r.blocked_solved}/{r.blocked}",
            ms(r.blocked_median_ms, True),
            ms(r.blocked_p90_ms),
            ms(r.max_ms),
        )
    return table


def check_cost_table(rows: Sequence[MotionBench]) -> Table:
    """Validity-check figures of :func:`bench_motion` as a rich table (fits 80 columns)."""
    table = _table(
        "arm validity checks (medians, random configurations)",
        "bare: mj_kinematics + mj_collision on the filtered copy; is_valid: from Python; "
        "OMPL: through SpaceInformation.isValid; in plan: time of the blocked queries per "
        "configuration checked; checks: per query; direct: queries solved by the straight "
        "segment",
    )
    for title in (
        "bare\n\\[µs]",
        "is_valid\n\\[µs]",
        "OMPL\n\\[µs]",
        "in plan\n\\[µs]",
        "checks",
        "direct",
        "way-\npoints",
    ):
        table.add_column(title, justify="right", no_wrap=True)
    for r in rows:
        table.add_row(
            r.scene,
            r.ee,
            f"{r.bare_us:.1f}",
            f"{r.check_us:.1f}",
            f"{r.ompl_us:.1f}",
            f"{r.per_check_us:.1f}",
            f"{r.checks:.0f}",
            str(r.direct),
            f"{r.waypoints:.1f}",
        )
    return table
