"""Plan and execute a scenario in one go: :func:`run_scenario` and the ``mhandling run`` command.

:func:`plan_with_kinematics` plans with the kinematic check (a :class:`KinematicPlan`).
:func:`run_scenario` executes that plan with an
:class:`~mhandling.sim.execution.executor.Executor` in the kinematic or the physics world
(``mode``), optionally records a video, and returns the run report (format
:data:`RUN_FORMAT`). :func:`run_command` is the command. Times in seconds, lengths in metres.
See docs/execution.md and docs/formats.md#run-report-mhandling-run1.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from mhandling.errors import MhandlingError, PlanningError
from mhandling.options import RUN_MODES, Dispatch, Durations, Mode

if TYPE_CHECKING:
    from mhandling.io.scenario import Scenario
    from mhandling.planning.domain import Arc, Domain
    from mhandling.planning.planner import PlanStats
    from mhandling.plans.plan import Plan, Step
    from mhandling.sim.execution.failures import FailureRule
    from mhandling.sim.execution.report import ExecutedAction, Interval, RunReport
    from mhandling.sim.grasp.checker import KinematicChecker
    from mhandling.sim.scene.builder import Scene

#: format tag of the run report
RUN_FORMAT = "mhandling-run/1"
#: control step of the execution [s] (the physics mode steps MuJoCo in substeps of the model's
#: timestep within it)
DT = 0.02


@dataclass(frozen=True)
class KinematicPlan:
    """A plan made with the kinematic check, and what made it.

    Attributes:
        plan: The plan.
        scene: The scene it was checked in.
        domain: The planning domain of the scenario.
        checker: The kinematic checker (its conversions and rejections).
        removed: Per object of the queue, the arcs the checker rejected and the planner
            removed, in order.
        durations: Where the domain's durations come from (:class:`~mhandling.options.Durations`).
    """

    plan: Plan
    scene: Scene
    domain: Domain
    checker: KinematicChecker
    removed: dict[str, list[Arc]]
    durations: str = "nominal"

    def __iter__(self) -> Iterator[Any]:
        """``plan, scene, removed = plan_with_kinematics(...)``, the tuple of release 0.1
        (deprecated: use the attributes; removed in 0.3)."""
        warnings.warn(
            "unpacking the result of plan_with_kinematics is deprecated; "
            "use its attributes .plan, .scene and .removed",
            DeprecationWarning,
            stacklevel=2,
        )
        return iter((self.plan, self.scene, self.removed))


def plan_with_kinematics(
    scenario: Scenario,
    planner: str = "sipp",
    *,
    scene: Scene | None = None,
    checker: KinematicChecker | None = None,
    stats: PlanStats | None = None,
    domain: Domain | None = None,
    durations: str = "nominal",
) -> KinematicPlan:
    """Plan a scenario's queue (FIFO, through :func:`~mhandling.planning.solve.solve`) with
    backtracking on kinematically impossible arcs.

    Args:
        scenario: The scenario.
        planner: ``"sipp"`` or ``"paper"``.
        scene: Its scene, if already built.
        checker: A checker of that scene, to read its records afterwards.
        stats: Filled with the planner's statistics.
        domain: Its domain (:func:`~mhandling.io.inputs.domain_of`), if already compiled
            (with nominal durations).
        durations: ``"nominal"`` (the scenario's) or ``"motion"`` (the timed motions of
            :mod:`mhandling.sim.durations`, computed once per scene and cached); the plan's
            :attr:`KinematicPlan.domain` has them.
    """
    check_durations(durations)
    from mhandling.io.inputs import domain_of
    from mhandling.planning.planner import PlanStats
    from mhandling.planning.solve import solve
    from mhandling.sim.grasp.checker import make_checker
    from mhandling.sim.scene.builder import build_scene

    scene = scene if scene is not None else build_scene(scenario)
    checker = checker if checker is not None else make_checker(scene)
    stats = stats if stats is not None else PlanStats()
    domain = domain if domain is not None else domain_of(scenario)
    if durations == Durations.MOTION:
        from mhandling.sim.durations import motion_domain

        domain = motion_domain(scene, domain, checker=checker)
    plan = solve(domain, planner, checker=checker, stats=stats, annotate=False)
    removed = {o.name: list(stats.removed_arcs.get(o.name, [])) for o in domain.objects}
    return KinematicPlan(plan, scene, domain, checker, removed, Durations(durations))


class UndeliverableError(PlanningError):
    """Objects that no kinematically feasible path takes to their goal: a run would leave
    them where they are, so none is started."""

    def __init__(self, source: str, plan: Plan, rejections: list[Any]) -> None:
        parts = []
        for op in plan.skipped:
            rejected = [r for r in rejections if r.obj == op.name]
            why = "; ".join(
                f"{r.arc[0]} -> {r.arc[1]}: {r.conversion.reason}" for r in rejected[:3]
            )
            more = f" (and {len(rejected) - 3} more)" if len(rejected) > 3 else ""
            parts.append(
                f"object {op.name!r} cannot be delivered: {op.reason}"
                + (f"; rejected arcs: {why}{more}" if rejected else "")
            )
        super().__init__(f"{source}: " + " | ".join(parts))


class RunModeError(MhandlingError):
    """An execution mode that cannot be run."""


def check_mode(mode: str) -> None:
    """Raise :class:`RunModeError` unless ``mode`` can be run."""
    Mode.parse(mode, RunModeError, among=RUN_MODES)


def check_dispatch(dispatch: str) -> None:
    """Raise :class:`RunModeError` unless ``dispatch`` is a way of starting commands."""
    Dispatch.parse(dispatch, RunModeError)


def check_durations(durations: str) -> None:
    """Raise :class:`RunModeError` unless ``durations`` names where durations come from."""
    Durations.parse(durations, RunModeError)


def run_scenario(
    scenario: Scenario,
    *,
    mode: str = "kinematic",
    video: str | Path | None = None,
    progress: Callable[[float, str], None] | None = None,
    fps: float | None = None,
    width: int | None = None,
    height: int | None = None,
    seed: int = 0,
    failures: tuple[FailureRule, ...] = (),
    dispatch: str = "timeline",
    durations: str = "motion",
    gantt: str | Path | None = None,
) -> dict[str, Any]:
    """Plan ``scenario`` with the kinematic check, execute it and return the run report.

    Args:
        scenario: The scenario.
        mode: ``"kinematic"`` or ``"physics"``.
        video: Where to write an MP4 of the run, or None.
        progress: Called as ``progress(t, text)`` by the executor (an action starts or is
            skipped, a robot gives way, a collision).
        fps, width, height: Video settings (default those of :mod:`mhandling.sim.video`).
        seed: Seed of the motion planners and of the injected failures.
        failures: Failures to inject (each triggers replanning).
        dispatch: How actions start: ``"timeline"`` (once their plan predecessors are
            done), ``"commands"`` (the paper's rule) or ``"dependencies"`` (see
            :mod:`~mhandling.sim.execution.dispatch`).
        durations: The arcs' durations of the plan: ``"motion"`` (default) or ``"nominal"``
            (see :func:`plan_with_kinematics`).
        gantt: Where to write a PNG of the plan above the executed timeline
            (:func:`~mhandling.plans.gantt.run_gantt_chart`), or None.

    Returns:
        The run report as a JSON-ready dict of format :data:`RUN_FORMAT` (its fields are in
        docs/formats.md#run-report-mhandling-run1); ``json.dumps`` takes it as it is. Both
        modes report the same fields and check delivery with the same tolerances; ``mode``
        names the one run. ``physics`` holds the figures of
        :meth:`~mhandling.sim.worlds.physics.PhysicsWorld.summary` in the physics mode, null
        in the kinematic mode.

    Raises:
        RunModeError: ``mode`` is not one of :data:`~mhandling.options.RUN_MODES`.
        FailureRuleError: A failure rule that can never fire in the scenario.
        OutputError: A plan that its JSON cannot hold (times beyond the microsecond).
    """
    check_mode(mode)
    check_dispatch(dispatch)
    check_durations(durations)
    from mhandling.io.inputs import domain_of
    from mhandling.plans.validate import checked_json
    from mhandling.sim.execution.failures import check_rules

    domain = domain_of(scenario)
    check_rules(failures, domain)
    from mhandling.sim.render import ensure_gl

    ensure_gl()
    planned = plan_with_kinematics(scenario, domain=domain, durations=durations)
    removed = planned.removed
    checked_json(
        planned.plan,
        planned.domain,
        scenario.source,
        {o: [a.key for a in r] for o, r in removed.items()},
    )
    return execute_plan(
        scenario,
        planned,
        mode,
        video=video,
        progress=progress,
        fps=fps,
        width=width,
        height=height,
        seed=seed,
        failures=failures,
        dispatch=dispatch,
        gantt=gantt,
    )


def execute_plan(
    scenario: Scenario,
    planned: KinematicPlan,
    mode: str = "kinematic",
    *,
    video: str | Path | None = None,
    progress: Callable[[float, str], None] | None = None,
    fps: float | None = None,
    width: int | None = None,
    height: int | None = None,
    seed: int = 0,
    failures: tuple[FailureRule, ...] = (),
    dispatch: str = "timeline",
    gantt: str | Path | None = None,
) -> dict[str, Any]:
    """The second half of :func:`run_scenario`, from the output of
    :func:`plan_with_kinematics`: execute the plan and return the run report (the arguments
    as there). The executor is given the domain and the checker of planning, and converts
    steps through the checker's cache."""
    from mhandling.sim import video as video_mod
    from mhandling.sim.execution.executor import Executor
    from mhandling.sim.worlds.physics import PhysicsWorld

    plan, scene, removed = planned.plan, planned.scene, planned.removed
    events: list[tuple[float, str]] = []

    def on_progress(t: float, text: str) -> None:
        events.append((t, text))
        if progress is not None:
            progress(t, text)

    world = PhysicsWorld(scene) if mode == "physics" else None

    def execute(on_step: Callable[[float, Any], None] | None) -> RunReport:
        ex = Executor(
            scene,
            dt=DT,
            seed=seed,
            world=world,
            failures=failures,
            progress=on_progress,
            on_step=on_step,
            dispatch=dispatch,
            domain=planned.domain,
            checker=planned.checker,
        )
        return ex.execute(plan)

    if video is None:
        report = execute(None)
    else:
        with video_mod.VideoRecorder(
            scene.model,
            video,
            fps=fps or video_mod.FPS,
            width=width or video_mod.WIDTH,
            height=height or video_mod.HEIGHT,
        ) as rec:
            report = execute(rec)
    if gantt is not None:
        write_gantt(planned, report, gantt)
    out: dict[str, Any] = {
        "format": RUN_FORMAT,
        "scenario": scenario.name,
        "mode": mode,
        "dispatch": dispatch,
        "durations": str(planned.durations),
        "planned_makespan": _num(plan.makespan),
        "executed_makespan": _num(report.executed_makespan),
        "delivered": list(report.delivered),
        "undelivered": list(report.undelivered),
        "skipped": [o.name for o in plan.skipped],
        "objects": {
            name: {
                "delivered": r.delivered,
                "pose": {"position": list(r.pose.position), "quaternion": list(r.pose.quaternion)},
                "position_error": _num(r.position_error),
                "orientation_error": _num(r.orientation_error),
                "delivered_at": None if r.delivered_at is None else _num(r.delivered_at),
                "failure": r.failure,
                "steps": _arc_rows(plan.object(name).steps, report.arcs.get(name, ())),
            }
            for name, r in report.objects.items()
        },
        "timeline": {
            "end_effectors": {
                ee: {
                    "planned": _intervals(report.planned_occupation.get(ee, ())),
                    "executed": _intervals(report.executed_occupation.get(ee, ())),
                }
                for ee in report.planned_occupation
            },
            "actions": [_action(x) for x in report.actions],
            "parking": [
                {
                    "ee": m.ee,
                    "for": m.for_ee,
                    "start": _num(m.start),
                    "end": _num(m.end),
                    "from": [_num(v) for v in m.start_pose],
                    "to": [_num(v) for v in m.pose],
                    "staging": m.staging,
                }
                for m in report.parking
            ],
            "events": [{"t": _num(t), "text": text} for t, text in events],
        },
        "replans": [
            {
                "t": _num(r.t),
                "kind": r.kind,
                "object": r.object,
                "cause": r.cause,
                "ok": r.ok,
                "objects": list(r.objects),
                "makespan": _num(r.makespan),
                "failure_kind": r.failure_kind,
            }
            for r in report.replans
        ],
        "motion_failures": [
            {
                "t": _num(f.t),
                "ee": f.ee,
                "object": f.object,
                "arc": f.arc,
                "kind": f.kind,
                "attempts": f.attempts,
                "causes": list(f.causes),
            }
            for f in report.failures
        ],
        "failures": [str(f) for f in failures],
        "collisions": list(report.collisions),
        "removed_arcs": {o: [str(a) for a in arcs] for o, arcs in removed.items() if arcs},
        "steps": report.steps,
        "dt": DT,
        "video": None if video is None else str(video),
        "gantt": None if gantt is None else str(gantt),
        "physics": None if world is None else {k: _num(v) for k, v in world.summary().items()},
        "plan": plan.to_json(),
    }
    return out


def write_gantt(planned: KinematicPlan, report: RunReport, path: str | Path) -> None:
    """Write the plan above the executed timeline of a run to ``path`` (PNG): per object,
    its executed arcs (:attr:`~mhandling.sim.execution.report.RunReport.arcs`) as a plan.

    Raises:
        PlanningError: ``path`` cannot be written.
    """
    from dataclasses import replace

    from mhandling.plans.gantt import run_gantt_chart
    from mhandling.plans.plan import ObjectPlan, Status

    plan = planned.plan
    runs = tuple(
        ObjectPlan(op.name, Status.PLANNED, report.arcs.get(op.name, ())) for op in plan.planned
    )
    executed = replace(plan, objects=runs, commands=())
    try:
        run_gantt_chart(
            plan, executed, planned.domain, path, executed_makespan=report.executed_makespan
        )
    except OSError as exc:
        raise PlanningError(f"{path}: cannot write ({exc.strerror})") from None


def _num(v: float) -> float | None:
    """A JSON number (to the microsecond), null for a non-finite one."""
    return round(float(v), 6) if math.isfinite(v) else None


def _intervals(holds: tuple[Interval, ...]) -> list[dict[str, Any]]:
    return [{"object": o, "start": _num(s), "end": _num(e)} for o, s, e in holds]


def _arc_rows(planned: Sequence[Step], executed: Sequence[Step]) -> list[dict[str, Any]]:
    """Per arc of an object, its planned and executed ``start``, ``end`` and ``duration``
    [s]: the planned steps in order, each with the first executed arc of the same states not
    matched yet (null when none), then the executed arcs that no planned step matches (of
    replans; planned null)."""

    def times(s: Step | None, kind: str) -> dict[str, float | None]:
        if s is None:
            return {f"{kind}_start": None, f"{kind}_end": None, f"{kind}_duration": None}
        return {
            f"{kind}_start": _num(s.start),
            f"{kind}_end": _num(s.end),
            f"{kind}_duration": _num(s.end - s.start),
        }

    def row(s: Step, plan: Step | None, done: Step | None) -> dict[str, Any]:
        out: dict[str, Any] = {"from": s.source.to_json(), "to": s.target.to_json()}
        return out | times(plan, "planned") | times(done, "executed")

    left = list(executed)
    rows = []
    for p in planned:
        done = next((e for e in left if e.key == p.key), None)
        if done is not None:
            left.remove(done)
        rows.append(row(p, p, done))
    return rows + [row(e, None, e) for e in left]


def _action(x: ExecutedAction) -> dict[str, Any]:
    row = x.action.to_json()
    row["planned_start"], row["planned_end"] = row.pop("start"), row.pop("end")
    row.update(executed_start=_num(x.start), executed_end=_num(x.end), skipped=x.skipped)
    return row


# --------------------------------------------------------------------------- command line


@dataclass(frozen=True)
class RunInput:
    """What ``mhandling run`` runs, checked before anything long starts.

    Attributes:
        scenario: The scenario.
        domain: Its planning domain.
        source: Where the input was read.
    """

    scenario: Scenario
    domain: Domain
    source: str


def load_run(
    input: str,
    mode: str,
    *,
    failures: tuple[FailureRule, ...] = (),
    dispatch: str = "timeline",
    outputs: tuple[Path | None, ...] = (),
    durations: str = "motion",
) -> RunInput:
    """Check what ``mhandling run`` was given before a long run: the mode, the dispatch, the
    durations,
    INPUT (a scenario), the failure rules among its domain and that the folders of
    ``outputs`` (None: not written) can be made.

    Raises:
        MhandlingError: Bad input (a failure rule that can never fire among it), an unknown or
            unavailable mode, an unwritable file.
    """
    from mhandling.io.inputs import load_input

    check_mode(mode)
    check_dispatch(dispatch)
    check_durations(durations)
    loaded = load_input(input)
    if loaded.scenario is None:
        raise PlanningError(
            f"{input}: a run needs a scenario (a bundled name or a YAML file), "
            "not a database or domain JSON, which hold no geometry"
        )
    from mhandling.sim.execution.failures import check_rules

    check_rules(failures, loaded.domain)
    for path in outputs:
        if path is not None:
            _check_writable(path)
    return RunInput(loaded.scenario, loaded.domain, loaded.source)


def check_planned(run: RunInput, planned: KinematicPlan) -> None:
    """Check the plan of a run before it is executed.

    Raises:
        UndeliverableError: The planner skipped an object (no feasible path delivers it).
        OutputError: A plan that its JSON cannot hold (times beyond the microsecond).
    """
    from mhandling.plans.validate import checked_json

    plan, checker = planned.plan, planned.checker
    if plan.skipped:
        raise UndeliverableError(run.scenario.source, plan, checker.rejections)
    checked_json(
        plan, planned.domain, run.source, checker.rejected_arcs()
    )  # the plan of the report


def write_report(report: dict[str, Any], path: Path) -> None:
    """Write the run report to ``path`` as JSON.

    Raises:
        PlanningError: ``path`` cannot be written.
        OutputError: A report that strict JSON cannot hold.
    """
    from mhandling.io import jsonout

    text = jsonout.dumps(report, str(path))
    try:
        path.write_text(text)
    except OSError as exc:
        raise PlanningError(f"{path}: cannot write ({exc.strerror})") from None


def run_succeeded(report: dict[str, Any]) -> bool:
    """Whether every object of a run was delivered without a collision."""
    return not report["undelivered"] and not report["skipped"] and not report["collisions"]


def _check_writable(path: Path) -> None:
    """Fail before a long run when ``path``'s folder cannot be made."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PlanningError(f"{path}: cannot write ({exc.strerror})") from None
