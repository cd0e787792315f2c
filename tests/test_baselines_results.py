"""The committed comparison: ``mhandling evaluate`` on the committed MaskablePPO and behaviour
cloning policies reproduces the committed table's makespans within its stated spread."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from mhandling.baselines.compare import SAVED_ALGOS, read_table
from mhandling.cli.app import main

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "baselines" / "results"
POLICIES = ROOT / "baselines" / "policies"
ENVS = ("TwoArmsOneMobile-v0", "TwoArmsTwoMobiles-v0", "SimpleFactory-v0", "RandomFactory-v0")
ROWS = [r for r in read_table(RESULTS / "comparison.csv") if r["mode"] == "abstract"]


def test_the_table_covers_every_policy_of_the_four_factories() -> None:
    for env in ENVS:
        policies = {r["policy"] for r in ROWS if r["env"] == env}
        assert {"expert", "greedy", "random", "maskable_ppo", "ppo", "dqn", "bc"} <= policies
        for algo in SAVED_ALGOS:
            assert (POLICIES / f"{algo}_{env}" / "model.zip").is_file()
            assert (POLICIES / f"{algo}_{env}" / "model.zip").stat().st_size < 1_000_000
    targets = {r["env"]: r["target"] for r in ROWS if r["policy"] == "maskable_ppo"}
    assert targets["RandomFactory-v0"] == "generalization (no target)"
    assert all(
        t.startswith(("met", "missed")) for e, t in targets.items() if e != "RandomFactory-v0"
    )


def _param(row: dict[str, str]) -> object:
    """A row as a test case; random factories (20 episodes, many of 800 decisions) are slow."""
    marks = [pytest.mark.slow] if row["env"] == "RandomFactory-v0" else []
    return pytest.param(row, marks=marks, id=f"{row['policy']}-{row['env']}")


@pytest.mark.parametrize("row", [_param(r) for r in ROWS if r["policy"] in SAVED_ALGOS])
def test_committed_policy_reproduces_the_table(
    row: dict[str, str],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    env, algo = row["env"], row["policy"]
    stated = json.loads((RESULTS / "evaluations" / env / f"{algo}.json").read_text())
    out = tmp_path / "eval.json"
    args = ["mhandling", "evaluate", str(POLICIES / f"{algo}_{env}"), env]
    args += ["--episodes", str(stated["episodes"]), "--json", str(out)]
    monkeypatch.setattr(sys, "argv", args)
    with pytest.raises(SystemExit) as exc:
        main()
    finished = float(row["success_rate"]) > 0  # else: exit 1, the JSON written all the same
    assert int(exc.value.code or 0) == (0 if finished else 1), capsys.readouterr().err
    got = json.loads(out.read_text())
    assert got["seed"] == stated["seed"]
    assert got["success_rate"] == pytest.approx(float(row["success_rate"]), abs=0.005)
    if not row["makespan_mean"]:
        assert got["makespan_mean"] is None
        return
    spread = float(row["makespan_std"]) + 0.005  # the table is rounded to 0.01 s
    assert abs(got["makespan_mean"] - float(row["makespan_mean"])) <= spread


KINEMATIC = [r for r in read_table(RESULTS / "comparison.csv") if r["mode"] == "kinematic"]


def test_the_table_has_learned_policies_evaluated_in_the_simulator() -> None:
    rows = {r["policy"]: r for r in KINEMATIC if r["env"] == "TwoArmsTwoMobiles-v0"}
    assert {"expert", "maskable_ppo"} <= set(rows)
    for row in rows.values():
        assert float(row["success_rate"]) > 0.0 and row["makespan_mean"]


@pytest.mark.parametrize("row", [_param(r) for r in KINEMATIC if r["policy"] in SAVED_ALGOS])
def test_committed_policy_reproduces_its_kinematic_episodes(row: dict[str, str]) -> None:
    # the first two of the committed episodes, in MuJoCo (a few seconds each)
    from mhandling.baselines.evaluate import evaluate

    env, algo = row["env"], row["policy"]
    stated = json.loads((RESULTS / "evaluations" / env / f"{algo}-kinematic.json").read_text())
    got = evaluate(POLICIES / f"{algo}_{env}", env, episodes=2, mode="kinematic")
    assert got.seed == stated["seed"]
    assert list(got.makespans) == pytest.approx(stated["makespans"][:2], abs=1e-6)
    spread = float(row["makespan_std"]) + 0.005
    assert all(abs(m - float(row["makespan_mean"])) <= 3 * spread for m in got.makespans)
