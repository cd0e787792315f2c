"""The tables of the run and environment benchmarks (mhandling.bench.runs, mhandling.bench.env),
made from rows without running anything."""

from __future__ import annotations

from rich.console import Console
from rich.table import Table

from mhandling.bench.env import EnvBench, env_table
from mhandling.bench.runs import dispatch_table, runs_table


def _text(table: Table) -> str:
    console = Console(width=200, record=True, color_system=None)
    console.print(table)
    return console.export_text()


def _cells(text: str, first: str) -> list[str]:
    """The cells of the table row of ``text`` whose first cell is ``first``."""
    for line in text.splitlines():
        cells = [c.strip() for c in line.split("│")[1:-1]]
        if cells and cells[0] == first:
            return cells
    raise AssertionError(f"no row {first!r} in\n{text}")


def test_runs_table_has_a_row_per_run() -> None:
    row = {
        "scenario": "dual_arm_table",
        "mode": "kinematic",
        "planning": 1.25,
        "wall": 2.0,
        "simulated": 30.0,
        "ratio": 15.0,
        "executed_makespan": 29.9,
        "delivered": 2,
        "objects": 3,
        "collisions": 0,
    }
    text = _text(runs_table([row]))
    assert "Whole runs" in text
    assert _cells(text, "dual_arm_table") == [
        "dual_arm_table", "kinematic", "1.2", "2.0", "30.0", "15.0", "2/3", "0"
    ]  # fmt: skip


def test_dispatch_table_ratio_is_dependencies_over_commands() -> None:
    row = {
        "scenario": "s",
        "planned": 40.0,
        "commands": {"executed": 50.0, "delivered": 2, "objects": 2, "collisions": 0},
        "dependencies": {"executed": 40.0, "delivered": 1, "objects": 2, "collisions": 3},
    }
    text = _text(dispatch_table([row], "kinematic"))
    assert "by dispatch (kinematic mode)" in text
    assert _cells(text, "s") == ["s", "40.0", "50.0", "40.0 (1/2) 3 coll.", "0.80"]


def test_dispatch_table_gives_each_rule_over_the_paper_s() -> None:
    row = {
        "scenario": "s",
        "planned": 20.0,
        "commands": {"executed": 50.0, "delivered": 2, "objects": 2, "collisions": 0},
        "dependencies": {"executed": 45.0, "delivered": 2, "objects": 2, "collisions": 0},
        "timeline": {"executed": 40.0, "delivered": 2, "objects": 2, "collisions": 0},
    }
    text = _text(dispatch_table([row], "kinematic"))
    assert "dependencies/commands" in text and "timeline/commands" in text
    assert _cells(text, "s") == ["s", "20.0", "50.0", "45.0", "40.0", "0.90", "0.80"]


def test_env_table_shows_missing_kinematic_figures_as_a_dash() -> None:
    rows = [EnvBench("mhandling/X-v0", 20_000.0, 10_000.0, 12.5, None, "no scene")]
    assert _cells(_text(env_table(rows)), "X-v0") == [
        "X-v0", "20,000", "10,000", "12.50", "-", "no scene"
    ]  # fmt: skip
