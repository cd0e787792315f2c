"""Benchmarks of whole runs (``mhandling bench motion``, ``mhandling bench dispatch``).

:func:`bench_runs` times planning and execution of scenarios in both modes; :func:`bench_dispatch`
compares the executed makespans of the ways of starting commands. Both plan once with the
kinematic check, execute with :mod:`mhandling.pipeline`, print a rich table and return its rows.
See docs/benchmarks.md.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from rich.console import Console
from rich.table import Table

from mhandling.options import RUN_MODES, Dispatch
from mhandling.pipeline import check_mode, execute_plan, plan_with_kinematics

if TYPE_CHECKING:
    from mhandling.io.scenario import Scenario


def bench_runs(
    scenarios: Mapping[str, Scenario],
    modes: tuple[str, ...] = RUN_MODES,
    *,
    seed: int = 0,
    console: Console | None = None,
) -> list[dict[str, Any]]:
    """Time whole runs: per scenario, plan once with the kinematic check, then execute the
    plan in each mode; prints :func:`runs_table` and returns its rows.

    Each row: ``scenario``, ``mode``, ``planning`` (wall time of the planning [s], shared by
    the modes), ``wall`` (execution wall time [s], one core),
    ``simulated`` (simulated time of the run, its control steps times
    :data:`mhandling.pipeline.DT` [s]), ``ratio`` (simulated / wall), ``executed_makespan``
    [s], ``delivered`` and ``objects`` (counts; objects the planner skipped are among the
    objects) and ``collisions``. The issue's target: the kinematic run of
    ``two_arms_two_mobiles`` at least 10 times faster than real time.
    """
    from mhandling.sim.render import ensure_gl

    ensure_gl()
    rows: list[dict[str, Any]] = []
    for name, scenario in scenarios.items():
        started = time.perf_counter()
        planned = plan_with_kinematics(scenario)
        planning = time.perf_counter() - started
        for mode in modes:
            check_mode(mode)
            started = time.perf_counter()
            report = execute_plan(scenario, planned, mode, seed=seed)
            wall = time.perf_counter() - started
            simulated = report["steps"] * report["dt"]
            rows.append(
                {
                    "scenario": name,
                    "mode": mode,
                    "planning": planning,
                    "wall": wall,
                    "simulated": simulated,
                    "ratio": simulated / wall if wall > 0 else math.inf,
                    "executed_makespan": report["executed_makespan"],
                    "delivered": len(report["delivered"]),
                    "objects": sum(len(report[k]) for k in ("delivered", "undelivered", "skipped")),
                    "collisions": len(report["collisions"]),
                }
            )
    (console or Console()).print(runs_table(rows))
    return rows


def runs_table(rows: list[dict[str, Any]]) -> Table:
    """The rows of :func:`bench_runs` as a rich table (times in seconds)."""
    table = Table(title="Whole runs, one core: planning, then execution (wall and simulated)")
    table.add_column("scenario", no_wrap=True)
    table.add_column("mode", no_wrap=True)
    for col in ("plan [s]", "run [s]", "sim [s]", "sim/run", "done", "coll."):
        table.add_column(col, justify="right", no_wrap=True)
    for r in rows:
        table.add_row(
            r["scenario"],
            r["mode"],
            f"{r['planning']:.1f}",
            f"{r['wall']:.1f}",
            f"{r['simulated']:.1f}",
            f"{r['ratio']:.1f}",
            f"{r['delivered']}/{r['objects']}",
            str(r["collisions"]),
        )
    return table


def bench_dispatch(
    scenarios: Mapping[str, Scenario],
    *,
    mode: str = "kinematic",
    seed: int = 0,
    console: Console | None = None,
) -> list[dict[str, Any]]:
    """Executed makespans of the ways of starting commands: per scenario, plan once with
    the kinematic check, execute the plan with each :class:`~mhandling.options.Dispatch`
    (``"commands"``, the paper's rule; ``"dependencies"``; ``"timeline"``, the default); print
    :func:`dispatch_table` and return its rows (``scenario``, ``planned`` [s], and per dispatch
    its ``executed`` makespan [s], ``delivered`` count and ``collisions``)."""
    from mhandling.sim.render import ensure_gl

    check_mode(mode)
    ensure_gl()
    rows: list[dict[str, Any]] = []
    for name, scenario in scenarios.items():
        planned = plan_with_kinematics(scenario)
        row: dict[str, Any] = {"scenario": name, "planned": planned.plan.makespan}
        for dispatch in Dispatch:
            report = execute_plan(scenario, planned, mode, seed=seed, dispatch=dispatch)
            row[dispatch] = {
                "executed": report["executed_makespan"],
                "delivered": len(report["delivered"]),
                "objects": len(report["delivered"]) + len(report["undelivered"]),
                "collisions": len(report["collisions"]),
            }
        rows.append(row)
    (console or Console()).print(dispatch_table(rows, mode))
    return rows


def dispatch_table(rows: list[dict[str, Any]], mode: str) -> Table:
    """The rows of :func:`bench_dispatch` in ``mode`` as a rich table (makespans in seconds),
    a column per dispatch the rows hold, then the ratio of each other dispatch's executed
    makespan over that of ``commands``."""
    shown = [d for d in Dispatch if rows and all(d in r for r in rows)]
    others = [d for d in shown if d != Dispatch.COMMANDS and Dispatch.COMMANDS in shown]
    table = Table(title=f"Executed makespan \\[s] by dispatch ({mode} mode)")
    table.add_column("scenario", no_wrap=True)
    table.add_column("planned", justify="right")
    for dispatch in shown:
        table.add_column(dispatch, justify="right")
    for dispatch in others:
        table.add_column("ratio" if len(others) == 1 else f"{dispatch}/commands", justify="right")
    for r in rows:
        cells = [r["scenario"], f"{r['planned']:.1f}"]
        for dispatch in shown:
            d = r[dispatch]
            extra = "" if d["delivered"] == d["objects"] else f" ({d['delivered']}/{d['objects']})"
            extra += f" [red]{d['collisions']} coll.[/red]" if d["collisions"] else ""
            cells.append(f"{d['executed']:.1f}{extra}")
        base = r.get(Dispatch.COMMANDS, {}).get("executed", 0.0)
        for dispatch in others:
            cells.append(f"{r[dispatch]['executed'] / base:.2f}" if base > 0 else "-")
        table.add_row(*cells)
    return table
