"""`mhandling plan` with --planner cpsat, --order, --time-limit and --workers; the lower bound
and gap it prints and writes; bad options end with one line and exit status 2."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mhandling.planning.generate import line_factory
from mhandling.planning.order import BEST_MAX
from tests.test_bad_input import run


@pytest.mark.parametrize(
    "options",
    [["--order", "search", "--time-limit", "0.2"], ["--planner", "cpsat", "--time-limit", "5"]],
)
def test_plan_reports_bound_and_gap_and_writes_them(
    options: list[str],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    out_file = tmp_path / "plan.json"
    code, out, _ = run(
        ["plan", "two_arms_two_mobiles", "-q", "--json", str(out_file), *options],
        capsys,
        monkeypatch,
    )
    assert code == 0
    assert "lower bound" in out and "gap" in out
    data = json.loads(out_file.read_text())
    assert 0 < data["lower_bound"] <= data["makespan"] + 1e-9
    assert data["gap"] == pytest.approx(data["makespan"] / data["lower_bound"] - 1, abs=1e-5)
    code, out, _ = run(
        ["validate", str(out_file), "--domain", "two_arms_two_mobiles"], capsys, monkeypatch
    )
    assert code == 0 and out.startswith("valid")


def test_cpsat_reaches_its_bound_on_fig8(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    out_file = tmp_path / "plan.json"
    code, out, _ = run(
        ["plan", "two_arms_two_mobiles", "-q", "--planner", "cpsat", "--json", str(out_file)],
        capsys,
        monkeypatch,
    )
    data = json.loads(out_file.read_text())
    assert code == 0 and "optimal" in out
    assert data["optimal"] and data["gap"] == 0 and data["lower_bound_source"] == "CP-SAT"


@pytest.mark.parametrize(
    ("options", "fragment"),
    [
        (["--order", "lifo"], "--order: unknown order 'lifo'"),
        (["--planner", "gurobi"], "--planner: unknown planner 'gurobi'"),
        (["--planner", "cpsat", "--order", "best"], "--order applies to the sipp and paper"),
        (["--planner", "cpsat", "--kinematics"], "cannot use the kinematic check"),
        (["--order", "search", "--time-limit", "0"], "time limit must be a positive"),
        (["--order", "search", "--time-limit", "inf"], "time limit must be a positive"),
        (["--order", "search", "--workers", "0"], "workers must be at least 1"),
    ],
)
def test_bad_options_exit_2_with_one_line(
    options: list[str],
    fragment: str,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    code, out, err = run(["plan", "two_arms_two_mobiles", "-q", *options], capsys, monkeypatch)
    assert code == 2
    assert fragment in err and err.startswith("error: ") and err.count("\n") == 1
    assert "Traceback" not in err + out


def test_best_order_on_a_long_queue_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "long.json"
    line_factory(2, 1, BEST_MAX + 3, seed=0).dump(path)
    code, _, err = run(["plan", str(path), "-q", "--order", "best"], capsys, monkeypatch)
    assert code == 2 and "use --order search" in err


def test_bench_quality_prints_its_table(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    code, out, _ = run(
        ["bench", "quality", "--quick", "--search-time", "0.1", "--cpsat-time", "1"],
        capsys,
        monkeypatch,
    )
    assert code == 0
    assert "plan quality" in out and "2-1-4/0" in out and "mean" in out
