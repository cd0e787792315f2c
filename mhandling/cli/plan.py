"""Planning commands: ``scenarios``, ``graph``, ``compile``, ``plan``, ``validate``, ``gantt``."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.markup import escape
from rich.table import Table

from mhandling.cli.common import (
    InputArg,
    PlannerOpt,
    TimingOpt,
    check_choice,
    console,
    scenario_of,
    write,
)
from mhandling.errors import PlanningError
from mhandling.options import QUEUE_PLANNERS, Backend, Durations, Order, Planner, Timing

if TYPE_CHECKING:
    from mhandling.plans.plan import Plan


def scenarios() -> None:
    """List the bundled scenarios, one name a line."""
    from mhandling.io.resources import bundled_scenarios

    for name in bundled_scenarios():
        print(name)


def graph(
    input: InputArg,
    json_out: Annotated[Path, typer.Option("--json", help="Where to write the domain JSON.")],
) -> None:
    """Write the planning domain (end-effectors, workspaces, each object's graph) as JSON."""
    from mhandling.io import jsonout
    from mhandling.io.inputs import load_input

    loaded = load_input(input)
    text = jsonout.dumps(loaded.domain.to_json(), loaded.source)
    write(json_out, lambda p: p.write_text(text))
    arcs = sum(len(o.arcs) for o in loaded.domain.objects)
    console.print(  # plain text: the highlighter is quadratic in a long name
        f"{loaded.domain.scenario}: {len(loaded.domain.end_effectors)} end-effectors, "
        f"{len(loaded.domain.workspaces)} workspaces, {len(loaded.domain.objects)} objects, "
        f"{arcs} arcs -> {json_out}",
        highlight=False,
        markup=False,
    )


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
    write(output, lambda p: compile_scenario(scenario, p))
    console.print(f"{scenario.name} -> {output}", highlight=False, markup=False)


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
    durations: Annotated[
        str,
        typer.Option(
            "--durations",
            help="nominal (the scenario's speeds and handling times, the paper's; default) or "
            "motion (the timed motions of each arc in the scenario's MuJoCo scene, computed "
            "once and cached; needs a scenario, implies --kinematics).",
        ),
    ] = "nominal",
) -> None:
    """Plan the queue of objects; print a summary, the lower bound and the command list."""
    import time

    from mhandling.io.inputs import load_input
    from mhandling.planning.order import check_limits
    from mhandling.planning.solve import solve
    from mhandling.plans.commands import describe
    from mhandling.plans.validate import checked_json

    check_choice(planner, Planner, "--planner")
    check_choice(order, Order, "--order")
    check_choice(timing, Timing, "--timing")
    check_choice(backend, Backend, "--backend")
    check_choice(durations, Durations, "--durations")
    check_limits(1.0 if time_limit is None else time_limit, 1 if workers is None else workers)
    if planner == "cpsat" and kinematics:
        raise PlanningError("--kinematics: the cpsat planner cannot use the kinematic check")
    if planner == "cpsat" and durations == Durations.MOTION:
        raise PlanningError(
            "--durations motion plans with the kinematic check, which the cpsat planner cannot use"
        )
    # motion durations exist for the arcs the robots can realise: the others must be checked
    kinematics = kinematics or durations == Durations.MOTION
    if planner == "cpsat" and order != "fifo":
        raise PlanningError("--order applies to the sipp and paper planners, not to cpsat")
    loaded = load_input(input)
    domain = loaded.domain
    t0 = time.perf_counter()
    status = f"planning with {planner}, order {order}"
    if kinematics:
        status = "building the scene and checking arcs with inverse kinematics"
    if durations == Durations.MOTION:
        status = "building the scene and timing the motions of the arcs (once per scene)"
    with console.status(status):
        checker = None
        if kinematics:
            from mhandling.sim.grasp.checker import make_checker
            from mhandling.sim.scene.builder import build_scene

            scene = build_scene(scenario_of(input))
            checker = make_checker(scene)
            if durations == Durations.MOTION:
                from mhandling.sim.durations import motion_domain

                domain = motion_domain(scene, domain, checker=checker)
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
    rejected = checker.rejected_arcs() if checker is not None else {}
    text = checked_json(result, domain, loaded.source, rejected)  # refused before any output
    if checker is not None:
        for rejection in checker.rejections:
            console.print(str(rejection), highlight=False, markup=False, soft_wrap=True)
    how = planner if planner == "cpsat" else f"{planner}, order {order}"
    console.print(plan_table(result, domain.scenario, how))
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
        write(json_out, lambda p: p.write_text(text))
        console.print(f"plan -> {json_out}")


def plan_table(result: Plan, scenario: str, how: str) -> Table:
    """The objects of a plan of ``scenario`` by planner ``how`` as a rich table (times [s])."""
    # names and reasons are data, not markup: "[/x]" in a name must not break the table
    table = Table(title=f"{escape(scenario)}: planner {how}, makespan {result.makespan:.3f} s")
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
    return table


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
    from mhandling.planning.solve import solve
    from mhandling.plans.gantt import gantt_chart
    from mhandling.plans.plan import load_plan_json

    if domain is not None:
        dom = load_input(domain).domain
        result = load_plan_json(input)
    else:
        check_choice(planner, Planner, "--planner", QUEUE_PLANNERS)
        check_choice(timing, Timing, "--timing")
        dom = load_input(input).domain
        result = solve(dom, planner, timing=timing, annotate=False)
    write(output, lambda p: gantt_chart(result, dom, p))
    console.print(f"Gantt chart -> {output}")
