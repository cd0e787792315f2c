"""``mhandling bench honesty``: perturbed scenarios, waits read from events, the targets judged
on rows, and one quick run through the command line."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from mhandling.bench.honesty import (
    FIG8,
    FIG8_ONE_MOBILE,
    PERTURBED_FIELDS,
    SPREAD,
    Case,
    cases,
    longest_wait,
    perturbed,
    run_case,
    targets,
)
from mhandling.cli import app
from mhandling.io.resources import bundled_scenarios
from mhandling.io.scenario import Scenario, load_scenario
from tests.test_cli_output import cli


def load_bundled(name: str) -> Scenario:
    return load_scenario(bundled_scenarios()[name])


def test_perturbed_scales_each_field_within_the_spread_and_is_seeded() -> None:
    sc = load_bundled("two_arms_two_mobiles")
    a, b, again = perturbed(sc, 1), perturbed(sc, 2), perturbed(sc, 1)
    assert a == again
    assert a != b
    for old, new in zip(sc.end_effectors, a.end_effectors, strict=True):
        assert new.name == old.name and new.reach == old.reach and new.base == old.base
        for f in PERTURBED_FIELDS:
            x, y = getattr(old, f), getattr(new, f)
            assert (1 - SPREAD) * x - 1e-12 <= y <= (1 + SPREAD) * x + 1e-12
    speeds = [(o.speed, n.speed) for o, n in zip(sc.end_effectors, a.end_effectors, strict=True)]
    assert all(x != y for x, y in speeds if x > 0), "every positive speed changes"
    assert a.objects == sc.objects and a.workspaces == sc.workspaces


def test_cases_cover_modes_seeds_and_perturbations() -> None:
    sc = load_bundled("dual_arm_table")
    out = cases({"dual_arm_table": sc}, ("kinematic", "physics"), range(3), 2)
    plain = [c for c in out if c.perturbation is None]
    assert {(c.mode, c.seed) for c in plain} == {
        (m, s) for m in ("kinematic", "physics") for s in range(3)
    }
    shaken = [c for c in out if c.perturbation is not None]
    assert len(shaken) == 2 and all(c.mode == "kinematic" for c in shaken)
    assert shaken[0].scenario != shaken[1].scenario != sc


def test_longest_wait_runs_from_a_wait_to_the_start_or_the_end() -> None:
    events = [
        {"t": 1.0, "text": "wait move M1 o1 -> ws: the goal is taken"},
        {"t": 1.0, "text": "start grasp KL o2"},
        {"t": 4.5, "text": "start move M1 o1 -> ws"},
        {"t": 5.0, "text": "wait move M2 o3 -> ws2: the goal is taken"},
        {"t": 9.0, "text": "start ungrasp KR o2"},
    ]
    assert longest_wait(events) == pytest.approx(4.0)  # M2 never started: to the last event
    assert longest_wait(events[:3]) == pytest.approx(3.5)
    assert longest_wait([]) == 0.0


def _row(scenario: str, executed: float, planned: float, **kw: Any) -> dict[str, Any]:
    row = {
        "scenario": scenario,
        "mode": "kinematic",
        "seed": 0,
        "perturbation": None,
        "planned": planned,
        "executed": executed,
        "ratio": executed / planned,
        "delivered": 3,
        "objects": 3,
        "collisions": 0,
        "longest_wait": 0.0,
    }
    row.update(kw)
    return row


def test_targets_are_judged_on_the_worst_run() -> None:
    rows = [
        _row(FIG8, 45.0, 42.0),
        _row(FIG8, 46.0, 42.0, seed=1, collisions=1),
        _row(FIG8_ONE_MOBILE, 60.0, 58.0),
        _row(FIG8, 44.0, 41.0, perturbation=1000, longest_wait=120.0),
    ]
    judged = {t.name: t for t in targets(rows, wait_limit=120.0)}
    ratio = judged["executed/planned, kinematic"]
    assert ratio.met is True and "seed 1" in ratio.measured  # 46 / 42 = 1.095, the worst
    assert judged["executed/planned, physics"].met is None
    assert judged["Fig. 8 run (kinematic)"].met is True  # 45.0 <= 49.3
    assert judged["two mobile robots / one"].met is True  # 45 / 60 = 0.75
    assert judged["clean runs, kinematic"].met is False
    assert f"{FIG8}@1" in judged["clean runs, kinematic"].measured
    assert judged["perturbed ±20%"].met is False  # a 120 s wait is a deadlock


def test_a_ratio_above_the_target_is_missed() -> None:
    rows = [_row(FIG8, 50.0, 40.0), _row(FIG8_ONE_MOBILE, 55.0, 50.0)]
    judged = {t.name: t for t in targets(rows, wait_limit=120.0)}
    assert judged["executed/planned, kinematic"].met is False
    assert "1.25" in judged["executed/planned, kinematic"].measured
    assert judged["Fig. 8 run (kinematic)"].met is False  # 50 > 49.3
    assert judged["two mobile robots / one"].met is False  # 50 / 55 = 0.91


def test_run_case_reports_an_executed_run() -> None:
    sc = load_bundled("dual_arm_table")
    row = run_case(Case("dual_arm_table", sc, "kinematic", 0))
    assert row["objects"] == 3 and row["delivered"] == 3 and row["collisions"] == 0
    assert row["executed"] > 0 and row["ratio"] == pytest.approx(row["executed"] / row["planned"])


def test_cli_quick_writes_rows_and_targets(tmp_path: Path) -> None:
    out = tmp_path / "honesty.json"
    args = ["bench", "honesty", "dual_arm_table", "--quick", "--perturb", "0", "--jobs", "1"]
    result = CliRunner().invoke(app, [*args, "--json", str(out)])
    assert result.exit_code == 0, result.output
    assert "Targets of issue 15" in result.output
    body = json.loads(out.read_text())
    assert [r["scenario"] for r in body["rows"]] == ["dual_arm_table"]
    assert {t["name"] for t in body["targets"]} >= {
        "executed/planned, kinematic",
        "clean runs, kinematic",
    }


def test_cli_refuses_an_unknown_mode() -> None:
    result = cli(["bench", "honesty", "dual_arm_table", "--mode", "abstract"])
    assert result.returncode == 2
    assert "--mode" in result.stderr and "abstract" in result.stderr
    assert "Traceback" not in result.stderr
