"""The physics world (mhandling.sim.worlds.physics): tracking, grasps, objects riding on holders."""

from __future__ import annotations

import functools
import json
import math
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest
import yaml

from mhandling.io.resources import bundled_scenarios
from mhandling.io.scenario import load_scenario
from mhandling.pipeline import plan_with_kinematics, run_scenario
from mhandling.plans.plan import Plan
from mhandling.sim import collision
from mhandling.sim.execution import executor as execute
from mhandling.sim.grasp.conversion import StepConversion, convert_step
from mhandling.sim.grasp.poses import Pose
from mhandling.sim.motion.arm import plan_arm
from mhandling.sim.motion.base import plan_base
from mhandling.sim.motion.paths import JointPath, Trajectory, time_parameterize
from mhandling.sim.scene import names
from mhandling.sim.scene.builder import GRIPPER_OPEN, Scene, build_scene, geom_entity
from mhandling.sim.worlds.physics import (
    GRASP_REACH,
    RELEASE_SNAP,
    REST_TIME,
    ROLLING_FRICTION,
    SETTLE_TIME,
    GraspError,
    PhysicsWorld,
)
from tests.test_bad_input import expect_error, run, write_yaml
from tests.test_delivery import assert_ready_to_insert
from tests.test_run import _one_object

DT = 0.02

#: tracking bounds asserted below, at the end of every control step
ARM_BOUND = 0.01  # rad
BASE_BOUND = 0.005  # m
YAW_BOUND = 0.01  # rad
PALLET_BOUND = 0.006  # m (assembly_chain: 5.2 mm since the pallet starts at its home and
#                         arms meet it as planned; the cause of the rise is not known)


@functools.cache
def _planned(name: str) -> tuple[Plan, Scene]:
    planned = plan_with_kinematics(load_scenario(bundled_scenarios()[name]))
    plan, scene = planned.plan, planned.scene
    return plan, scene


@functools.cache
def _scene(name: str) -> Scene:
    return build_scene(load_scenario(bundled_scenarios()[name]))


def _qadr(scene: Scene, joints: list[str] | tuple[str, ...]) -> list[int]:
    m = scene.model
    return [int(m.jnt_qposadr[m.joint(j).id]) for j in joints]


def _straight(
    world: PhysicsWorld, ee: str, delta: tuple[float, float, float]
) -> tuple[list[int], Trajectory]:
    """The base joints of mobile robot ``ee`` and a straight timed motion by ``delta``."""
    joints = tuple(names.base_joints(ee))
    qadr = _qadr(world.scene, joints)
    q0 = world.data.qpos[qadr].copy()
    path = JointPath(joints, np.vstack([q0, q0 + np.array(delta)]))
    return qadr, time_parameterize(path)


def _track(world: PhysicsWorld, path: JointPath, hold: float = 0.5) -> float:
    """Run ``path`` timed by ``time_parameterize``, then hold its end for ``hold`` s; the
    largest joint error from the trajectory at the end of a control step."""
    traj = time_parameterize(path)
    qadr = _qadr(world.scene, path.joints)
    t, worst = 0.0, 0.0
    while t < traj.duration + hold:
        t += DT
        world.set_joint_targets(qadr, traj.sample(t), traj.velocity(t))
        world.step(DT)
        q = world.data.qpos[qadr]
        worst = max(worst, float(np.max(np.abs(q - traj.sample(t)))))
    return worst


def _arm_to(world: PhysicsWorld, ee: str, q: np.ndarray, **kw: object) -> float:
    path = plan_arm(world.scene, world.data, ee, q, **kw)  # type: ignore[arg-type]
    return _track(world, JointPath(tuple(names.arm_joints(ee)), path.waypoints))


def _relative(world: PhysicsWorld, obj: str, site: str) -> tuple[np.ndarray, np.ndarray]:
    """``obj``'s position and rotation in the frame of ``site``."""
    s = world.data.site(site)
    rot = s.xmat.reshape(3, 3)
    pose = world.object_pose(obj)
    return rot.T @ (pose.pos - s.xpos), rot.T @ pose.matrix


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.arccos(np.clip((np.trace(a.T @ b) - 1.0) / 2.0, -1.0, 1.0)))


def _put_on(world: PhysicsWorld, obj: str, site: str, offset: tuple[float, float]) -> None:
    """Set ``obj`` upright on the surface at ``site`` (its body origin is its bottom)."""
    m, d = world.model, world.data
    a = int(m.jnt_qposadr[m.joint(world.scene.objects[obj].joint).id])
    d.qpos[a : a + 3] = d.site(site).xpos + np.array([*offset, 1e-4])
    d.qpos[a + 3 : a + 7] = [1.0, 0.0, 0.0, 0.0]
    mujoco.mj_forward(m, d)


def _conv(name: str, obj: str, k: int) -> StepConversion:
    plan, scene = _planned(name)
    conv = convert_step(scene, obj, plan.object(obj).steps[k])
    assert conv.ok, conv.reason
    return conv


def test_objects_rest_at_home_and_settle_quickly() -> None:
    world = PhysicsWorld(_scene("two_arms_two_mobiles"))
    before = {o: world.object_pose(o) for o in world.scene.objects}
    spent = world.settle()
    assert REST_TIME - 1e-9 <= spent < SETTLE_TIME
    for o, pose in before.items():
        now = world.object_pose(o)
        assert now.distance_to(pose) < 1e-3 and now.angle_to(pose) < 0.01, o


def test_arm_and_base_motions_are_tracked_within_bounds() -> None:
    scene = _scene("two_arms_two_mobiles")
    world = PhysicsWorld(scene)
    q_grasp = np.array(_conv("two_arms_two_mobiles", "object1", 0).config("KL").q)
    err = _arm_to(world, "KL", q_grasp, ignore_objects=("object1",))
    assert 0.0 < err < ARM_BOUND
    assert (
        float(np.max(np.abs(world.data.qpos[_qadr(scene, names.arm_joints("KL"))] - q_grasp)))
        < 1e-3
    )
    joints = tuple(names.base_joints("M2"))
    q0 = world.data.qpos[_qadr(scene, joints)].copy()
    path = plan_base(scene, world.data, "M2", q0 + np.array([0.0, -1.0, 1.2]))
    _track(world, path)
    track = world.tracking_error
    assert 0.0 < track.base < BASE_BOUND
    assert 0.0 < track.yaw < YAW_BOUND
    assert track.arm == pytest.approx(err)
    assert float(np.max(np.abs(world.data.qpos[_qadr(scene, joints)] - path.goal))) < 1e-3


def test_without_velocity_feedforward_the_base_lags() -> None:
    # the feedforward is what keeps the base within its bound: with position targets alone
    # the PD law of the model's actuators lags by kv / kp times the speed
    world = PhysicsWorld(_scene("two_arms_two_mobiles"))
    qadr, traj = _straight(world, "M2", (0.0, -1.0, 0.0))
    t, worst = 0.0, 0.0
    while t < traj.duration:
        t += DT
        world.set_joint_targets(qadr, traj.sample(t))  # no velocity
        world.step(DT)
        worst = max(worst, float(np.max(np.abs(world.data.qpos[qadr] - traj.sample(t)))))
    assert worst > 5 * BASE_BOUND


def test_grasp_carry_release_and_ride_on_a_tray() -> None:
    name = "two_arms_two_mobiles"
    scene = _scene(name)
    world = PhysicsWorld(scene)
    grasp = _conv(name, "object1", 0)
    _arm_to(world, "KL", np.array(grasp.config("KL").q), ignore_objects=("object1",))
    resting = world.object_pose("object1")
    assert grasp.object_pose is not None and resting.distance_to(grasp.object_pose) < 2e-3
    finger = _qadr(scene, [f"{names.gripper_prefix('KL')}left_finger_joint"])[0]
    world.check_grasp("object1", "KL")
    world.attach("object1", "KL", resting)
    assert world.holder_of("object1") == "KL"
    for _ in range(25):  # the grasp's handling time: the fingers close, the object stays
        world.step(DT)
    assert world.object_pose("object1").distance_to(resting) < 1e-3
    assert float(world.data.qpos[finger]) < GRIPPER_OPEN - 0.01  # closed on the object
    tcp = names.tcp_site("KL")
    pos0, rot0 = _relative(world, "object1", tcp)

    # carried to the left exchange area, over M1's tray: it keeps its pose in the hand
    over_tray = _conv(name, "object1", 2)
    _arm_to(world, "KL", np.array(over_tray.config("KL").q), held_object="object1")
    pos1, rot1 = _relative(world, "object1", tcp)
    assert float(np.linalg.norm(pos1 - pos0)) < 2e-3 and _angle(rot0, rot1) < 0.02
    target = over_tray.object_pose
    assert target is not None
    world.attach("object1", "M1", target)
    assert world.holder_of("object1") == "M1"
    ((obj, jump),) = world.release_jumps
    assert obj == "object1" and jump < 5e-3
    for _ in range(25):
        world.step(DT)
    assert float(world.data.qpos[finger]) > GRIPPER_OPEN - 2e-3  # open again
    on_tray = world.object_pose("object1")
    assert on_tray.distance_to(target) < 2e-3 and on_tray.angle_to(target) < math.radians(1)

    # the arm withdraws (upright: at its home its elbow is at the edge of M1's footprint), M1
    # drives off with the object on its tray
    _arm_to(world, "KL", np.zeros(7))
    tray = scene.end_effectors["M1"].hold_site
    pos2, rot2 = _relative(world, "object1", tray)
    joints = tuple(names.base_joints("M1"))
    q0 = world.data.qpos[_qadr(scene, joints)].copy()
    goal = q0 + np.array([0.6, -1.0, 1.0])
    path = plan_base(scene, world.data, "M1", goal, exclude=("object1",))
    _track(world, path)
    world.settle()
    pos3, rot3 = _relative(world, "object1", tray)
    assert float(np.linalg.norm(pos3 - pos2)) < 3e-3 and _angle(rot2, rot3) < 0.02
    assert world.tracking_error.base < BASE_BOUND


@pytest.mark.parametrize("scenario", ["simple_factory", "assembly_chain"])
def test_objects_do_not_slide_or_roll_on_moving_holders(scenario: str) -> None:
    # a cylinder, a ball and a box on a mobile robot's tray (simple_factory) and a ball on a
    # conveyor's pallet (assembly_chain), driven at the planned limits
    scene = _scene(scenario)
    world = PhysicsWorld(scene)
    mover = next(e for e, i in scene.end_effectors.items() if i.kind in ("mobile", "conveyor"))
    site = scene.end_effectors[mover].hold_site
    surface = world.model.site(site).bodyid
    rolling = {
        float(world.model.geom_friction[g, 2])
        for g in range(world.model.ngeom)
        if world.model.geom_bodyid[g] == surface
        and any(k in world.model.geom(g).name for k in ("tray", "pallet"))
    }
    assert rolling == {ROLLING_FRICTION}  # the models' rubber mats
    if scenario == "simple_factory":
        riders = {"cylinder": (0.0, 0.13), "ball": (0.0, 0.0), "box": (0.0, -0.13)}
    else:
        ball = next(o for o, i in scene.objects.items() if i.model == "ball")
        riders = {ball: (0.0, 0.0)}
    for ee, info in scene.end_effectors.items():  # arms upright, clear of the belt
        if info.active:
            qadr = _qadr(scene, names.arm_joints(ee))
            world.data.qpos[qadr] = 0.0
            world.set_joint_targets(qadr, np.zeros(7))
    for obj, offset in riders.items():
        _put_on(world, obj, site, offset)
    world.settle()
    before = {o: _relative(world, o, site) for o in riders}
    joints = tuple(scene.end_effectors[mover].joints)
    q0 = world.data.qpos[_qadr(scene, joints)].copy()
    if scene.end_effectors[mover].kind == "mobile":
        path = plan_base(
            scene, world.data, mover, q0 + np.array([0.0, -1.0, 1.2]), exclude=tuple(riders)
        )
    else:
        # from its home at belt1, an end of its travel: 1.2 m forward, 0.6 m back
        path = JointPath(joints, np.vstack([q0, q0 + 1.2, q0 + 0.6]))
    _track(world, path)
    world.settle()
    for obj in riders:
        pos, _ = _relative(world, obj, site)
        assert float(np.linalg.norm(pos - before[obj][0])) < 3e-3, obj
        assert pos[2] > -1e-3, obj  # still on the surface, not on the floor


def test_an_object_out_of_reach_cannot_be_grasped() -> None:
    world = PhysicsWorld(_scene("two_arms_two_mobiles"))
    with pytest.raises(GraspError, match=r"KL: cannot grasp object1: .* mm from the gripper"):
        world.check_grasp("object1", "KL")
    assert world.holder_of("object1") == "table_left"
    assert GRASP_REACH < 0.1


def test_a_joint_without_actuator_is_refused() -> None:
    scene = _scene("two_arms_two_mobiles")
    world = PhysicsWorld(scene)
    free = _qadr(scene, [scene.objects["object1"].joint])
    with pytest.raises(KeyError, match="no position actuator"):
        world.set_joint_targets(free, [0.0])


def test_release_far_from_the_required_pose_lets_go_where_it_is() -> None:
    name = "two_arms_two_mobiles"
    world = PhysicsWorld(_scene(name))
    grasp = _conv(name, "object1", 0)
    _arm_to(world, "KL", np.array(grasp.config("KL").q), ignore_objects=("object1",))
    world.attach("object1", "KL", world.object_pose("object1"))
    here = world.object_pose("object1")
    far = Pose.of(here.pos + np.array([0.2, 0.0, 0.0]), here.matrix)
    world.release("object1", "table_left", far)
    assert world.release_jumps == [("object1", pytest.approx(0.2, abs=1e-3))]
    world.settle()
    assert world.object_pose("object1").distance_to(here) < 3e-3


def _can_touch(world: PhysicsWorld, a: int, b: int) -> bool:
    """MuJoCo's bitmask rule for geoms ``a`` and ``b``."""
    m = world.model
    return bool(
        (m.geom_contype[a] & m.geom_conaffinity[b]) or (m.geom_contype[b] & m.geom_conaffinity[a])
    )


def test_an_arm_passes_through_the_object_it_takes_until_it_lets_go() -> None:
    name = "two_arms_two_mobiles"
    scene = _scene(name)
    world = PhysicsWorld(scene)
    m = world.model
    obj = m.geom("object1/cylinder_collision").id
    other = m.geom("object2/cylinder_collision").id
    pad = m.geom("KL/gripper/left_pad").id
    other_pad = m.geom("KR/gripper/left_pad").id
    table = m.geom("table_left/table_top").id
    assert _can_touch(world, obj, pad) and _can_touch(world, obj, table)
    world.approach("object1", "KL")
    assert not _can_touch(world, obj, pad)
    assert _can_touch(world, obj, table) and _can_touch(world, obj, other_pad)
    assert _can_touch(world, other, pad) and _can_touch(world, pad, table)
    assert scene.model.geom_contype[obj] == 1  # the scene's model is not changed
    # the fingers sweep through the cylinder on their way to the grasp: it stays put
    grasp = _conv(name, "object1", 0)
    before = world.object_pose("object1")
    _arm_to(world, "KL", np.array(grasp.config("KL").q), ignore_objects=("object1",))
    assert world.object_pose("object1").distance_to(before) < 1e-3
    world.attach("object1", "KL", world.object_pose("object1"))
    assert not _can_touch(world, obj, pad)  # held
    world.attach("object1", "table_left", world.object_pose("object1"))
    assert _can_touch(world, obj, pad) and _can_touch(world, obj, table)
    assert _can_touch(world, other, pad)


def test_a_crash_stays_shallow_in_dynamics_and_is_counted() -> None:
    # M1 driven straight into M2: the contact pushes back instead of going deep, so the
    # kinematic executor's 5 mm would miss it; the physics world's threshold does not
    world = PhysicsWorld(_scene("two_arms_two_mobiles"))
    qadr, traj = _straight(world, "M1", (2.5, 0.0, 0.0))
    m = world.model
    t, deepest = 0.0, 0.0
    while t < traj.duration:
        t += DT
        world.set_joints(tuple(qadr), traj.sample(t), traj.velocity(t))
        world.step(DT)
        for g1, g2, dist in world.step_contacts():  # what the executor's check reads
            assert dist < -world.penetration
            if {geom_entity(m, g1), geom_entity(m, g2)} == {"M1", "M2"}:
                deepest = max(deepest, -dist)
    assert world.penetration < deepest < collision.PENETRATION
    assert world.tracking_error.base > 0.1  # M1 did not get where it was sent


@functools.cache
def _physics_run(name: str) -> dict[str, Any]:
    return run_scenario(
        load_scenario(bundled_scenarios()[name]), mode="physics", durations="nominal"
    )


@pytest.mark.parametrize(
    "name",
    [
        "two_arms_two_mobiles",
        "two_arms_one_mobile",
        "assembly",  # 5 s
        "simple_factory",  # 6 s
        "dual_arm_table",  # 6 s
        pytest.param("assembly_chain", marks=pytest.mark.slow),  # 15 to 90 s (machine load)
    ],
)
def test_the_physics_mode_delivers_every_object(name: str) -> None:
    report = _physics_run(name)
    scenario = load_scenario(bundled_scenarios()[name])
    assert report["mode"] == "physics"
    assert report["skipped"] == [] and report["undelivered"] == []
    assert report["delivered"] == [o.name for o in scenario.objects]
    assert report["collisions"] == []
    for obj, r in report["objects"].items():
        assert r["delivered"], obj
        assert r["position_error"] <= execute.POS_TOLERANCE, obj
        assert r["orientation_error"] <= execute.ROT_TOLERANCE, obj
    figures = report["physics"]
    assert 0.0 < figures["tracking_arm"] < ARM_BOUND
    if any(ee.kind == "mobile" for ee in scenario.end_effectors):
        assert 0.0 < figures["tracking_base"] < BASE_BOUND
    else:
        assert figures["tracking_base"] == 0.0
    if any(ee.kind == "conveyor" for ee in scenario.end_effectors):
        assert 0.0 < figures["tracking_other"] < PALLET_BOUND  # the pallets ride on time
    assert figures["tracking_yaw"] < YAW_BOUND
    assert figures["release_jump"] < RELEASE_SNAP  # every release set down where it belongs
    assert 0.0 < figures["settling"] < SETTLE_TIME
    # planned and executed occupation, per end-effector, hold for hold
    for ee, occ in report["timeline"]["end_effectors"].items():
        planned = [(h["object"], h["end"] is None) for h in occ["planned"]]
        executed = [(h["object"], h["end"] is None) for h in occ["executed"]]
        assert executed == planned, ee
    # both makespans reported (the nominal plan's; a run may now be faster than it: on
    # assembly_chain 117.4 s against 123.1 s planned)
    assert report["executed_makespan"] > 0.0 and report["planned_makespan"] > 0.0


def test_the_physics_run_leaves_the_peg_ready_to_insert_into_the_socket() -> None:
    # the final poses in dynamics, after the parts have settled on the table
    assert_ready_to_insert(_physics_run("assembly"))


def _in_object_frame(conv: StepConversion, ee: str) -> Pose:
    """Where ``ee``'s tcp is for ``conv``, in the frame of the object's pose there."""
    assert conv.object_pose is not None
    target = conv.config(ee).target
    assert target is not None
    rot = conv.object_pose.matrix
    return Pose.of(rot.T @ (target.pos - conv.object_pose.pos), rot.T @ target.matrix)


def test_the_flipped_cylinder_is_turned_over_by_the_hand_that_holds_it() -> None:
    # a weld keeps the object where the hand took it: the side grasp that turns
    # dual_arm_table's cylinder over must hold it the same way when it takes it (in the air,
    # from the other arm) and when it sets it down upside down, or the physics world lets it
    # go where the hand has it, tilted beside its goal
    plan, scene = _planned("dual_arm_table")
    steps = plan.object("cylinder_flipped").steps
    take = next(k for k, s in enumerate(steps) if s.is_transition and s.target.grasp == "side")
    put = next(k for k, s in enumerate(steps) if s.is_transition and s.source.grasp == "side")
    assert steps[put].target.grasp == "flipped" and put == len(steps) - 1
    arm = steps[take].target.ee
    assert steps[take].source.ee != arm and scene.end_effectors[steps[take].source.ee].active
    taken = _in_object_frame(_conv("dual_arm_table", "cylinder_flipped", take), arm)
    set_down = _in_object_frame(_conv("dual_arm_table", "cylinder_flipped", put), arm)
    assert taken.angle_to(set_down) < 0.01
    # the hand holds the cylinder PLACE_LIFT (5 mm) above the table: along its axis
    assert taken.distance_to(set_down) < 6e-3
    put_pose = _conv("dual_arm_table", "cylinder_flipped", put).object_pose
    assert put_pose is not None and put_pose.matrix[2, 2] < -0.99  # upside down
    report = _physics_run("dual_arm_table")
    assert report["objects"]["cylinder_flipped"]["delivered"]


def test_the_kinematic_mode_has_no_physics_figures() -> None:
    report = run_scenario(_one_object(), mode="kinematic")
    assert report["physics"] is None and report["mode"] == "kinematic"


def test_mhandling_run_mode_physics(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    data = yaml.safe_load(bundled_scenarios()["two_arms_two_mobiles"].read_text())
    data["objects"] = data["objects"][:1]
    scenario = write_yaml(tmp_path, data, "one.yaml")
    out_json = tmp_path / "run.json"
    code, out, err = run(
        [
            "run",
            str(scenario),
            "--mode",
            "physics",
            "--json",
            str(out_json),
            "--durations",
            "nominal",
        ],
        capsys,
        monkeypatch,
    )
    assert code == 0, (out, err)
    assert "physics run" in out and "delivered 1, undelivered 0" in out
    report = json.loads(out_json.read_text())
    assert report["mode"] == "physics" and report["delivered"] == ["object1"]
    assert report["physics"]["release_jump"] < RELEASE_SNAP
    expect_error(
        ["run", str(scenario), "--mode", "dynamic"],
        ["unknown mode 'dynamic'", "kinematic, physics"],
        capsys,
        monkeypatch,
    )
