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
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from mhandling.errors import MhandlingError, PlanningError
from mhandling.options import RUN_MODES, Dispatch, Mode

if TYPE_CHECKING:
    from rich.console import Console

    from mhandling.io.scenario import Scenario
    from mhandling.planning.domain import Arc, Domain
    from mhandling.planning.planner import PlanStats
    from mhandling.plans.plan import Plan
    from mhandling.sim.execution.failures import FailureRule
    from mhandling.sim.execution.report import ExecutedAction, Interval, RunReport
    from mhandling.sim.grasp.checker import KinematicChecker
    from mhandling.sim.scene.builder import Scene

#: format tag of the run report
RUN_FORMAT = "mhandling-run/1"
#: control step of the execution [s] (the physics mode steps MuJoCo in substeps of the model's
#: timestep within it)
DT = 0.02
#: collisions listed by ``mhandling run`` (the report has them all)
LISTED = 10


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
    """

    plan: Plan
    scene: Scene
    domain: Domain
    checker: KinematicChecker
    removed: dict[str, list[Arc]]


def plan_with_kinematics(
    scenario: Scenario,
    planner: str = "sipp",
    *,
    scene: Scene | None = None,
    checker: KinematicChecker | None = None,
    stats: PlanStats | None = None,
    domain: Domain | None = None,
) -> KinematicPlan:
    """Plan a scenario's queue (FIFO, through :func:`~mhandling.planning.solve.solve`) with
    backtracking on kinematically impossible arcs.

    Args:
        scenario: The scenario.
        planner: ``"sipp"`` or ``"paper"``.
        scene: Its scene, if already built.
        checker: A checker of that scene, to read its records afterwards.
        stats: Filled with the planner's statistics.
        domain: Its domain (:func:`~mhandling.io.inputs.domain_of`), if already compiled.
    """
    from mhandling.io.inputs import domain_of
    from mhandling.planning.planner import PlanStats
    from mhandling.planning.solve import solve
    from mhandling.sim.grasp.checker import make_checker
    from mhandling.sim.scene.builder import build_scene

    scene = scene if scene is not None else build_scene(scenario)
    checker = checker if checker is not None else make_checker(scene)
    stats = stats if stats is not None else PlanStats()
    domain = domain if domain is not None else domain_of(scenario)
    plan = solve(domain, planner, checker=checker, stats=stats, annotate=False)
    removed = {o.name: list(stats.removed_arcs.get(o.name, [])) for o in domain.objects}
    return KinematicPlan(plan, scene, domain, checker, removed)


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
    dispatch: str = "commands",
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
        dispatch: How commands start: ``"commands"`` (the paper's rule) or
            ``"dependencies"`` (see :class:`~mhandling.sim.execution.executor.Executor`).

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
    from mhandling.io.inputs import domain_of
    from mhandling.plans.validate import checked_json
    from mhandling.sim.execution.failures import check_rules

    domain = domain_of(scenario)
    check_rules(failures, domain)
    from mhandling.sim.render import ensure_gl

    ensure_gl()
    planned = plan_with_kinematics(scenario, domain=domain)
    removed = planned.removed
    checked_json(
        planned.plan, domain, scenario.source, {o: [a.key for a in r] for o, r in removed.items()}
    )
    return _execute(
        scenario,
        planned,
        mode,
        video,
        progress,
        fps=fps,
        width=width,
        height=height,
        seed=seed,
        failures=failures,
        dispatch=dispatch,
    )


def _execute(
    scenario: Scenario,
    planned: KinematicPlan,
    mode: str,
    video: str | Path | None,
    progress: Callable[[float, str], None] | None,
    *,
    fps: float | None,
    width: int | None,
    height: int | None,
    seed: int,
    failures: tuple[FailureRule, ...] = (),
    dispatch: str = "commands",
) -> dict[str, Any]:
    """The second half of :func:`run_scenario`, from the output of ``plan_with_kinematics``:
    execute the plan, turn the report into the run JSON. The executor is given the domain and
    the checker of planning, and converts steps through the checker's cache."""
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
    out: dict[str, Any] = {
        "format": RUN_FORMAT,
        "scenario": scenario.name,
        "mode": mode,
        "dispatch": dispatch,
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
            }
            for r in report.replans
        ],
        "failures": [str(f) for f in failures],
        "collisions": list(report.collisions),
        "removed_arcs": {o: [str(a) for a in arcs] for o, arcs in removed.items() if arcs},
        "steps": report.steps,
        "dt": DT,
        "video": None if video is None else str(video),
        "physics": None if world is None else {k: _num(v) for k, v in world.summary().items()},
        "plan": plan.to_json(),
    }
    return out


def _num(v: float) -> float | None:
    """A JSON number (to the microsecond), null for a non-finite one."""
    return round(float(v), 6) if math.isfinite(v) else None


def _intervals(holds: tuple[Interval, ...]) -> list[dict[str, Any]]:
    return [{"object": o, "start": _num(s), "end": _num(e)} for o, s, e in holds]


def _action(x: ExecutedAction) -> dict[str, Any]:
    row = x.action.to_json()
    row["planned_start"], row["planned_end"] = row.pop("start"), row.pop("end")
    row.update(executed_start=_num(x.start), executed_end=_num(x.end), skipped=x.skipped)
    return row


# --------------------------------------------------------------------------- command line


def run_command(
    input: str,
    mode: str,
    video: Path | None,
    json_out: Path | None,
    console: Console,
    *,
    failures: tuple[FailureRule, ...] = (),
    seed: int = 0,
    dispatch: str = "commands",
) -> int:
    """``mhandling run``: plan and execute INPUT, print progress and a summary (with the first
    :data:`LISTED` collisions), write the JSON report and the video. Returns 0 when every
    object is delivered without a collision, 1 otherwise.

    Raises:
        MhandlingError: Bad input (a failure rule that can never fire among it), an unknown or
            unavailable mode, an unwritable file, a plan that its JSON cannot hold.
    """
    from rich.markup import escape
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn
    from rich.table import Table
    from rich.text import Text

    from mhandling.io.inputs import load_input

    check_mode(mode)
    check_dispatch(dispatch)
    loaded = load_input(input)
    if loaded.scenario is None:
        raise PlanningError(
            f"{input}: a run needs a scenario (a bundled name or a YAML file), "
            "not a database or domain JSON, which hold no geometry"
        )
    scenario = loaded.scenario
    from mhandling.plans.validate import checked_json
    from mhandling.sim.execution.failures import check_rules

    check_rules(failures, loaded.domain)
    if video is not None:
        _check_writable(video)
    if json_out is not None:
        _check_writable(json_out)
    started = time.perf_counter()
    from mhandling.sim.render import ensure_gl

    ensure_gl()
    with console.status(f"{scenario.name}: planning with the kinematic check"):
        planned = plan_with_kinematics(scenario, domain=loaded.domain)
    plan, checker = planned.plan, planned.checker
    if plan.skipped:
        raise UndeliverableError(scenario.source, plan, checker.rejections)
    rejected: dict[str, list[Any]] = {}
    for r in checker.rejections:
        rejected.setdefault(r.obj, []).append(r.arc)
    checked_json(plan, loaded.domain, loaded.source, rejected)  # the plan of the report
    total = sum(len(c.actions) for c in plan.commands)
    console.print(
        f"{scenario.name}: planned {len(plan.planned)} object(s), skipped {len(plan.skipped)}, "
        f"{len(plan.commands)} commands, {total} actions, planned makespan "
        f"{plan.makespan:.2f} s ({time.perf_counter() - started:.1f} s)",
        highlight=False,
    )
    with Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("t = {task.fields[sim]:7.2f} s  {task.fields[last]}"),
        console=console,
        transient=False,
    ) as bar:
        task = bar.add_task("executing", total=total, sim=0.0, last="")

        def progress(t: float, text: str) -> None:
            verb = text.split(" ", 1)[0]
            advance = 1 if verb in ("start", "skip") else 0
            bar.update(task, advance=advance, sim=t, last=text[:60])
            if verb in ("collision", "park", "skip", "fail", "local", "global"):
                bar.console.print(f"{t:7.2f} s  {text}", highlight=False, markup=False)

        report = _execute(
            scenario,
            planned,
            mode,
            video,
            progress,
            fps=None,
            width=None,
            height=None,
            seed=seed,
            failures=failures,
            dispatch=dispatch,
        )
        bar.update(task, completed=total, description="done")
    seconds = time.perf_counter() - started

    table = Table(
        title=f"{scenario.name}: {mode} run, executed makespan "
        f"{report['executed_makespan']:.2f} s (planned {report['planned_makespan']:.2f} s)"
    )
    for col in ("object", "delivered", "at [s]", "error [mm]", "error [deg]", "failure"):
        table.add_column(escape(col))
    for name, r in report["objects"].items():
        at = "-" if r["delivered_at"] is None else f"{r['delivered_at']:.2f}"
        table.add_row(
            name,
            "yes" if r["delivered"] else "[red]no[/red]",
            at,
            f"{1000 * (r['position_error'] or 0.0):.1f}",
            f"{math.degrees(r['orientation_error'] or 0.0):.1f}",
            Text(r["failure"]),
        )
    for name in report["skipped"]:
        table.add_row(name, "[red]no[/red]", "-", "-", "-", "skipped by the planner")
    console.print(table)
    console.print(
        f"delivered {len(report['delivered'])}, undelivered {len(report['undelivered'])}, "
        f"skipped {len(report['skipped'])}; {len(report['collisions'])} collision(s), "
        f"{len(report['timeline']['parking'])} parking move(s), "
        f"{len(report['replans'])} replan(s); "
        f"{report['steps']} control steps in {seconds:.1f} s",
        highlight=False,
    )
    collisions = report["collisions"]
    for line in collisions[:LISTED]:
        console.print(f"collision {line}", highlight=False, markup=False)
    if len(collisions) > LISTED:
        console.print(f"and {len(collisions) - LISTED} more collision(s)", highlight=False)
    if video is not None:
        console.print(f"video -> {video}", highlight=False)
    if json_out is not None:
        from mhandling.io import jsonout

        text = jsonout.dumps(report, str(json_out))
        try:
            json_out.write_text(text)
        except OSError as exc:
            raise PlanningError(f"{json_out}: cannot write ({exc.strerror})") from None
        console.print(f"report -> {json_out}", highlight=False)
    ok = not report["undelivered"] and not report["skipped"] and not collisions
    return 0 if ok else 1


def _check_writable(path: Path) -> None:
    """Fail before a long run when ``path``'s folder cannot be made."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PlanningError(f"{path}: cannot write ({exc.strerror})") from None
