"""The JSON formats, the scenario files and the configuration database agree with each other."""

from __future__ import annotations

import json
import math
import sqlite3
import sys
from pathlib import Path

import jsonschema
import pytest

from mhandling.cli.app import main
from mhandling.io.database import compile_scenario, load_domain_db
from mhandling.io.inputs import load_input
from mhandling.io.resources import bundled_scenarios, data_dir
from mhandling.io.scenario import load_scenario
from mhandling.planning.domain import load_domain_json
from mhandling.planning.planner import plan_domain
from mhandling.plans.validate import validate_plan
from tests.conftest import EXAMPLES

SCHEMAS = data_dir("schemas")


def schema(name: str) -> dict:
    s = json.loads((SCHEMAS / name).read_text())
    jsonschema.Draft202012Validator.check_schema(s)
    return s


def test_examples_follow_the_schemas() -> None:
    jsonschema.validate(
        json.loads((EXAMPLES / "domain.json").read_text()), schema("domain.schema.json")
    )
    for name in ("plan-valid.json", "plan-invalid.json"):
        jsonschema.validate(json.loads((EXAMPLES / name).read_text()), schema("plan.schema.json"))


@pytest.mark.parametrize("name", sorted(bundled_scenarios()))
def test_our_domains_and_plans_follow_the_schemas(name: str) -> None:
    domain = load_input(name).domain
    jsonschema.validate(domain.to_json(), schema("domain.schema.json"))
    jsonschema.validate(plan_domain(domain).to_json(), schema("plan.schema.json"))


@pytest.mark.parametrize(
    ("planner", "order"), [("sipp", "fifo"), ("sipp", "search"), ("cpsat", "fifo")]
)
def test_solved_plans_with_their_bound_follow_the_schema(planner: str, order: str) -> None:
    from mhandling.planning.solve import solve

    domain = load_input("two_arms_two_mobiles").domain
    plan = solve(domain, planner=planner, order=order, time_limit=1.0).to_json()
    jsonschema.validate(plan, schema("plan.schema.json"))
    assert {"lower_bound", "lower_bound_source", "gap"} <= set(plan)
    assert set(plan) <= set(schema("plan.schema.json")["properties"])  # every field documented
    bad = {**plan, "gap": -0.5}
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, schema("plan.schema.json"))


@pytest.mark.parametrize("name", sorted(bundled_scenarios()))
def test_database_and_domain_json_round_trips(name: str, tmp_path: Path) -> None:
    scenario = load_scenario(bundled_scenarios()[name])
    db = compile_scenario(scenario, tmp_path / f"{name}.db")
    from_db = load_domain_db(db)
    assert from_db == load_input(name).domain
    (tmp_path / "d.json").write_text(json.dumps(from_db.to_json()))
    from_json = load_domain_json(tmp_path / "d.json")
    assert from_json == from_db
    assert plan_domain(from_json).to_json() == plan_domain(from_db).to_json()


def test_database_tables_hold_the_planning_facts(tmp_path: Path) -> None:
    db = compile_scenario(load_scenario(bundled_scenarios()["simple_factory"]), tmp_path / "f.db")
    con = sqlite3.connect(db)
    movable = dict(con.execute("SELECT name, movable FROM end_effectors"))
    assert movable == {"table": 0, "arm1": 1, "mobile": 1, "arm2": 1}
    reach = {}
    for ee, ws in con.execute("SELECT ee, workspace FROM reachability"):
        reach.setdefault(ee, set()).add(ws)
    # the original framework's simple factory
    assert reach == {
        "arm1": {"ws1", "ws2"},
        "arm2": {"ws4", "ws5"},
        "mobile": {"ws2", "ws3", "ws4"},
        "table": {"ws1", "ws5"},
    }
    assert ("ws2", "ws3") not in set(con.execute("SELECT a, b FROM adjacency"))  # 0.6 m apart
    transitions = con.execute(
        "SELECT COUNT(*) FROM grasp_transitions WHERE from_ee = 'table' AND to_ee = 'mobile'"
    ).fetchone()[0]
    assert transitions == 0  # two passive end-effectors cannot hand an object over
    con.close()


def test_a_new_end_effector_is_data_not_code(tmp_path: Path) -> None:
    """Add a second mobile robot to the simple factory by editing the scenario only."""
    import yaml

    data = yaml.safe_load(bundled_scenarios()["simple_factory"].read_text())
    data["objects"] += [dict(o, name=o["name"] + "_2") for o in data["objects"]]
    (tmp_path / "one.yaml").write_text(yaml.safe_dump(data))
    twin = dict(next(e for e in data["end_effectors"] if e["name"] == "mobile"), name="mobile2")
    data["end_effectors"].append(twin)
    for ws in data["workspaces"]:
        if "mobile" in ws["reached_by"]:
            ws["reached_by"].append("mobile2")
    (tmp_path / "two.yaml").write_text(yaml.safe_dump(data))
    one = plan_domain(load_input(str(tmp_path / "one.yaml")).domain)
    two_domain = load_input(str(tmp_path / "two.yaml")).domain
    two = plan_domain(two_domain)
    assert validate_plan(two, two_domain) == []
    assert "mobile2" in {s.target.ee for o in two.objects for s in o.steps}
    assert two.makespan < one.makespan


def test_dual_arm_table_workspaces_are_derived_as_in_fig3() -> None:
    scenario = load_scenario(bundled_scenarios()["dual_arm_table"])
    reached = {w.name: set(w.reached_by) for w in scenario.workspaces}
    assert reached == {
        "w1": {"table", "right_arm"},
        "w2": {"table", "right_arm", "left_arm"},
        "w3": {"table", "left_arm"},
    }
    assert all(w.derived for w in scenario.workspaces)
    domain = load_input("dual_arm_table").domain
    flipped = plan_domain(domain).object("cylinder_flipped")
    assert flipped.steps[-1].target.grasp == "flipped"
    assert "side" in {s.target.grasp for s in flipped.steps}  # turned over through a side grasp


def run(
    args: list[str], capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> tuple[int, str]:
    monkeypatch.setattr(sys, "argv", ["mhandling", *args])
    try:
        main()
        code = 0
    except SystemExit as exc:
        code = int(exc.code or 0)
    return code, capsys.readouterr().out


def test_cli_commands_write_what_they_promise(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    code, out = run(["scenarios"], capsys, monkeypatch)
    assert code == 0 and out.split() == sorted(bundled_scenarios())
    code, _ = run(
        ["graph", "two_arms_two_mobiles", "--json", str(tmp_path / "d.json")], capsys, monkeypatch
    )
    assert code == 0
    jsonschema.validate(json.loads((tmp_path / "d.json").read_text()), schema("domain.schema.json"))
    code, _ = run(["compile", "assembly", "-o", str(tmp_path / "a.db")], capsys, monkeypatch)
    assert code == 0 and load_domain_db(tmp_path / "a.db").scenario == "assembly"
    for source in ("two_arms_two_mobiles", str(tmp_path / "d.json"), str(tmp_path / "a.db")):
        code, out = run(
            ["plan", source, "--json", str(tmp_path / "p.json"), "--planner", "paper"],
            capsys,
            monkeypatch,
        )
        assert code == 0 and "skipped 0" in out
        code, out = run(
            ["validate", str(tmp_path / "p.json"), "--domain", source], capsys, monkeypatch
        )
        assert code == 0 and out.startswith("valid:")
    code, out = run(["plan", "two_arms_two_mobiles"], capsys, monkeypatch)
    assert " 19) " in out and " 20) " not in out
    assert "grasp object1 using M1, ungrasp object1 from KL" in out


# ----------------------------------------------------------------- strict, valid outputs


def _scaled(tmp_path: Path, key: str, value: float, first_only: bool = True) -> Path:
    """two_arms_two_mobiles with ``key`` of the first end-effector that has it (or of every
    one) set to ``value``."""
    import yaml

    data = yaml.safe_load(bundled_scenarios()["two_arms_two_mobiles"].read_text())
    for ee in data["end_effectors"]:
        if key in ee:
            ee[key] = value
            if first_only:
                break
    path = tmp_path / f"{key}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize(
    ("key", "value", "first_only"),
    [
        # an infinite lower bound (a NaN gap) used to be written as Infinity and NaN
        ("move_overhead", 1.0e308, True),
        # 2e20 s handlings: 2e20 + 1 == 2e20, steps lasted 0 s once planned and written
        ("handling_time", 1.0e20, True),
        # every travel overflows: objects were skipped although their graph has a path
        ("move_overhead", 1.0e308, False),
    ],
)
def test_durations_a_plan_file_cannot_hold_are_refused_and_nothing_is_written(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    key: str,
    value: float,
    first_only: bool,
) -> None:
    """The input's limits refuse them first (the entry named), before any plan is made."""
    from tests.test_bad_input import expect_error

    source = _scaled(tmp_path, key, value, first_only)
    out = tmp_path / "plan.json"
    expect_error(
        ["plan", str(source), "--json", str(out)],
        [f"error: {source}: end_effectors[", f"].{key}: ", "beyond the limit"],
        capsys,
        monkeypatch,
    )
    assert not out.exists()


@pytest.mark.parametrize(
    ("extra", "problem"),
    [(1.0e20, "beyond the limit"), (math.inf, "plan: ")],
)
def test_a_plan_its_json_cannot_hold_is_refused_on_its_own(extra: float, problem: str) -> None:
    """Without the input's limits (a domain made in code), the output check alone refuses a
    plan whose times are not finite or too large for the plan format's microsecond."""
    import dataclasses

    from mhandling.errors import OutputError
    from mhandling.plans.validate import checked_json

    domain = load_input("two_arms_two_mobiles").domain
    huge = dataclasses.replace(
        domain,
        objects=tuple(
            dataclasses.replace(
                o, arcs=tuple(dataclasses.replace(a, duration=a.duration + extra) for a in o.arcs)
            )
            for o in domain.objects
        ),
    )
    with pytest.raises(OutputError, match=problem) as exc:
        checked_json(plan_domain(huge), huge, "made-in-code")
    assert str(exc.value).startswith("made-in-code: ") and "not written" in str(exc.value)


def test_plan_files_are_strict_json_checked_as_read_back(tmp_path: Path) -> None:
    import dataclasses
    import math

    from mhandling.errors import OutputError
    from mhandling.io import jsonout
    from mhandling.plans.validate import checked_json

    domain = load_input("two_arms_two_mobiles").domain
    plan = plan_domain(domain)
    text = checked_json(plan, domain, "two_arms_two_mobiles")
    assert text == json.dumps(plan.to_json(), indent=1) + "\n"  # valid plans: as before
    plan.dump(tmp_path / "p.json")
    assert (tmp_path / "p.json").read_text() == text
    # a time that is not finite, or a bound that is not, names its entry
    op = plan.objects[1]
    last = dataclasses.replace(op.steps[-1], end=math.inf)
    broken = dataclasses.replace(
        plan, objects=(plan.objects[0], dataclasses.replace(op, steps=(*op.steps[:-1], last)))
    )
    with pytest.raises(OutputError) as info:
        checked_json(broken, domain, "src.yaml")
    assert str(info.value) == (
        f"src.yaml: objects[1] (object2).steps[{len(op.steps) - 1}].end: time inf is not a "
        "finite number; not written"
    )
    nan_gap = dataclasses.replace(plan, extra={**plan.extra, "gap": math.nan})
    with pytest.raises(OutputError, match=r"^src\.yaml: gap: nan is not a finite number"):
        checked_json(nan_gap, domain, "src.yaml")
    with pytest.raises(OutputError, match=r"p2\.json: gap: nan"):
        nan_gap.dump(tmp_path / "p2.json")
    assert not (tmp_path / "p2.json").exists()
    with pytest.raises(OutputError, match=r"^x: a\[1\]\.b: -inf is not a finite number"):
        jsonout.dumps({"a": [1.0, {"b": -math.inf}]}, "x")
    # an invalid plan is not written either (here: a step cut short)
    first = plan.objects[0]
    short = dataclasses.replace(first.steps[0], end=first.steps[0].end - 0.5)
    cut = dataclasses.replace(
        plan,
        objects=(dataclasses.replace(first, steps=(short, *first.steps[1:])), *plan.objects[1:]),
    )
    with pytest.raises(OutputError, match=r"^src\.yaml: plan: the plan would be invalid: object1"):
        checked_json(cut, domain, "src.yaml")
