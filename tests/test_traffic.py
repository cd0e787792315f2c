"""Mobile robots coordinated in time (mhandling.sim.execution.traffic): drives checked against
each other's timed trajectories, and swaps of places resolved by a side-step, never a wait."""

from __future__ import annotations

import functools

import numpy as np
import pytest
import yaml

from mhandling.io.resources import bundled_scenarios
from mhandling.io.scenario import Scenario, scenario_from_dict
from mhandling.pipeline import plan_with_kinematics
from mhandling.plans.plan import Action, ActionType, Plan
from mhandling.sim.execution.executor import WAIT_LIMIT, Executor, execute_kinematic
from mhandling.sim.execution.tasks import Task
from mhandling.sim.execution.traffic import base_joints
from mhandling.sim.motion.errors import MotionError
from mhandling.sim.motion.paths import JointPath, time_parameterize
from mhandling.sim.scene.builder import Scene


@functools.cache
def _scene() -> Scene:
    return plan_with_kinematics(_fig8()).scene


def _fig8(m2_speed: float | None = None) -> Scenario:
    path = bundled_scenarios()["two_arms_two_mobiles"]
    data = yaml.safe_load(path.read_text())
    if m2_speed is not None:
        (m2,) = [e for e in data["end_effectors"] if e["name"] == "M2"]
        m2["speed"] = m2_speed
    return scenario_from_dict(data, str(path))


def _drive(ex: Executor, ee: str, goal: tuple[float, float]) -> Task:
    """A straight drive of ``ee`` from where it stands to ``goal``, starting now."""
    joints = tuple(base_joints(ee))
    qadr = ex.motions.qadr(joints)
    q0 = ex.world.joint_positions(qadr)
    traj = time_parameterize(JointPath(joints, np.vstack([q0, [*goal, q0[2]]])))
    own = Action(ActionType.MOVE, ee, "", "", 0.0, 0.0)
    return Task(own, -1, ex.t, traj.duration, traj, qadr)


def test_a_drive_that_would_meet_another_robot_on_its_way_waits() -> None:
    # M1 drives from the left exchange area to the right one, where M2 stands: M2 driving
    # head-on to the left one would meet it; M2 leaving sideways first does not
    ex = Executor(_scene())
    m1 = _drive(ex, "M1", (1.25, 0.0))
    ex.running["M1"] = m1
    head_on, aside = _drive(ex, "M2", (-1.25, 0.0)).traj, _drive(ex, "M2", (1.25, 1.6)).traj
    assert head_on is not None and aside is not None
    with pytest.raises(MotionError, match="across M1's drive") as e:
        ex.traffic.check_timed("M2", head_on, 0.0)
    assert e.value.contacts == ("M1",)
    ex.traffic.check_timed("M2", aside, 0.0)
    # M2 standing where M1 arrives is for the planning grid: M1's drive ends there
    view, _ = ex.traffic.base_view("M2")
    assert view.qpos[m1.qadr[0]] == pytest.approx(1.25)


def test_a_swap_of_exchange_areas_that_deadlocked_is_a_side_step() -> None:
    # with M2 10% slower the plan's moves fall into other commands: M1 and M2, each standing on
    # the other's goal, both waited (and, on main, waited 120 s, then the replans failed: 0 of
    # 3 delivered). Now the one that waits for the other's spot drives beside it first and
    # waits there (staging), or, standing in the way and itself waiting, parks aside
    report = execute_kinematic(*_planned_slow())
    assert report.undelivered == ()
    assert report.collisions == ()
    assert report.replans == () and report.failures == ()
    assert report.executed_makespan < WAIT_LIMIT
    swaps = {(m.ee, m.for_ee) for m in report.parking}
    assert swaps & {("M2", "M1"), ("M1", "M2")}
    assert any(m.staging for m in report.parking)
    # each such move is short: at most a drive across the room (2.5 m, 6 s), no long wait
    assert all(m.end - m.start < 6.5 for m in report.parking)


def _planned_slow() -> tuple[Scene, Plan]:
    planned = plan_with_kinematics(_fig8(m2_speed=0.45))
    assert not planned.plan.skipped
    return planned.scene, planned.plan
