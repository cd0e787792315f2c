"""Injected failures and replanning during execution (Algorithm 2;
mhandling.sim.execution.executor)."""

from __future__ import annotations

import functools
import io
import json
from pathlib import Path
from typing import Any

import pytest
import yaml
from rich.console import Console

from mhandling.cli.sim import run_command
from mhandling.envs.handling import HandlingEnv
from mhandling.errors import EnvConfigError
from mhandling.io.inputs import load_input
from mhandling.io.resources import bundled_scenarios
from mhandling.io.scenario import Scenario, scenario_from_dict
from mhandling.pipeline import plan_with_kinematics
from mhandling.plans.plan import ActionType, Plan, Step
from mhandling.sim.execution.executor import (
    POS_TOLERANCE,
    ExecutionError,
    Executor,
    RunReport,
    execute_kinematic,
)
from mhandling.sim.execution.failures import (
    FailureInjector,
    FailureRule,
    FailureRuleError,
    FailureSpecError,
    arc_text,
    check_rules,
    parse_rule,
)
from mhandling.sim.execution.retries import MOTION_RETRIES
from mhandling.sim.scene.builder import Scene
from tests.test_bad_input import expect_error


def _scenario(name: str, objects: int | None = None, **types: Any) -> Scenario:
    path = bundled_scenarios()[name]
    data = yaml.safe_load(path.read_text())
    if objects is not None:
        data["objects"] = data["objects"][:objects]
    for t, grasps in types.items():  # new grasps, for every end-effector with all the old
        old = set(data["object_types"][t]["grasps"])
        data["object_types"][t]["grasps"].update(grasps)
        for ee in data["end_effectors"]:
            if set(ee["grasps"].get(t, ())) >= old - {"bottom"}:
                ee["grasps"][t] = [*ee["grasps"][t], *grasps]
    return scenario_from_dict(data, str(path))


@functools.cache
def _planned(name: str, objects: int | None = None) -> tuple[Plan, Scene]:
    planned = plan_with_kinematics(_scenario(name, objects))
    plan, scene = planned.plan, planned.scene
    assert not plan.skipped
    return plan, scene


def _delivered_without_collision(report: RunReport) -> None:
    assert report.undelivered == ()
    assert all(r.position_error <= POS_TOLERANCE for r in report.objects.values())
    assert report.collisions == ()


# --------------------------------------------------------------------------- the rules


def test_failure_rules_parse_and_fire_as_written() -> None:
    rule = parse_rule("ee=M1,after=3,times=2")
    assert rule == FailureRule(ee="M1", after=3.0, times=2)
    assert not rule.breaks_ee and parse_rule("ee=M1,times=0").breaks_ee
    plan, _ = _planned("two_arms_two_mobiles")
    moves = [a for c in plan.commands for a in c.actions if a.type is ActionType.MOVE]
    step = plan.planned[0].steps[0]
    injector = FailureInjector([rule])
    m1 = next(a for a in moves if a.ee == "M1")
    assert injector.check(m1, step, 2.9) is None  # too early
    assert injector.check(m1, step, 3.0) is rule
    assert injector.check(m1, step, 4.0) is rule
    assert injector.check(m1, step, 5.0) is None  # fired twice already
    kl = next(a for a in moves if a.ee == "KL")
    assert FailureInjector([parse_rule("ee=M1,times=0")]).check(kl, step, 9.0) is None


def test_failure_probabilities_are_drawn_from_the_seed() -> None:
    plan, _ = _planned("two_arms_two_mobiles")
    a = plan.commands[0].actions[0]
    step = plan.planned[0].steps[0]
    rule = FailureRule(object=a.object, probability=0.5, times=0)

    def draws(seed: int) -> list[bool]:
        inj = FailureInjector([rule], seed=seed)
        return [inj.check(a, step, 0.0) is not None for _ in range(64)]

    assert draws(7) == draws(7)
    assert draws(7) != draws(8)
    assert 10 < sum(draws(7)) < 54


@pytest.mark.parametrize(
    "text, problem",
    [
        ("ee", "not key=value"),
        ("colour=red", "unknown key 'colour'"),
        ("after=3", "name an ee, an object or an arc"),
        ("ee=M1,probability=2", "probability in [0, 1]"),
        ("ee=M1,after=soon", "could not convert"),
    ],
)
def test_bad_failure_rules_are_refused_with_the_reason(text: str, problem: str) -> None:
    with pytest.raises(FailureSpecError) as info:
        parse_rule(text)
    assert problem in str(info.value) and repr(text) in str(info.value)


KL_TAKES = "table_left/bottom@left_table -> KL/top@left_table"


@pytest.mark.parametrize(
    ("text", "fragments"),
    [
        ("ee=GHOST,times=0", ["unknown end-effector 'GHOST'", "known: table_left, KL, M1, M2"]),
        ("object=nobody", ["unknown object 'nobody'", "known: object1, object2, object3"]),
        ("arc=KL/top@left_table->M1/bottom@nowhere", ["unknown arc", "written like"]),
        (f"object=object1,arc={KL_TAKES.replace('KL/top', 'KR/top')}", ["object1's graph"]),
        ("ee=table_left,times=0", ["'table_left' is not movable", "movable: KL, M1, M2, KR"]),
        (f"ee=M2,arc={KL_TAKES}", [f"M2 makes no motion for arc '{KL_TAKES}'", "never fires"]),
    ],
)
def test_failure_rules_that_can_never_fire_are_refused_with_the_known_names(
    text: str, fragments: list[str]
) -> None:
    domain = load_input("two_arms_two_mobiles").domain
    rule = parse_rule(text)
    with pytest.raises(FailureRuleError) as info:
        check_rules([rule], domain)
    assert str(info.value).startswith(f"failure rule {str(rule)!r}: ")
    for fragment in fragments:
        assert fragment in str(info.value)
    assert isinstance(info.value, FailureSpecError)


def test_failure_rules_that_can_fire_are_accepted_and_executors_check_them() -> None:
    domain = load_input("two_arms_two_mobiles").domain
    fine = ["ee=M1,times=0", "object=object2,probability=0.5,times=0", f"arc={KL_TAKES}"]
    check_rules([parse_rule(t) for t in [*fine, "ee=KR,object=object1"]], domain)
    _, scene = _planned("two_arms_two_mobiles")
    with pytest.raises(FailureRuleError, match="unknown object 'nobody'"):
        Executor(scene, failures=iter([FailureRule(object="nobody", times=0)]))


def test_the_run_command_and_the_environments_refuse_a_rule_that_never_fires(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    expect_error(
        ["run", "two_arms_two_mobiles", "--fail", "ee=GHOST,times=0"],
        ["error: failure rule 'ee=GHOST,after=0,times=0': unknown end-effector 'GHOST'"],
        capsys,
        monkeypatch,
    )
    with pytest.raises(EnvConfigError, match=r"failures: failure rule 'object=nobody.*known: "):
        HandlingEnv("dual_arm_table", mode="kinematic", failures=["object=nobody"])


def test_the_run_command_refuses_a_bad_failure_rule_with_status_2(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    expect_error(
        ["run", "two_arms_two_mobiles", "--fail", "ee=M1,times=-1"],
        ["failure rule 'ee=M1,times=-1'", "times must be >= 0"],
        capsys,
        monkeypatch,
    )


# --------------------------------------------------------------------------- replanning


def test_a_failed_arc_is_replanned_locally_with_another_grasp() -> None:
    # object1 of Fig. 7 alone; its cylinders get a second grasp name for the top face
    # ("crown"), the same geometry as "top": when KL's take with "top" fails, the local replan
    # keeps the end-effectors (KL, M1, KR, the tables) and takes the object with "crown"
    sc = _scenario("two_arms_one_mobile", 1, cylinder={"crown": ["top"]})
    planned = plan_with_kinematics(sc)
    plan, scene = planned.plan, planned.scene
    first = plan.planned[0].steps[0]
    assert first.target.ee == "KL"
    rule = FailureRule(arc=arc_text(first), times=0)  # persistent: every retry fails too
    ex = Executor(scene, failures=[rule])
    report = ex.execute(plan)
    _delivered_without_collision(report)
    (replan,) = report.replans
    assert (replan.kind, replan.object, replan.ok) == ("local", "object1", True)
    assert "injected failure" in replan.cause
    taken = ex.executed["object1"][0]
    assert (taken.source, taken.target.ee) == (first.source, "KL")
    assert taken.target.grasp != first.target.grasp
    used = {s.source.ee for s in ex.executed["object1"]} | {
        s.target.ee for s in ex.executed["object1"]
    }
    assert used <= {s.source.ee for s in plan.planned[0].steps} | {"table_right"}


def test_a_transient_failure_is_retried_and_loses_no_object() -> None:
    # object1's first motion fails once: retried at once with another seed, it goes on; on
    # main the failed arc was removed for good and neither replan found a path for object1
    plan, scene = _planned("two_arms_two_mobiles")
    report = execute_kinematic(scene, plan, failures=[parse_rule("object=object1,times=1")])
    _delivered_without_collision(report)
    assert report.replans == ()
    (failure,) = report.failures
    assert (failure.kind, failure.object, failure.ee) == ("transient", "object1", "KL")
    assert "injected failure" in failure.causes[0] and failure.attempts >= 2


def test_a_failure_that_persists_over_the_retries_is_replanned() -> None:
    # every attempt of object1's first motion fails: only then is its arc removed, and the
    # local replan takes the object with the second grasp ("crown", as "top")
    planned = plan_with_kinematics(_scenario("two_arms_one_mobile", 1, cylinder={"crown": ["top"]}))
    plan, scene = planned.plan, planned.scene
    rule = FailureRule(object="object1", times=MOTION_RETRIES + 1)
    report = execute_kinematic(scene, plan, failures=[rule])
    _delivered_without_collision(report)
    (failure,) = report.failures
    assert failure.kind == "persistent" and failure.attempts == MOTION_RETRIES + 1
    assert report.replans[0].failure_kind == "persistent" and report.replans[-1].ok


def test_a_broken_robot_is_replanned_globally_around() -> None:
    # M1 is out of order from the start: every motion it is given fails; the local replan
    # (same end-effectors, M1 among them) finds nothing, the global one sends everything by M2
    plan, scene = _planned("two_arms_two_mobiles")
    report = execute_kinematic(scene, plan, failures=[parse_rule("ee=M1,times=0")])
    _delivered_without_collision(report)
    kinds = [(r.kind, r.ok) for r in report.replans]
    assert kinds == [("local", False), ("global", True)]
    assert {r.failure_kind for r in report.replans} == {"out_of_order"}
    assert [f.kind for f in report.failures] == ["out_of_order"]  # no retries
    assert report.executed_occupation["M1"] == ()
    assert {o for o, _, _ in report.executed_occupation["M2"]} == {"object1", "object2", "object3"}
    assert report.executed_makespan > execute_kinematic(scene, plan).executed_makespan


def test_an_object_no_replan_can_save_is_reported_with_its_last_pose() -> None:
    # the only grasp KL can take object1 with fails: neither replan finds a path; object1 is
    # undelivered, still on the left table, the others are delivered
    plan, scene = _planned("two_arms_two_mobiles")
    rule = FailureRule(object="object1", arc=arc_text(plan.object("object1").steps[0]), times=0)
    report = execute_kinematic(scene, plan, failures=[rule])
    assert report.undelivered == ("object1",)
    assert report.delivered == ("object2", "object3")
    assert [(r.kind, r.ok) for r in report.replans] == [("local", False), ("global", False)]
    r = report.objects["object1"]
    assert "injected failure" in r.failure and "no path after replanning" in r.failure
    assert r.pose.distance_to(_initial_pose(scene, "object1")) < 1e-6
    assert report.collisions == ()


def _initial_pose(scene: Scene, obj: str) -> Any:
    ex = Executor(scene)
    return ex.world.object_pose(obj)


def test_the_run_report_lists_replans_and_executed_actions(tmp_path: Path) -> None:
    out = tmp_path / "run.json"
    status = run_command(
        "two_arms_two_mobiles",
        "kinematic",
        None,
        out,
        Console(file=io.StringIO(), width=160),
        failures=(parse_rule("ee=M1,times=0"),),
        durations="nominal",
    )
    assert status == 0
    report = json.loads(out.read_text())
    assert [r["kind"] for r in report["replans"]] == ["local", "global"]
    assert [r["failure_kind"] for r in report["replans"]] == ["out_of_order"] * 2
    assert report["failures"] == ["ee=M1,after=0,times=0"]
    (failure,) = report["motion_failures"]
    assert (failure["kind"], failure["ee"], failure["attempts"]) == ("out_of_order", "M1", 1)
    acts = report["timeline"]["actions"]
    assert any(a["skipped"] and a["ee"] == "M1" for a in acts)
    done = [a for a in acts if not a["skipped"]]
    assert all(a["executed_end"] >= a["executed_start"] for a in done)
    assert max(a["executed_end"] for a in done) == pytest.approx(report["executed_makespan"])


# --------------------------------------------------------------------------- single steps


def test_steps_started_one_by_one_deliver_the_object() -> None:
    plan, scene = _planned("two_arms_two_mobiles", 1)
    ex = Executor(scene)
    ends = []
    for step in plan.planned[0].steps:
        ex.start_step("object1", step)
        (done,) = ex.run_until_step_done()
        assert done.ok and done.object == "object1" and done.step.key == step.key
        assert done.step.end >= done.step.start
        ends.append(done.step.end)
    assert ends == sorted(ends)
    report = ex.report()
    _delivered_without_collision(report)
    assert report.delivered == ("object1",)


def test_a_step_that_does_not_leave_the_objects_state_is_refused() -> None:
    plan, scene = _planned("two_arms_two_mobiles", 1)
    ex = Executor(scene)
    second: Step = plan.planned[0].steps[1]
    with pytest.raises(ExecutionError, match="not KL/top@left_table"):
        ex.start_step("object1", second)
