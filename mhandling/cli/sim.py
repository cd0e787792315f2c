"""Simulation commands: ``scene``, ``render``, ``run``, ``reach``."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from mhandling.cli.common import check_choice, console, scenario_of, write
from mhandling.errors import PlanningError
from mhandling.options import ReachOrientation

if TYPE_CHECKING:
    from rich.console import Console

    from mhandling.sim.execution.failures import FailureRule

#: collisions listed by ``mhandling run`` (the report has them all)
LISTED = 10


def scene(
    input: Annotated[str, typer.Argument(help="Scenario name or scenario YAML file.")],
    output: Annotated[Path, typer.Option("--output", "-o", help="MJCF file to write.")],
) -> None:
    """Build the MuJoCo scene of a scenario and write it as one MJCF file."""
    from mhandling.sim.kinematics.reachability import require_reachable
    from mhandling.sim.scene.builder import build_scene

    built = build_scene(scenario_of(input))
    require_reachable(built)
    xml = built.to_xml()
    write(output, lambda p: p.write_text(xml))
    m = built.model
    console.print(
        f"{built.scenario.name}: {m.nbody - 1} bodies, {m.njnt} joints, {m.nu} actuators, "
        f"{len(built.objects)} objects, {len(built.scenario.workspaces)} workspace sites "
        f"-> {output}"
    )


def render(
    input: Annotated[str, typer.Argument(help="Scenario name or scenario YAML file.")],
    output: Annotated[Path, typer.Option("--output", "-o", help="PNG file to write.")],
    camera: Annotated[
        str | None, typer.Option(help="Camera name (default: the scene's 'overview' camera).")
    ] = None,
    width: Annotated[int, typer.Option(min=16, max=3840)] = 960,
    height: Annotated[int, typer.Option(min=16, max=2160)] = 720,
    workspaces: Annotated[bool, typer.Option(help="Draw the workspaces as boxes.")] = False,
) -> None:
    """Render a scenario's scene offscreen (MUJOCO_GL=egl, falling back to osmesa) to PNG."""
    from mhandling.sim.render import ensure_gl

    ensure_gl()
    from mhandling.sim.kinematics.reachability import require_reachable
    from mhandling.sim.render import render_png
    from mhandling.sim.scene.builder import build_scene

    built = build_scene(scenario_of(input))
    require_reachable(built)
    data = built.data_at_home()
    write(
        output,
        lambda p: render_png(
            built.model,
            data,
            p,
            camera=camera,
            width=width,
            height=height,
            show_workspaces=workspaces,
        ),
    )
    console.print(f"{built.scenario.name} -> {output}")


def run(
    input: Annotated[str, typer.Argument(help="Scenario name or scenario YAML file.")],
    mode: Annotated[
        str, typer.Option("--mode", help="kinematic (default) or physics (MuJoCo dynamics).")
    ] = "kinematic",
    video: Annotated[
        Path | None, typer.Option("--video", help="Where to write an MP4 of the run.")
    ] = None,
    json_out: Annotated[
        Path | None, typer.Option("--json", help="Where to write the run report JSON.")
    ] = None,
    fail: Annotated[
        list[str] | None,
        typer.Option(
            "--fail",
            help="Inject a failure, e.g. 'ee=M1,after=3' or 'object=object2,probability=0.5,"
            "times=0' (keys ee, object, arc, after \\[s], probability, times; 0 = no limit). "
            "Repeatable.",
        ),
    ] = None,
    seed: Annotated[int, typer.Option(help="Seed of motion planning and failures.")] = 0,
    dispatch: Annotated[
        str,
        typer.Option(
            help="timeline (default: each action once its plan predecessors are done), "
            "commands (the paper's rule: a command starts once the earlier ones have) or "
            "dependencies (independent hand-overs of a command start on their own)."
        ),
    ] = "timeline",
    durations: Annotated[
        str,
        typer.Option(
            help="motion (the arcs' durations from the timed motions that realise them, "
            "computed once per scene and cached) or nominal (the scenario's speeds and "
            "handling times, as the paper's plans)."
        ),
    ] = "motion",
    frames: Annotated[
        Path | None,
        typer.Option("--frames", help="With --video: also write six frames of it as one PNG."),
    ] = None,
    gantt: Annotated[
        Path | None,
        typer.Option(
            "--gantt", help="Where to write a PNG of the plan above the executed timeline."
        ),
    ] = None,
) -> None:
    """Plan with the kinematic check, execute the plan in MuJoCo (replanning after failed
    motions) and report the run; exit 0 when every object is delivered without a collision,
    1 otherwise (the collisions listed); a failure rule that can never fire is bad input."""
    from mhandling.sim.execution.failures import parse_rule

    failures = tuple(parse_rule(f) for f in fail or ())
    from mhandling.sim.render import ensure_gl

    ensure_gl()
    if frames is not None and video is None:
        raise PlanningError("--frames needs --video (the frames are taken from the video)")
    status = run_command(
        input,
        mode,
        video,
        json_out,
        console,
        failures=failures,
        seed=seed,
        dispatch=dispatch,
        durations=durations,
        gantt=gantt,
    )
    if frames is not None and video is not None:
        from mhandling.sim.video import frame_sheet

        times = frame_sheet(video, frames)
        console.print(f"frames at {', '.join(f'{t:.0f}' for t in times)} s -> {frames}")
    if status:
        raise typer.Exit(status)


def run_command(
    input: str,
    mode: str,
    video: Path | None,
    json_out: Path | None,
    console: Console,
    *,
    failures: tuple[FailureRule, ...] = (),
    seed: int = 0,
    dispatch: str = "timeline",
    durations: str = "motion",
    gantt: Path | None = None,
) -> int:
    """``mhandling run``: plan and execute INPUT (:mod:`mhandling.pipeline`), print progress
    and a summary (with the first :data:`LISTED` collisions), write the JSON report, the
    video and the Gantt chart of plan and run. Returns 0 when every object is delivered
    without a collision, 1 otherwise.

    Raises:
        MhandlingError: Bad input (a failure rule that can never fire among it), an unknown or
            unavailable mode, an unwritable file, a plan that its JSON cannot hold.
    """
    from rich.markup import escape
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn
    from rich.table import Table
    from rich.text import Text

    from mhandling import pipeline

    run = pipeline.load_run(
        input,
        mode,
        failures=failures,
        dispatch=dispatch,
        outputs=(video, json_out, gantt),
        durations=durations,
    )
    scenario = run.scenario
    started = time.perf_counter()
    from mhandling.sim.render import ensure_gl

    ensure_gl()
    with console.status(
        f"{scenario.name}: planning with the kinematic check ({durations} durations)"
    ):
        planned = pipeline.plan_with_kinematics(
            run.scenario, domain=run.domain, durations=durations
        )
    pipeline.check_planned(run, planned)
    plan = planned.plan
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

        report = pipeline.execute_plan(
            scenario,
            planned,
            mode,
            video=video,
            progress=progress,
            failures=failures,
            seed=seed,
            dispatch=dispatch,
            gantt=gantt,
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
        f"{_failures(report)}, {len(report['replans'])} replan(s); "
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
    if gantt is not None:
        console.print(f"gantt chart -> {gantt}", highlight=False)
    if json_out is not None:
        pipeline.write_report(report, json_out)
        console.print(f"report -> {json_out}", highlight=False)
    return 0 if pipeline.run_succeeded(report) else 1


def _failures(report: dict[str, Any]) -> str:
    """The run's failed motions in words: ``"2 failed motion(s) (1 transient, 1 persistent)"``."""
    kinds = [f["kind"] for f in report.get("motion_failures", [])]
    if not kinds:
        return "0 failed motion(s)"
    counts = ", ".join(f"{kinds.count(k)} {k}" for k in dict.fromkeys(kinds))
    return f"{len(kinds)} failed motion(s) ({counts})"


def reach(
    arm: Annotated[
        str,
        typer.Argument(
            help="An arm model (kuka_lwr4, mobile_manipulator) or SCENARIO:EE, an arm of a "
            "scenario, whose model and base pose are then used."
        ),
    ],
    base: Annotated[
        tuple[float, float, float, float],
        typer.Option(
            help="Base pose x y z \\[m] yaw \\[deg] (default 0 0 0 0, or the scenario's)."
        ),
    ] = (math.nan, 0.0, 0.0, 0.0),
    orientation: Annotated[str, typer.Option(help="top (gripper pointing down) or any.")] = "top",
    samples: Annotated[int, typer.Option(min=100)] = 2000,
    seed: Annotated[int, typer.Option()] = 0,
) -> None:
    """Sample an arm's reachable region and print the cuboid a scenario file uses."""
    from mhandling.sim.kinematics.reach import format_reach_yaml, reach_cuboid

    check_choice(orientation, ReachOrientation, "--orientation")
    model, pose = _arm_of(arm)
    if not math.isnan(base[0]):
        pose = base
    with console.status(f"sampling {samples} configurations of {model} and checking with IK"):
        result = reach_cuboid(
            model,
            base=pose,
            samples=samples,
            seed=seed,
            orientation="top" if orientation == "top" else "any",
        )
    lo, hi = result.box.lo, result.box.hi
    console.print(
        f"{model} at base {list(pose)}, {orientation} grasps: {len(result.points)} tcp samples, "
        f"{100 * result.reachable_fraction:.0f}% of a test grid in the box reached by IK; "
        f"box {[round(v, 2) for v in lo]} to {[round(v, 2) for v in hi]}",
        highlight=False,
    )
    print("reach:")
    print("  " + format_reach_yaml(result.box).replace("\n", "\n  "))


def _arm_of(text: str) -> tuple[str, tuple[float, float, float, float]]:
    """``(model, base pose)`` of an arm model name or of ``SCENARIO:EE``."""
    from mhandling.sim.scene import names

    arms = sorted(names.ARM_MODELS)
    if ":" not in text:
        if text not in arms:
            raise PlanningError(
                f"{text}: unknown arm model (known: {', '.join(arms)}; or SCENARIO:EE)"
            )
        return text, (0.0, 0.0, 0.0, 0.0)
    source, ee_name = text.rsplit(":", 1)
    scenario = scenario_of(source)
    ee = next((e for e in scenario.end_effectors if e.name == ee_name), None)
    if ee is None:
        known = ", ".join(e.name for e in scenario.end_effectors)
        raise PlanningError(f"{source}: no end-effector {ee_name!r} (known: {known})")
    model = ee.model or names.DEFAULT_MODELS.get(ee.kind, "")
    if model not in arms:
        raise PlanningError(f"{text}: {ee_name} is a {ee.kind} ({model}), not an arm")
    return model, ee.base or (0.0, 0.0, 0.0, 0.0)
