"""The ``mhandling`` command line.

INPUT is a bundled scenario name (``mhandling scenarios``), a scenario YAML file, a compiled
configuration database (``.db``) or a domain JSON file. Bad input ends with one line naming the
file, the entry and the problem, and exit status 2; ``validate`` exits with 1 for a plan that
breaks a rule, ``run`` when an object is not delivered or something collided, ``evaluate`` and
``rollout`` when no episode finished and ``compare`` when the expert finished none (after
writing their output, with the reason as one line on stderr).
"""

from __future__ import annotations

import functools
import math
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
import typer.rich_utils
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from mhandling.errors import InvalidPlanError, MhandlingError, PlanningError
from mhandling.options import (
    QUEUE_PLANNERS,
    ROLLOUT_POLICIES,
    Backend,
    Option,
    Order,
    Planner,
    PolicyName,
    ReachOrientation,
    Timing,
)

if TYPE_CHECKING:
    from mhandling.io.scenario import Scenario

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Multi-object handling by heterogeneous robots: plan factory queues, validate and "
    "chart plans; build, render and run scenes in MuJoCo; Gymnasium environments: record "
    "rollouts, train and evaluate RL baselines; benchmarks; and a doctor that checks the "
    "installation.",
    pretty_exceptions_enable=False,
)
bench_app = typer.Typer(no_args_is_help=True, help="Benchmarks that print their figures.")
app.add_typer(bench_app, name="bench")

#: Width of piped output (not a terminal, COLUMNS unset): wide, so that scripts reading the
#: output get a table row or a message on one line.
PIPED_WIDTH = 10_000
#: Width of piped ``--help`` (TERMINAL_WIDTH and COLUMNS unset): typer's own default is 80.
PIPED_HELP_WIDTH = 120


def _piped(stream: object) -> bool:
    """Whether ``stream`` is not a terminal and COLUMNS does not set the width."""
    isatty = getattr(stream, "isatty", None)
    tty = bool(isatty()) if callable(isatty) else False
    return not tty and not os.environ.get("COLUMNS", "").isdigit()


def _console(stderr: bool = False) -> Console:
    """A console on stdout or stderr that does not wrap at 80 columns when piped."""
    piped = _piped(sys.stderr if stderr else sys.stdout)
    return Console(stderr=stderr, width=PIPED_WIDTH if piped else None)


console = _console()
err = _console(stderr=True)
if _piped(sys.stdout) and typer.rich_utils.MAX_WIDTH is None:
    typer.rich_utils.MAX_WIDTH = PIPED_HELP_WIDTH

InputArg = Annotated[
    str, typer.Argument(help="Scenario name, scenario YAML, database (.db) or domain JSON.")
]
PlannerOpt = Annotated[str, typer.Option("--planner", "-p", help="sipp (exact, default) or paper.")]
TimingOpt = Annotated[
    str,
    typer.Option(
        "--timing", help="late (each object's steps as late as its arrival allows) or early."
    ),
]


def _check_choice(
    value: str, kind: type[Option], option: str, among: tuple[Option, ...] | None = None
) -> None:
    """Raise :class:`PlanningError` naming ``option`` unless ``value`` is one of ``kind``."""
    try:
        kind.parse(value, PlanningError, among=among)
    except PlanningError as exc:
        raise PlanningError(f"{option}: {exc}") from None


@app.command()
def scenarios() -> None:
    """List the bundled scenarios, one name a line."""
    from mhandling.io.resources import bundled_scenarios

    for name in bundled_scenarios():
        print(name)


@app.command()
def graph(
    input: InputArg,
    json_out: Annotated[Path, typer.Option("--json", help="Where to write the domain JSON.")],
) -> None:
    """Write the planning domain (end-effectors, workspaces, each object's graph) as JSON."""
    from mhandling.io import jsonout
    from mhandling.io.inputs import load_input

    loaded = load_input(input)
    text = jsonout.dumps(loaded.domain.to_json(), loaded.source)
    _write(json_out, lambda p: p.write_text(text))
    arcs = sum(len(o.arcs) for o in loaded.domain.objects)
    console.print(  # plain text: the highlighter is quadratic in a long name
        f"{loaded.domain.scenario}: {len(loaded.domain.end_effectors)} end-effectors, "
        f"{len(loaded.domain.workspaces)} workspaces, {len(loaded.domain.objects)} objects, "
        f"{arcs} arcs -> {json_out}",
        highlight=False,
        markup=False,
    )


@app.command("compile")
def compile_(
    input: Annotated[str, typer.Argument(help="Scenario name or scenario YAML file.")],
    output: Annotated[Path, typer.Option("--output", "-o", help="Database file to write.")],
) -> None:
    """Compile a scenario into its SQLite configuration database."""
    from mhandling.io.database import compile_scenario
    from mhandling.io.inputs import load_input

    loaded = load_input(input)
    if loaded.scenario is None:
        raise PlanningError(f"{input}: only a scenario (YAML) can be compiled into a database")
    scenario = loaded.scenario
    _write(output, lambda p: compile_scenario(scenario, p))
    console.print(f"{scenario.name} -> {output}", highlight=False, markup=False)


@app.command()
def plan(
    input: InputArg,
    json_out: Annotated[
        Path | None, typer.Option("--json", help="Where to write the plan JSON.")
    ] = None,
    planner: Annotated[
        str,
        typer.Option(
            "--planner", "-p", help="sipp (exact per object, default), paper, or cpsat (CP-SAT)."
        ),
    ] = "sipp",
    order: Annotated[
        str,
        typer.Option(
            "--order",
            help="Queue order for sipp and paper: fifo (as given), best (every order, few "
            "objects) or search (local search from fifo, never worse).",
        ),
    ] = "fifo",
    time_limit: Annotated[
        float | None,
        typer.Option(
            "--time-limit", help="Seconds for --order search (default 1) or cpsat (default 30)."
        ),
    ] = None,
    workers: Annotated[
        int | None,
        typer.Option(
            "--workers", help="Processes of --order search (default 1); CP-SAT workers (2)."
        ),
    ] = None,
    backend: Annotated[
        str,
        typer.Option(
            "--backend",
            help="Where --workers run: processes (default) or ray (a Ray cluster if one is "
            "running, else a local one; pip install 'mhandling\\[ray]').",
        ),
    ] = "processes",
    timing: TimingOpt = "late",
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="Print the summary only.")] = False,
    kinematics: Annotated[
        bool,
        typer.Option(
            "--kinematics",
            help="Check every arc with inverse kinematics in the scenario's MuJoCo scene and "
            "plan around the arcs it cannot realise (backtracking of Algorithm 1).",
        ),
    ] = False,
) -> None:
    """Plan the queue of objects; print a summary, the lower bound and the command list."""
    import time

    from mhandling.io.inputs import load_input
    from mhandling.planning.order import check_limits
    from mhandling.planning.solve import solve
    from mhandling.plans.commands import describe
    from mhandling.plans.validate import checked_json

    _check_choice(planner, Planner, "--planner")
    _check_choice(order, Order, "--order")
    _check_choice(timing, Timing, "--timing")
    _check_choice(backend, Backend, "--backend")
    check_limits(1.0 if time_limit is None else time_limit, 1 if workers is None else workers)
    if planner == "cpsat" and kinematics:
        raise PlanningError("--kinematics: the cpsat planner cannot use the kinematic check")
    if planner == "cpsat" and order != "fifo":
        raise PlanningError("--order applies to the sipp and paper planners, not to cpsat")
    loaded = load_input(input)
    domain = loaded.domain
    t0 = time.perf_counter()
    status = f"planning with {planner}, order {order}"
    if kinematics:
        status = "building the scene and checking arcs with inverse kinematics"
    with console.status(status):
        checker = None
        if kinematics:
            from mhandling.sim.grasp.checker import make_checker
            from mhandling.sim.scene.builder import build_scene

            checker = make_checker(build_scene(_scenario_of(input)))
        result = solve(
            domain,
            planner,
            order,
            timing=timing,
            time_limit=time_limit,
            workers=workers,
            checker=checker,
            backend=backend,
        )
    seconds = time.perf_counter() - t0
    rejected: dict[str, list] = {}
    for rejection in checker.rejections if checker is not None else ():
        rejected.setdefault(rejection.obj, []).append(rejection.arc)
    text = checked_json(result, domain, loaded.source, rejected)  # refused before any output
    if checker is not None:
        for rejection in checker.rejections:
            console.print(str(rejection), highlight=False, markup=False, soft_wrap=True)
    how = planner if planner == "cpsat" else f"{planner}, order {order}"
    # names and reasons are data, not markup: "[/x]" in a name must not break the table
    table = Table(
        title=f"{escape(domain.scenario)}: planner {how}, makespan {result.makespan:.3f} s"
    )
    for col in ("object", "status", "start [s]", "delivered [s]", "steps", "reason"):
        table.add_column(col)
    for op in result.objects:
        start = f"{op.steps[0].start:.3f}" if op.steps else "-"
        done = "-" if op.delivered_at is None else f"{op.delivered_at:.3f}"
        table.add_row(
            escape(op.name),
            op.status.value,
            start,
            done,
            str(len(op.steps)),
            escape(op.reason or ""),
        )
    console.print(table)
    console.print(
        f"planned {len(result.planned)}, skipped {len(result.skipped)}, "
        f"{len(result.commands)} commands, planning took {1000 * seconds:.1f} ms"
    )
    extra = result.extra
    line = (
        f"lower bound {extra['lower_bound']:.3f} s ({extra['lower_bound_source']}), "
        f"gap {100 * extra['gap']:.1f}%"
    )
    if planner == "cpsat":
        line += f"; CP-SAT {extra['cpsat_status']}" + (", optimal" if extra["optimal"] else "")
    console.print(line, highlight=False, markup=False)
    if not quiet:
        for c in result.commands:
            end = max(a.end for a in c.actions)
            console.print(
                f"{c.index:3d}) [{c.start:7.3f}, {end:7.3f}] {describe(c)}",
                highlight=False,
                markup=False,
                soft_wrap=True,
            )
    if json_out is not None:
        _write(json_out, lambda p: p.write_text(text))
        console.print(f"plan -> {json_out}")


@app.command()
def validate(
    plan_file: Annotated[
        Path, typer.Argument(metavar="PLAN", help="Plan JSON (mhandling-plan/1).")
    ],
    domain: Annotated[str, typer.Option("--domain", help="The domain: any INPUT form.")],
) -> None:
    """Check a plan against rules V0 to V3; exit 0 if valid, 1 if it breaks a rule."""
    from mhandling.io.inputs import load_input
    from mhandling.plans.plan import load_plan_json
    from mhandling.plans.validate import validate_plan

    dom = load_input(domain).domain
    loaded = load_plan_json(plan_file)
    problems = validate_plan(loaded, dom)
    if problems:
        for p in problems:
            print(p)
        print(f"invalid: {len(problems)} violation(s)")
        raise typer.Exit(1)
    print(
        f"valid: {len(loaded.planned)} planned, {len(loaded.skipped)} skipped, "
        f"makespan {loaded.makespan:.3f} s"
    )


@app.command()
def gantt(
    input: Annotated[str, typer.Argument(help="INPUT to plan, or a plan JSON with --domain.")],
    output: Annotated[Path, typer.Option("--output", "-o", help="PNG file to write.")],
    planner: PlannerOpt = "sipp",
    timing: TimingOpt = "late",
    domain: Annotated[
        str | None,
        typer.Option("--domain", help="Chart INPUT as an existing plan JSON of this domain."),
    ] = None,
) -> None:
    """Draw end-effector occupation over time: one row per end-effector, one colour per object."""
    from mhandling.io.inputs import load_input
    from mhandling.planning.planner import plan_domain
    from mhandling.plans.gantt import gantt_chart
    from mhandling.plans.plan import load_plan_json

    if domain is not None:
        dom = load_input(domain).domain
        result = load_plan_json(input)
    else:
        _check_choice(planner, Planner, "--planner", QUEUE_PLANNERS)
        _check_choice(timing, Timing, "--timing")
        dom = load_input(input).domain
        result = plan_domain(dom, planner, timing=timing)
    _write(output, lambda p: gantt_chart(result, dom, p))
    console.print(f"Gantt chart -> {output}")


def _scenario_of(input: str) -> Scenario:
    from mhandling.io.inputs import load_input

    loaded = load_input(input)
    if loaded.scenario is None:
        raise PlanningError(
            f"{input}: a scene needs a scenario (a bundled name or a YAML file), "
            "not a database or domain JSON, which hold no geometry"
        )
    return loaded.scenario


@app.command()
def scene(
    input: Annotated[str, typer.Argument(help="Scenario name or scenario YAML file.")],
    output: Annotated[Path, typer.Option("--output", "-o", help="MJCF file to write.")],
) -> None:
    """Build the MuJoCo scene of a scenario and write it as one MJCF file."""
    from mhandling.sim.kinematics.reachability import require_reachable
    from mhandling.sim.scene.builder import build_scene

    built = build_scene(_scenario_of(input))
    require_reachable(built)
    xml = built.to_xml()
    _write(output, lambda p: p.write_text(xml))
    m = built.model
    console.print(
        f"{built.scenario.name}: {m.nbody - 1} bodies, {m.njnt} joints, {m.nu} actuators, "
        f"{len(built.objects)} objects, {len(built.scenario.workspaces)} workspace sites "
        f"-> {output}"
    )


@app.command()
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

    built = build_scene(_scenario_of(input))
    require_reachable(built)
    data = built.data_at_home()
    _write(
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


@app.command()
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
            help="commands (the paper's rule: a command starts once the earlier ones have) or "
            "dependencies (independent hand-overs of a command start on their own)."
        ),
    ] = "commands",
    frames: Annotated[
        Path | None,
        typer.Option("--frames", help="With --video: also write six frames of it as one PNG."),
    ] = None,
) -> None:
    """Plan with the kinematic check, execute the plan in MuJoCo (replanning after failed
    motions) and report the run; exit 0 when every object is delivered without a collision,
    1 otherwise (the collisions listed); a failure rule that can never fire is bad input."""
    from mhandling.sim.execution.failures import parse_rule

    failures = tuple(parse_rule(f) for f in fail or ())
    from mhandling.sim.render import ensure_gl

    ensure_gl()
    from mhandling.pipeline import run_command

    if frames is not None and video is None:
        raise PlanningError("--frames needs --video (the frames are taken from the video)")
    status = run_command(
        input, mode, video, json_out, console, failures=failures, seed=seed, dispatch=dispatch
    )
    if frames is not None and video is not None:
        from mhandling.sim.video import frame_sheet

        times = frame_sheet(video, frames)
        console.print(f"frames at {', '.join(f'{t:.0f}' for t in times)} s -> {frames}")
    if status:
        raise typer.Exit(status)


@app.command()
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

    _check_choice(orientation, ReachOrientation, "--orientation")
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
    scenario = _scenario_of(source)
    ee = next((e for e in scenario.end_effectors if e.name == ee_name), None)
    if ee is None:
        known = ", ".join(e.name for e in scenario.end_effectors)
        raise PlanningError(f"{source}: no end-effector {ee_name!r} (known: {known})")
    model = ee.model or names.DEFAULT_MODELS.get(ee.kind, "")
    if model not in arms:
        raise PlanningError(f"{text}: {ee_name} is a {ee.kind} ({model}), not an arm")
    return model, ee.base or (0.0, 0.0, 0.0, 0.0)


@bench_app.command("sim")
def bench_sim_cmd(
    scenario: Annotated[
        list[str] | None, typer.Argument(help="Scenarios to measure (default: all bundled).")
    ] = None,
) -> None:
    """Build time, mj_step and mj_forward cost, and one arm collision check, per scene."""
    from mhandling.bench.sim import bench_sim
    from mhandling.io.resources import bundled_scenarios

    names = scenario or list(bundled_scenarios())
    loaded = {n: _scenario_of(n) for n in names}
    builders = {n: functools.partial(_scene_model, s) for n, s in loaded.items()}
    bench_sim(builders, console=console)


@bench_app.command("motion")
def bench_motion_cmd(
    queries: Annotated[int, typer.Option(min=1, help="Arm queries per arm.")] = 20,
    seed: Annotated[int, typer.Option()] = 0,
    runs: Annotated[
        list[str] | None,
        typer.Option(help="Scenarios whose whole runs are timed in both modes (default: all)."),
    ] = None,
) -> None:
    """RRT-Connect planning times over arm queries of the bundled scenes, the cost of the
    collision checks inside planning against the bare MuJoCo check, and the wall time of
    whole runs in both modes with their ratio of simulated to wall time."""
    from mhandling.bench.motion import bench_motion
    from mhandling.io.resources import bundled_scenarios
    from mhandling.pipeline import bench_runs

    bench_motion(queries=queries, seed=seed, console=console)
    names = runs or list(bundled_scenarios())
    bench_runs({n: _scenario_of(n) for n in names}, seed=seed, console=console)


@bench_app.command("dispatch")
def bench_dispatch_cmd(
    scenario: Annotated[
        list[str] | None, typer.Argument(help="Scenarios (default: the bundled ones).")
    ] = None,
    mode: Annotated[str, typer.Option(help="kinematic or physics.")] = "kinematic",
    seed: Annotated[int, typer.Option()] = 0,
) -> None:
    """Executed makespans when commands start by the paper's rule and by dependencies."""
    from mhandling.io.resources import bundled_scenarios
    from mhandling.pipeline import bench_dispatch

    names = scenario or list(bundled_scenarios())
    bench_dispatch({n: _scenario_of(n) for n in names}, mode=mode, seed=seed, console=console)


@bench_app.command("plan")
def bench_plan_cmd(
    seed: Annotated[int, typer.Option(help="Seed of the generated factories.")] = 0,
    quick: Annotated[bool, typer.Option(help="Small sizes only (for a smoke run).")] = False,
) -> None:
    """Plan generated line factories of growing size, up to 20 arms, 8 mobile robots, 3
    conveyors and 500 objects; print time per object and makespan. Every plan is validated:
    exit 1, one line per invalid plan on stderr, when one breaks a rule."""
    from mhandling.bench.planning import DEFAULT_SIZES, QUICK_SIZES, bench_plan, invalid_rows

    rows = bench_plan(sizes=QUICK_SIZES if quick else DEFAULT_SIZES, seed=seed, console=console)
    invalid = invalid_rows(rows)
    for line in invalid:
        err.print(line, highlight=False, markup=False, soft_wrap=True)
    if invalid:
        raise typer.Exit(1)


@bench_app.command("env")
def bench_env_cmd(
    env: Annotated[
        list[str] | None, typer.Option("--env", help="Environment id (repeatable; default all).")
    ] = None,
    seconds: Annotated[float, typer.Option(help="Wall time per figure \\[s].")] = 1.0,
    seed: Annotated[int, typer.Option(help="Seed of the episodes and the random policy.")] = 0,
) -> None:
    """Steps per second of the Gymnasium environments (random masked actions, the expert)."""
    from mhandling.bench.env import bench_env
    from mhandling.policies.rollout import make_env

    ids = None
    if env:
        ids = []
        for name in env:
            made = make_env(name)
            ids.append(made.spec.id if made.spec is not None else name)
            made.close()
    bench_env(ids, seconds=seconds, seed=seed, console=console)


@app.command()
def rollout(
    env: Annotated[str, typer.Argument(help="Environment id (mhandling/ optional) or scenario.")],
    policy: Annotated[str, typer.Option(help="expert or random.")] = "expert",
    episodes: Annotated[int, typer.Option(help="Number of episodes.")] = 1,
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder of the demonstrations.")] = Path(
        "demos"
    ),
    seed: Annotated[int, typer.Option(help="Seed of the first episode (then +1 each).")] = 0,
    mode: Annotated[str, typer.Option(help="abstract, kinematic or physics.")] = "abstract",
) -> None:
    """Record demonstrations (observations, actions, masks, rewards; format mhandling-demos/1,
    see mhandling.policies.rollout) with a progress bar. Exit 1 when no episode finished (the
    folder is
    written first; why on stderr)."""
    from rich.progress import Progress

    from mhandling.policies.rollout import unfinished, write_rollouts

    _check_choice(policy, PolicyName, "--policy", ROLLOUT_POLICIES)
    with Progress(console=err, transient=True) as bar:
        task = bar.add_task(f"{env} ({policy})", total=episodes)
        try:
            meta = write_rollouts(
                env,
                out,
                policy=policy,
                episodes=episodes,
                seed=seed,
                env_kwargs={"mode": mode},
                progress=lambda k: bar.advance(task),
            )
        except OSError as exc:
            raise PlanningError(f"{out}: cannot write ({exc.strerror})") from None
    eps = meta["episodes"]
    done = [e["makespan"] for e in eps if e["terminated"]]
    mean = f", mean makespan {sum(done) / len(done):.2f} s" if done else ""
    console.print(
        f"{len(eps)} episodes of {meta['env_id']} ({policy}) in {out}: {len(done)} finished{mean}",
        highlight=False,
    )
    _exit_if_failed(unfinished(meta))


@bench_app.command("quality")
def bench_quality_cmd(
    search_time: Annotated[
        float, typer.Option("--search-time", help="Seconds of --order search per factory.")
    ] = 1.0,
    cpsat_time: Annotated[
        float, typer.Option("--cpsat-time", help="Seconds of CP-SAT per factory.")
    ] = 30.0,
    quick: Annotated[bool, typer.Option(help="Two factories only (for a smoke run).")] = False,
) -> None:
    """Makespans of fifo, search and cpsat on a fixed set of small generated factories, their
    ratios to CP-SAT's, and solve times."""
    from mhandling.bench.planning import QUALITY_SET, QUICK_QUALITY_SET, bench_quality
    from mhandling.planning.order import check_limits

    check_limits(search_time, 1)
    check_limits(cpsat_time, 1)
    bench_quality(
        QUICK_QUALITY_SET if quick else QUALITY_SET,
        search_time=search_time,
        cpsat_time=cpsat_time,
        console=console,
    )


@app.command()
def train(
    algo: Annotated[str, typer.Argument(help="maskable_ppo, ppo, dqn or bc.")],
    env: Annotated[str, typer.Argument(help="Environment id (mhandling/ optional) or scenario.")],
    steps: Annotated[
        int | None, typer.Option(help="Budget (steps; updates for bc) instead of the config's.")
    ] = None,
    seed: Annotated[int, typer.Option(help="Training seed (below 1,000,000).")] = 0,
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder of the runs.")] = Path("runs"),
    resume: Annotated[
        bool, typer.Option("--resume", help="Continue the newest run from its last checkpoint.")
    ] = False,
    config_dir: Annotated[
        Path | None,
        typer.Option("--config-dir", help="Folder of <algo>.yml (default: baselines/)."),
    ] = None,
) -> None:
    """Train an RL baseline with its zoo-style config (baselines/<algo>.yml): progress bar,
    checkpoints, TensorBoard logs when tensorboard is installed (see mhandling.baselines.train)."""
    from rich.progress import MofNCompleteColumn, Progress, TimeRemainingColumn

    from mhandling.baselines.train import TrainingInterrupted
    from mhandling.baselines.train import train as train_run

    columns = (*Progress.get_default_columns()[:2], MofNCompleteColumn(), TimeRemainingColumn())
    with Progress(*columns, console=err, transient=True) as bar:
        task = bar.add_task(f"{algo} on {env}", total=None)

        def show(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        try:
            result = train_run(
                algo, env, steps=steps, seed=seed, out=out, resume=resume,
                config_dir=config_dir, progress=show,
            )  # fmt: skip
        except TrainingInterrupted as exc:
            bar.stop()
            err.print(f"interrupted: {exc}", highlight=False, markup=False, soft_wrap=True)
            raise typer.Exit(130) from None
    console.print(
        f"{algo} on {env}: {result.timesteps} steps in {result.seconds:.0f} s -> {result.model}",
        highlight=False,
        soft_wrap=True,
    )


@app.command()
def evaluate(
    policy: Annotated[
        str, typer.Argument(help="expert, random, greedy, a run or policy folder, or a model .zip.")
    ],
    env: Annotated[str, typer.Argument(help="Environment id (mhandling/ optional) or scenario.")],
    episodes: Annotated[int, typer.Option(help="Number of evaluation episodes.")] = 10,
    seed: Annotated[
        int, typer.Option(help="Offset of the evaluation seeds (1,000,000 + seed).")
    ] = 0,
    mode: Annotated[str, typer.Option(help="abstract, kinematic or physics.")] = "abstract",
    json_out: Annotated[
        Path | None, typer.Option("--json", help="Write the figures as JSON.")
    ] = None,
    table: Annotated[
        Path | None,
        typer.Option(help="Add the result as a row of the comparison in this folder."),
    ] = None,
) -> None:
    """Evaluate a policy: makespan mean and spread, success rate, invalid-action rate,
    decisions per second (see mhandling.baselines.evaluate). With --table, the result
    replaces (or adds) its row in a comparison made by `mhandling compare`. Exit 1 when no
    episode finished (the JSON and the row are written first; why on stderr)."""
    from mhandling.baselines.compare import add_evaluation, check_comparison
    from mhandling.baselines.evaluate import evaluate as evaluate_policy
    from mhandling.baselines.policies import NAMED_POLICIES, find_saved

    name = policy if policy in NAMED_POLICIES else find_saved(policy).algo
    if table is not None:
        check_comparison(table)  # before the evaluation, which may take minutes
    result = evaluate_policy(policy, env, episodes=episodes, seed=seed, mode=mode)
    if json_out is not None:
        _write(json_out, result.write)
    if table is not None:
        add_evaluation(table, name, result)
    ms = (
        f"{result.makespan_mean:.2f} ± {result.makespan_std:.2f} s"
        if result.makespan_mean is not None and result.makespan_std is not None
        else "none finished"
    )
    console.print(
        f"{policy} on {result.env} ({mode}, {episodes} episodes): makespan {ms}, success "
        f"{result.success_rate:.2f}, invalid actions {result.invalid_action_rate:.3f}, "
        f"{result.decisions_per_second:,.0f} decisions/s",
        highlight=False,
    )
    _exit_if_failed(result.failure)


@app.command()
def compare(
    envs: Annotated[list[str], typer.Argument(help="Environment ids (mhandling/ optional).")],
    episodes: Annotated[int, typer.Option(help="Evaluation episodes per policy.")] = 20,
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder of the table and plot.")] = Path(
        "comparison"
    ),
    runs: Annotated[Path, typer.Option(help="Folder of the training runs.")] = Path("runs"),
    algo: Annotated[
        list[str] | None, typer.Option("--algo", help="Learned baseline (repeatable; default all).")
    ] = None,
    steps: Annotated[
        int | None, typer.Option(help="Budget of every training (smoke runs).")
    ] = None,
    seed: Annotated[int, typer.Option(help="Training seed.")] = 0,
    save_policies: Annotated[
        Path | None, typer.Option(help="Copy MaskablePPO and BC models to DIR/<algo>_<Env>/.")
    ] = None,
    kinematic: Annotated[
        list[str] | None,
        typer.Option(help="Also evaluate MaskablePPO and the expert in kinematic mode."),
    ] = None,
) -> None:
    """Train every baseline, evaluate them and the expert on the same seeds, write
    comparison.md, comparison.csv and comparison.png (see mhandling.baselines.compare).
    Exit 1 when the expert finished no evaluation episode on an environment, in any evaluated
    mode (a broken factory or simulator; the tables and plot are written first, why on
    stderr); baselines that finish none are rows with no success and do not change the
    status."""
    from rich.progress import MofNCompleteColumn, Progress

    from mhandling.baselines.compare import compare as run_compare
    from mhandling.baselines.compare import expert_failure
    from mhandling.baselines.config import ALGOS

    columns = (*Progress.get_default_columns()[:2], MofNCompleteColumn())
    with Progress(*columns, console=err, transient=True) as bar:
        tasks: dict[str, object] = {}

        def show(name: str, done: int, total: int) -> None:
            if name not in tasks:
                tasks[name] = bar.add_task(name, total=total)
            bar.update(tasks[name], completed=done, total=total)  # type: ignore[arg-type]

        rows = run_compare(
            envs, episodes=episodes, out=out, runs=runs, algos=tuple(algo or ALGOS),
            steps=steps, seed=seed, save_policies=save_policies, kinematic=tuple(kinematic or ()),
            log=lambda line: bar.console.print(line, highlight=False), progress=show,
        )  # fmt: skip
    console.print(f"{len(rows)} rows -> {out / 'comparison.md'}, comparison.csv, comparison.png")
    _exit_if_failed(expert_failure(rows))


def _exit_if_failed(reason: str | None) -> None:
    """With a ``reason`` (no episode finished, ...): print it on stderr as one line and exit
    with status 1, as ``run`` does when an object is not delivered."""
    if reason is not None:
        err.print(reason, highlight=False, markup=False, soft_wrap=True)
        raise typer.Exit(1)


@app.command()
def doctor(
    json_out: Annotated[
        Path | None, typer.Option("--json", help="Also write the facts as JSON.")
    ] = None,
    lock: Annotated[
        Path | None,
        typer.Option(
            "--lock",
            help="Lock file (pip constraints) to compare with; default: the bundled "
            "scripts/constraints.txt.",
        ),
    ] = None,
) -> None:
    """Print Python, mhandling and the scientific stack's versions against the supported
    ranges and the lock file, the OpenGL settings and whether EGL rendering works; exit 0
    when all is well, 1 on a warning (see mhandling.doctor)."""
    from mhandling.doctor import collect, print_report
    from mhandling.io.resources import lock_file

    report = collect(lock if lock is not None else lock_file())
    print_report(report, console)
    if json_out is not None:
        _write(json_out, report.write)
        console.print(f"doctor -> {json_out}", highlight=False, soft_wrap=True)
    if report.exit_status:
        raise typer.Exit(report.exit_status)


def _scene_model(scenario: Scenario) -> object:
    from mhandling.sim.scene.builder import build_scene

    return build_scene(scenario).model


def _write(path: Path, writer: object) -> None:
    """Run ``writer(path)``, reporting an unwritable path as bad input."""
    try:
        writer(path)  # type: ignore[operator]
    except OSError as exc:
        raise PlanningError(f"{path}: cannot write ({exc.strerror})") from None


def main() -> None:
    """Entry point: typed errors become one line on stderr and exit status 2 (1 for a plan
    that a planner's self-check rejects); usage errors are reported by the command-line
    parser, also with status 2."""
    try:
        app()
    except InvalidPlanError as exc:  # a planner's own bug, not bad input: like validate's exit 1
        err.print(f"error: {exc}", highlight=False, markup=False, soft_wrap=True)
        sys.exit(1)
    except MhandlingError as exc:
        err.print(f"error: {exc}", highlight=False, markup=False, soft_wrap=True)
        sys.exit(2)
    except Exception as exc:  # Gymnasium's own errors (an unknown id) are bad input too
        from gymnasium.error import Error as GymError

        if not isinstance(exc, GymError):
            raise
        err.print(f"error: {exc}", highlight=False, markup=False, soft_wrap=True)
        sys.exit(2)


if __name__ == "__main__":
    main()
