"""The ``bench`` sub-app: benchmarks that print their figures (the figures and tables are
made in :mod:`mhandling.bench`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from mhandling.cli.common import check_choice, console, err, scenario_of, write

bench_app = typer.Typer(no_args_is_help=True, help="Benchmarks that print their figures.")


@bench_app.command("sim")
def bench_sim_cmd(
    scenario: Annotated[
        list[str] | None, typer.Argument(help="Scenarios to measure (default: all bundled).")
    ] = None,
) -> None:
    """Build time, mj_step and mj_forward cost, and one arm collision check, per scene."""
    from mhandling.bench.sim import bench_sim, scenario_builders
    from mhandling.io.resources import bundled_scenarios

    names = scenario or list(bundled_scenarios())
    loaded = {n: scenario_of(n) for n in names}
    bench_sim(scenario_builders(loaded), console=console)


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
    from mhandling.bench.runs import bench_runs
    from mhandling.io.resources import bundled_scenarios

    bench_motion(queries=queries, seed=seed, console=console)
    names = runs or list(bundled_scenarios())
    bench_runs({n: scenario_of(n) for n in names}, seed=seed, console=console)


@bench_app.command("dispatch")
def bench_dispatch_cmd(
    scenario: Annotated[
        list[str] | None, typer.Argument(help="Scenarios (default: the bundled ones).")
    ] = None,
    mode: Annotated[str, typer.Option(help="kinematic or physics.")] = "kinematic",
    seed: Annotated[int, typer.Option()] = 0,
) -> None:
    """Executed makespans when actions start by the timeline (the default), by the paper's
    command rule and by dependencies."""
    from mhandling.bench.runs import bench_dispatch
    from mhandling.io.resources import bundled_scenarios

    names = scenario or list(bundled_scenarios())
    bench_dispatch({n: scenario_of(n) for n in names}, mode=mode, seed=seed, console=console)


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
    from mhandling.bench.env import bench_env, env_ids_of

    bench_env(env_ids_of(env) if env else None, seconds=seconds, seed=seed, console=console)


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


@bench_app.command("honesty")
def bench_honesty_cmd(
    scenario: Annotated[
        list[str] | None, typer.Argument(help="Scenarios (default: the bundled ones).")
    ] = None,
    mode: Annotated[
        list[str] | None,
        typer.Option("--mode", help="kinematic or physics (repeatable; default both)."),
    ] = None,
    seeds: Annotated[int, typer.Option(min=1, help="Motion seeds 0 .. SEEDS-1 per mode.")] = 10,
    perturb: Annotated[
        int, typer.Option(min=0, help="Perturbed variants per scenario (kinematic, seed 0).")
    ] = 3,
    jobs: Annotated[
        int | None, typer.Option(min=1, help="Processes (default: one per core).")
    ] = None,
    json_out: Annotated[
        Path | None, typer.Option("--json", help="Write the rows and targets as JSON.")
    ] = None,
    durations: Annotated[
        str, typer.Option(help="motion or nominal (as mhandling run).")
    ] = "motion",
    dispatch: Annotated[
        str, typer.Option(help="timeline, commands or dependencies (as mhandling run).")
    ] = "timeline",
    quick: Annotated[
        bool, typer.Option(help="Seed 0, kinematic mode, one perturbation (a smoke run).")
    ] = False,
) -> None:
    """Whether plans predict their runs: planned and executed makespans over motion seeds in
    both modes and over perturbed speeds, judged against the targets of issue 15."""
    import dataclasses
    import json

    from rich.progress import MofNCompleteColumn, Progress, TimeRemainingColumn

    from mhandling.bench.honesty import bench_honesty
    from mhandling.io.resources import bundled_scenarios
    from mhandling.options import RUN_MODES, Dispatch, Durations, Mode

    check_choice(durations, Durations, "--durations")
    check_choice(dispatch, Dispatch, "--dispatch")
    modes = tuple(mode or ((Mode.KINEMATIC,) if quick else RUN_MODES))
    for m in modes:
        check_choice(m, Mode, "--mode", RUN_MODES)
    names = scenario or list(bundled_scenarios())
    loaded = {n: scenario_of(n) for n in names}
    columns = (*Progress.get_default_columns()[:2], MofNCompleteColumn(), TimeRemainingColumn())
    with Progress(*columns, console=err, transient=True) as bar:
        task = bar.add_task("runs", total=None)

        def show(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        rows, judged = bench_honesty(
            loaded,
            modes=modes,
            seeds=range(1 if quick else seeds),
            perturbations=min(perturb, 1) if quick else perturb,
            jobs=jobs,
            durations=durations,
            dispatch=dispatch,
            console=console,
            progress=show,
        )
    if json_out is not None:
        body = {"rows": rows, "targets": [dataclasses.asdict(t) for t in judged]}
        write(json_out, lambda p: p.write_text(json.dumps(body, indent=1) + "\n"))
