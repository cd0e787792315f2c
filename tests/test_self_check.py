"""The planners check their own plans (``MHANDLING_CHECK_PLANS``, on for the whole test session,
or ``check=True``), and ``mhandling bench plan`` validates every plan it makes and exits 1 on
an invalid one, naming it."""

from __future__ import annotations

import dataclasses
import os

import pytest

import mhandling.planning.planner
from mhandling.bench.planning import invalid_rows, run_one
from mhandling.errors import InvalidPlanError, PlanningError
from mhandling.planning.generate import line_factory
from mhandling.planning.planner import plan_domain
from mhandling.planning.timeline import Hold
from mhandling.plans.validate import CHECK_ENV, check_plan, checking, validate_plan, violations
from tests.test_bad_input import run


@pytest.fixture
def forgetful(monkeypatch: pytest.MonkeyPatch) -> None:
    """A planner bug: an object's holds are never added, so the next ones see its robots free."""

    def no_holds(initial_ee: str, name: str, steps: object) -> list[Hold]:
        return []

    monkeypatch.setattr(mhandling.planning.planner, "holds_of", no_holds)


def test_the_test_session_checks_every_plan() -> None:
    assert os.environ[CHECK_ENV] == "1"
    assert checking()
    assert not checking(False)


@pytest.mark.parametrize(("value", "on"), [("1", True), ("yes", True), ("0", False), ("", False)])
def test_the_environment_variable_turns_the_check_on(
    value: str, on: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(CHECK_ENV, value)
    assert checking() is on
    assert checking(True) and not checking(False)


@pytest.mark.usefixtures("forgetful")
@pytest.mark.parametrize("planner", ["sipp", "paper"])
def test_a_broken_planner_raises_naming_the_rule(planner: str) -> None:
    domain = line_factory(2, 1, 6, seed=0)
    with pytest.raises(InvalidPlanError) as exc:
        plan_domain(domain, planner, timing="early")
    assert "V2" in exc.value.rules
    assert isinstance(exc.value, PlanningError)
    assert str(exc.value).startswith(f"planner {planner} made an invalid plan of {domain.scenario}")
    assert all(p.split(":")[0] in exc.value.rules for p in exc.value.problems)
    plan = plan_domain(domain, planner, timing="early", check=False)  # the keyword wins
    assert validate_plan(plan, domain)


def test_check_plan_returns_a_valid_plan_and_names_what_breaks() -> None:
    domain = line_factory(2, 1, 4, seed=1)
    plan = plan_domain(domain)
    assert check_plan(plan, domain) is plan
    first = plan.objects[0]
    # the first object alone (V0: the others are missing), each step 0.5 s too short (V1)
    short = tuple(dataclasses.replace(s, start=s.start + 0.5) for s in first.steps)
    broken = dataclasses.replace(plan, objects=(dataclasses.replace(first, steps=short),))
    found = violations(broken, domain)
    assert {v.rule for v in found} == {"V0", "V1"}
    with pytest.raises(InvalidPlanError, match=r"\(rule V0, V1\)"):
        check_plan(broken, domain)


@pytest.mark.usefixtures("forgetful")
def test_bench_rows_name_invalid_plans() -> None:
    row = run_one(2, 1, 6, "sipp", seed=3)
    assert not row.valid and row.violations[0].startswith("V2: ")
    (line,) = invalid_rows([row])
    run = "sipp on 2 arms, 1 mobiles, 0 conveyors, 6 objects, seed 3"
    assert line.startswith(f"invalid plan: {run}: V2: ")


@pytest.mark.usefixtures("forgetful")
def test_bench_plan_exits_1_naming_every_invalid_plan(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    code, out, err = run(["bench", "plan", "--quick", "--seed", "4"], capsys, monkeypatch)
    assert code == 1
    lines = [x for x in err.splitlines() if x.startswith("invalid plan: ")]
    assert len(lines) == 4  # sipp and paper on both quick factories
    assert "NO" in out


def test_bench_plan_quick_seed_4_is_valid(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Issue 13: this run printed `valid NO` for a sipp row and exited 0."""
    code, out, err = run(["bench", "plan", "--quick", "--seed", "4"], capsys, monkeypatch)
    assert code == 0, err
    assert "NO" not in out and "invalid plan" not in err


@pytest.mark.usefixtures("forgetful")
def test_plan_exits_1_when_the_self_check_rejects_the_plan(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    code, _, err = run(["plan", "two_arms_two_mobiles", "--timing", "early"], capsys, monkeypatch)
    assert code == 1
    (line,) = err.strip().splitlines()
    assert line.startswith("error: planner sipp made an invalid plan of two_arms_two_mobiles")
