"""The object an arm goes to take: its gripper may touch it, its links may not, in the motion
planner (mhandling.sim.motion.arm) and in the run's contact check
(mhandling.sim.execution.executor)."""

from __future__ import annotations

import functools

import mujoco
import numpy as np
import pytest

from mhandling.io.resources import bundled_scenarios
from mhandling.io.scenario import load_scenario
from mhandling.plans.plan import Action, ActionType
from mhandling.sim.collision import gripper_geoms
from mhandling.sim.execution.executor import Executor
from mhandling.sim.execution.tasks import Task
from mhandling.sim.grasp.poses import Pose
from mhandling.sim.motion.arm import plan_arm
from mhandling.sim.motion.errors import MotionError
from mhandling.sim.motion.validity import ArmValidity
from mhandling.sim.scene import names
from mhandling.sim.scene.builder import Scene, build_scene
from mhandling.sim.worlds.physics import PhysicsWorld

ARM, OBJ, OTHER = "KL", "object1", "object2"
LINK = f"{ARM}/link4_collision"
PALM = f"{names.gripper_prefix(ARM)}palm_collision"
#: two configurations of KL in free space, 1 rad apart in joint 1, and their midpoint
Q_A = np.array([-0.5, 0.4, 0.0, -0.8, 0.0, 0.8, 0.0])
Q_B = np.array([0.5, 0.4, 0.0, -0.8, 0.0, 0.8, 0.0])
Q_MID = 0.5 * (Q_A + Q_B)


@functools.cache
def _scene() -> Scene:
    return build_scene(load_scenario(bundled_scenarios()["two_arms_two_mobiles"]))


def _arm_at(scene: Scene, data: mujoco.MjData, q: np.ndarray) -> None:
    model = scene.model
    for j, v in zip(names.arm_joints(ARM), q, strict=True):
        data.qpos[model.joint(j).qposadr[0]] = v
    mujoco.mj_forward(model, data)


def _object_pose(scene: Scene, data: mujoco.MjData, obj: str, where: str) -> Pose:
    """A pose of ``obj`` at ``where``: ``"link"``, its grasp centre at the centre of
    :data:`LINK` (deep inside it); ``"gripper"``, its grasp centre at KL's tool centre point
    as a top grasp holds it (KL's palm reaches 4 cm into a cylinder there)."""
    local = scene.model.site(f"{obj}/grasp_centre").pos
    if where == "link":
        return Pose.of(data.geom(LINK).xpos - local, np.eye(3))
    tcp = data.site(names.tcp_site(ARM))
    rot = tcp.xmat.reshape(3, 3)
    return Pose.of(tcp.xpos - rot @ local, rot)


def _object_at(scene: Scene, data: mujoco.MjData, obj: str, where: str) -> None:
    """Set ``obj``'s free joint to :func:`_object_pose`."""
    pose = _object_pose(scene, data, obj, where)
    adr = scene.model.joint(scene.objects[obj].joint).qposadr[0]
    data.qpos[adr : adr + 3] = pose.pos
    data.qpos[adr + 3 : adr + 7] = pose.quaternion
    mujoco.mj_forward(scene.model, data)


def _kl_at_mid_with_object_at_link() -> tuple[Scene, mujoco.MjData]:
    """The scene's home with KL at Q_MID and OBJ inside its link 4."""
    scene = _scene()
    data = scene.data_at_home()
    _arm_at(scene, data, Q_MID)
    _object_at(scene, data, OBJ, "link")
    return scene, data


def test_the_gripper_mask_holds_the_gripper_and_no_link() -> None:
    model = _scene().model
    mask = gripper_geoms(model, ARM)
    named = {model.geom(g).name for g in np.flatnonzero(mask)}
    gp = names.gripper_prefix(ARM)
    for part in ("gripper_mount", "palm", "left_finger", "right_finger"):
        assert f"{gp}{part}_collision" in named
    assert {f"{gp}left_pad", f"{gp}right_pad"} <= named
    assert all(n.startswith(gp) or not n for n in named)
    assert mask[model.geom(PALM).id] and not mask[model.geom(LINK).id]


def test_the_object_to_take_is_an_obstacle_to_the_links_only() -> None:
    scene, data = _kl_at_mid_with_object_at_link()
    taking = ArmValidity(scene, data, ARM, take_object=OBJ)
    blind = ArmValidity(scene, data, ARM, ignore_objects=(OBJ,))
    assert blind.is_valid(Q_MID)
    assert not taking.is_valid(Q_MID)
    assert any(LINK in c and f"{OBJ}/" in c for c in taking.contacts(Q_MID))
    with pytest.raises(MotionError, match=r"goal configuration is in collision.*link4"):
        plan_arm(scene, data, ARM, Q_MID, q_start=Q_A, take_object=OBJ)
    # in the gripper it is no obstacle to the arm that takes it, and one to any other move
    _object_at(scene, data, OBJ, "gripper")
    assert ArmValidity(scene, data, ARM, take_object=OBJ).is_valid(Q_MID)
    plain = ArmValidity(scene, data, ARM)
    assert not plain.is_valid(Q_MID)
    assert any(PALM in c and f"{OBJ}/" in c for c in plain.contacts(Q_MID))
    with pytest.raises(MotionError, match="unknown object 'nothing' to take"):
        ArmValidity(scene, data, ARM, take_object="nothing")


def test_a_path_does_not_sweep_a_link_through_the_object_to_take() -> None:
    # the object floats where link 4 passes halfway between Q_A and Q_B: ignored by the whole
    # arm the straight segment is taken; to be taken by the gripper, the links go around it
    scene, data = _kl_at_mid_with_object_at_link()
    taking = ArmValidity(scene, data, ARM, take_object=OBJ)
    assert taking.is_valid(Q_A) and taking.is_valid(Q_B)
    assert not taking.segment_valid(Q_A, Q_B)
    blind = plan_arm(scene, data, ARM, Q_B, q_start=Q_A, ignore_objects=(OBJ,))
    assert blind.planner == "direct"
    path = plan_arm(scene, data, ARM, Q_B, q_start=Q_A, take_object=OBJ, timeout=5.0)
    assert path.planner != "direct" and len(path.waypoints) > 2
    fresh = ArmValidity(scene, data, ARM, take_object=OBJ)
    for a, b in zip(path.waypoints[:-1], path.waypoints[1:], strict=True):
        assert fresh.segment_valid(a, b, step=0.005)


def _executor(mode: str) -> Executor:
    scene = _scene()
    world = PhysicsWorld(scene) if mode == "physics" else None
    return Executor(scene, world=world)


def _place(ex: Executor, where: str) -> None:
    """KL at Q_MID and OBJ at ``where`` (see :func:`_object_pose`), one control step, and the
    run's contact check."""
    scene, data = ex.scene, ex.world.data
    _arm_at(scene, data, Q_MID)
    if isinstance(ex.world, PhysicsWorld):
        _object_at(scene, data, OBJ, where)
        qadr = tuple(int(scene.model.joint(j).qposadr[0]) for j in names.arm_joints(ARM))
        ex.world.set_joint_targets(qadr, Q_MID)
    else:
        holder = ex.world.holder_of(OBJ)
        assert holder is not None
        ex.world.attach(OBJ, holder, _object_pose(scene, data, OBJ, where))
    ex.world.step(ex.dt)
    ex.collisions.clear()
    ex._check_contacts()


def _taking(ex: Executor, obj: str) -> None:
    """KL runs its move to take ``obj`` (what the executor does when that move starts)."""
    ex.running[ARM] = Task(Action(ActionType.MOVE, ARM, obj, "w"), 0, 0.0, 10.0)
    ex.world.approach(obj, ARM)


@pytest.mark.parametrize("mode", ["kinematic", "physics"])
def test_a_link_touching_the_object_to_take_is_a_collision(mode: str) -> None:
    ex = _executor(mode)
    _taking(ex, OBJ)
    _place(ex, "link")
    assert any(LINK in pair and f"{OBJ}/" in " ".join(pair) for pair in ex.collisions), (
        ex.collisions
    )


@pytest.mark.parametrize("mode", ["kinematic", "physics"])
def test_the_gripper_touching_the_object_to_take_is_no_collision(mode: str) -> None:
    ex = _executor(mode)
    _taking(ex, OBJ)
    _place(ex, "gripper")
    assert not any(f"{OBJ}/" in " ".join(pair) for pair in ex.collisions), ex.collisions


def test_the_gripper_touching_another_object_is_a_collision() -> None:
    ex = _executor("kinematic")
    _taking(ex, OTHER)
    _place(ex, "gripper")
    assert any(f"{OBJ}/" in " ".join(pair) for pair in ex.collisions), ex.collisions
