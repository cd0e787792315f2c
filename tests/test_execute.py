"""Kinematic execution of plans (mhandling.sim.execution.executor)."""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any

import pytest

from mhandling.io.resources import bundled_scenarios
from mhandling.io.scenario import Scenario, load_scenario
from mhandling.pipeline import plan_with_kinematics
from mhandling.plans.plan import ActionType
from mhandling.sim.execution import traffic
from mhandling.sim.execution.executor import (
    POS_TOLERANCE,
    ROT_TOLERANCE,
    RunReport,
    execute_kinematic,
)
from mhandling.sim.execution.report import ExecutedAction


@functools.cache
def _scenario() -> Scenario:
    return load_scenario(bundled_scenarios()["two_arms_two_mobiles"])


def _run(scenario: Scenario, **kwargs: Any) -> RunReport:
    planned = plan_with_kinematics(scenario)
    plan, scene = planned.plan, planned.scene
    assert not plan.skipped
    report = execute_kinematic(scene, plan, **kwargs)
    assert report.planned_occupation.keys() == report.executed_occupation.keys()
    return report


def _check_complete(report: RunReport) -> None:
    assert report.undelivered == ()
    for r in report.objects.values():
        assert r.delivered
        assert r.position_error <= POS_TOLERANCE
        assert r.orientation_error <= ROT_TOLERANCE
    assert report.collisions == ()
    assert 0.0 < report.executed_makespan < math.inf
    for ee, planned in report.planned_occupation.items():
        assert len(report.executed_occupation[ee]) == len(planned), ee


def test_a_motion_failure_ends_the_objects_handling(monkeypatch: pytest.MonkeyPatch) -> None:
    # alone in the queue, object1 is sent by M1 to the right exchange area, where M2 stays
    # parked at its home; with no room searched for M2 to give way, the base motion cannot be
    # planned and, with replanning off, the object's handling ends there
    # (by the paper's command rule: the timeline dispatch waits 120 s for a parking pose first)
    monkeypatch.setattr(traffic, "PARK_RANGE", 0.05)
    sc = _scenario()
    report = _run(
        dataclasses.replace(sc, objects=sc.objects[:1]), replan=False, dispatch="commands"
    )
    assert report.delivered == ()
    assert report.undelivered == ("object1",)
    assert report.parking == ()
    r = report.objects["object1"]
    assert not r.delivered and r.delivered_at is None
    assert "M1" in r.failure and "M2" in r.failure and "parking" in r.failure
    assert r.pose.distance_to(r.pose) == 0.0 and r.position_error > POS_TOLERANCE
    assert abs(r.pose.position[0] - -1.25) < 0.05  # on M1's tray at the left exchange area
    assert report.collisions == ()
    # it was taken from the table and handed to M1: those holds were executed
    assert [o for o, _, _ in report.executed_occupation["KL"]] == ["object1"]
    assert len(report.executed_occupation["M1"]) == 1
    assert report.executed_occupation["KR"] == ()


def test_an_idle_mobile_robot_gives_way() -> None:
    # the same, with the search for a parking pose: M2, idle at its home, drives out of M1's
    # way first, clear of the right exchange area that M1 and KR are heading to
    sc = _scenario()
    report = _run(dataclasses.replace(sc, objects=sc.objects[:1]))
    _check_complete(report)
    (move,) = report.parking
    assert (move.ee, move.for_ee) == ("M2", "M1")
    assert move.start_pose[:2] == pytest.approx((1.25, 0.0))
    delivered_at = report.objects["object1"].delivered_at
    assert delivered_at is not None and 0.0 < move.start < move.end < delivered_at
    x, y, _ = move.pose
    assert math.hypot(x - 1.25, y) > 0.5
    assert report.executed_occupation["M2"] == ()  # giving way holds no object


@functools.cache
def _full_run() -> RunReport:
    return _run(_scenario())


def test_a_release_sets_the_object_down_as_its_goal_requires() -> None:
    # KR turns object2 about the vertical in its hand (the top grasp of a cylinder leaves
    # that turn free); released last, it is reported as set down upright at its goal pose
    r = _full_run().objects["object2"]
    assert r.delivered, r.failure
    assert r.position_error <= POS_TOLERANCE
    assert r.orientation_error <= 1e-6


def test_two_arms_two_mobiles_executes_the_plan() -> None:
    # end to end: the plan of plan_with_kinematics, executed. The two swaps of exchange areas
    # (object1 and object2) are resolved by staging: M2, idle, waits for its next move beside
    # the exchange area that M1 stands on (off M1's way), and drives in once M1 has left; M2,
    # done, then gives way to M1 for object3
    report = _full_run()
    _check_complete(report)
    assert report.delivered == ("object1", "object2", "object3")
    moves = [(m.ee, m.for_ee, m.staging) for m in report.parking]
    assert moves == [("M2", "M1", True), ("M2", "M1", True), ("M2", "M1", False)]
    for m in report.parking[:2]:  # beside the exchange areas, not on the way between them
        assert abs(m.pose[1]) > 0.6


def test_an_arm_moves_in_while_its_mobile_partner_drives_in() -> None:
    # KR goes to the right exchange area while M1 still brings object1 there (planned where
    # M1 stops, checked against M1's drive at every control step): it starts before M1 arrives
    # and nothing touches
    report = _full_run()
    assert report.collisions == ()

    def executed(ee: str, loaded: bool) -> ExecutedAction:
        return next(
            x
            for x in report.actions
            if x.action.ee == ee
            and x.action.object == "object1"
            and x.action.workspace == "right_exchange"
            and x.action.type is ActionType.MOVE
            and x.action.loaded == loaded
        )

    kr, m1 = executed("KR", False), executed("M1", True)
    assert kr.start < m1.end and kr.end > kr.start


def test_every_merged_action_knows_its_step_and_a_plan_read_from_json_gets_them_back() -> None:
    from mhandling.io.inputs import domain_of
    from mhandling.plans.commands import with_steps
    from mhandling.plans.plan import ActionType, plan_from_json

    scenario = _scenario()
    plan = plan_with_kinematics(scenario).plan
    for c in plan.commands:
        for a in c.actions:
            assert a.step is not None
            step = plan.object(a.object).steps[a.step]
            if a.type is ActionType.GRASP:
                assert step.is_transition and step.target.ee == a.ee
            elif a.type is ActionType.UNGRASP:
                assert step.is_transition and step.source.ee == a.ee
    # the step is not written: the plan JSON is as it was; reading it back, the steps are found
    assert all("step" not in a for c in plan.to_json()["commands"] for a in c["actions"])
    read = plan_from_json(plan.to_json(), "plan.json")
    assert {a.step for c in read.commands for a in c.actions} == {None}
    steps = [a.step for c in with_steps(domain_of(scenario), read).commands for a in c.actions]
    assert steps == [a.step for c in plan.commands for a in c.actions]


def test_an_arm_moves_in_while_the_pallet_brings_the_object() -> None:
    # assembly_chain, cylinder1 alone: the pallet carries it from belt1 to belt5, and arm5
    # moves in to take it while the pallet still slides in (planned where the pallet stops,
    # started to arrive with it, checked against it at every control step), as the plan has
    # them meet; it waited for the pallet to arrive before
    sc = load_scenario(bundled_scenarios()["assembly_chain"])
    report = _run(dataclasses.replace(sc, objects=sc.objects[:1]))
    _check_complete(report)

    def executed(ee: str, workspace: str, loaded: bool) -> ExecutedAction:
        return next(
            x
            for x in report.actions
            if x.action.ee == ee
            and x.action.workspace == workspace
            and x.action.type is ActionType.MOVE
            and x.action.loaded == loaded
        )

    arm, pallet = executed("arm5", "belt5", False), executed("conveyor", "belt5", True)
    assert pallet.start < arm.start < pallet.end <= arm.end
    assert arm.end - pallet.end <= traffic.ARM_DRIVE_LAG + 0.2  # arrives with it


def test_an_arm_moves_in_while_another_arm_moves_away() -> None:
    # dual_arm_table with motion durations: the right arm sets cylinder_upright down in w2 and
    # leaves for w1; the left arm, which takes it there next, starts at once (planned where
    # the right arm's motion ends, checked against that motion at every control step) instead
    # of waiting until the right arm's gripper has left w2 (0.65 s later, before)
    sc = load_scenario(bundled_scenarios()["dual_arm_table"])
    planned = plan_with_kinematics(sc, durations="motion")
    report = execute_kinematic(planned.scene, planned.plan)
    _check_complete(report)

    def move(ee: str, obj: str, workspace: str) -> ExecutedAction:
        return next(
            x
            for x in report.actions
            if (x.action.ee, x.action.object, x.action.workspace) == (ee, obj, workspace)
            and x.action.type is ActionType.MOVE
            and not x.action.loaded
        )

    leaves = move("right_arm", "cylinder_flipped", "w1")
    comes = move("left_arm", "cylinder_upright", "w2")
    assert abs(comes.start - leaves.start) <= 0.05 and comes.start < leaves.end
