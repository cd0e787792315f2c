"""Checks of the MJCF models under models/.

Every scene compiles and survives one simulated minute of small random controls without any
MuJoCo warning; the arm's kinematics match the published KUKA LWR 4+ numbers; the names the
scene builder relies on exist; the actuators track without oscillating; the gripper opens wide
enough; the weld-based grasp holds an object; the assembly peg fits its socket only upright.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from pathlib import Path

import mujoco
import numpy as np
import pytest

MODELS = Path(__file__).resolve().parent.parent / "models"
SCENES = sorted(MODELS.glob("*/scene.xml"))
OBJECT_FILES = sorted(p for p in (MODELS / "objects").glob("*.xml") if p.name != "scene.xml")
MODEL_FILES = sorted(
    p for p in MODELS.glob("*/*.xml") if p.name != "scene.xml" and p.parent.name != "objects"
)

# Published KUKA LWR 4+ numbers.
LWR_D_BASE_J2 = 0.31  # base to joint 2
LWR_D_J2_J4 = 0.40  # joint 2 to joint 4
LWR_D_J4_J6 = 0.39  # joint 4 to joint 6
LWR_D_J6_FLANGE = 0.078  # joint 6 to flange
LWR_LIMITS_DEG = np.array([170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 170.0])
LWR_TORQUE_NM = np.array([176.0, 176.0, 100.0, 100.0, 100.0, 30.0, 30.0])
LWR_HOME = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 0.9, 0.0])
ARM_BODIES = ["base"] + [f"link{i}" for i in range(1, 8)]
ARM_JOINTS = [f"joint{i}" for i in range(1, 8)]
ARM_ACTUATORS = [f"actuator{i}" for i in range(1, 8)]

SIM_SECONDS = 60.0
CTRL_PERIOD = 0.25  # seconds between changes of the random controls
CTRL_NOISE = 0.05  # fraction of each actuator's control range


def load(path: Path) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(path))


def key_id(model: mujoco.MjModel, name: str = "home") -> int:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, name)


def reset_home(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    key = key_id(model)
    if key >= 0:
        mujoco.mj_resetDataKeyframe(model, data, key)
    else:
        mujoco.mj_resetData(model, data)
    mujoco.mj_forward(model, data)


def warnings_raised(data: mujoco.MjData) -> dict[str, int]:
    raised = {}
    for i in range(int(mujoco.mjtWarning.mjNWARNING)):
        number = int(data.warning[i].number)
        if number:
            raised[mujoco.mjtWarning(i).name] = number
    return raised


def names(model: mujoco.MjModel, obj: mujoco.mjtObj, count: int) -> set[str]:
    return {mujoco.mj_id2name(model, obj, i) or "" for i in range(count)}


def rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def lwr_flange(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Flange pose in the arm base frame from the published link lengths alone.

    Joints 1, 3, 5, 7 turn about the local z axis; joints 2 and 6 about +y and joint 4 about
    -y (KUKA's DH sign convention). Joint 2 lies 0.31 m above the base on the joint 1 axis.
    """
    z = np.array([0.0, 0.0, 1.0])
    rot = rot_z(q[0])
    pos = LWR_D_BASE_J2 * z
    rot = rot @ rot_y(q[1]) @ rot_z(q[2])
    pos = pos + rot @ (LWR_D_J2_J4 * z)
    rot = rot @ rot_y(-q[3]) @ rot_z(q[4])
    pos = pos + rot @ (LWR_D_J4_J6 * z)
    rot = rot @ rot_y(q[5]) @ rot_z(q[6])
    pos = pos + rot @ (LWR_D_J6_FLANGE * z)
    return pos, rot


# --------------------------------------------------------------------------------------------
# Every scene: compiles, runs a simulated minute under small random controls, no warnings.


@pytest.mark.parametrize("scene", SCENES, ids=[p.parent.name for p in SCENES])
def test_scene_runs_one_minute_without_warnings(scene: Path) -> None:
    model = load(scene)
    assert model.opt.timestep == pytest.approx(0.002)
    data = mujoco.MjData(model)
    reset_home(model, data)
    rng = np.random.default_rng(12345)
    centre = data.ctrl.copy()
    low, high = model.actuator_ctrlrange.T
    span = high - low
    chunk = round(CTRL_PERIOD / model.opt.timestep)
    for _ in range(round(SIM_SECONDS / CTRL_PERIOD)):
        if model.nu:
            data.ctrl[:] = np.clip(
                centre + CTRL_NOISE * span * rng.uniform(-1, 1, model.nu), low, high
            )
        mujoco.mj_step(model, data, nstep=chunk)
        assert np.all(np.isfinite(data.qpos)), f"NaN in qpos at t={data.time:.2f}"
        assert not warnings_raised(data), f"{warnings_raised(data)} at t={data.time:.2f}"
    assert data.time == pytest.approx(SIM_SECONDS)


@pytest.mark.parametrize("path", MODEL_FILES + OBJECT_FILES, ids=lambda p: p.stem)
def test_model_file_compiles_alone(path: Path) -> None:
    model = load(path)
    assert model.nbody > 1


@pytest.mark.parametrize("scene", SCENES, ids=[p.parent.name for p in SCENES])
def test_geom_classes_follow_conventions(scene: Path) -> None:
    """Visual geoms (group 2) never collide; colliding geoms are in group 3 (or the floor)."""
    model = load(scene)
    for i in range(model.ngeom):
        geom = model.geom(i)
        collides = bool(geom.contype[0] or geom.conaffinity[0])
        if geom.group[0] == 2:
            assert not collides, geom.name
        if collides and geom.name != "floor":
            assert geom.group[0] == 3, f"geom {i} {geom.name!r} collides but is not in group 3"


@pytest.mark.parametrize("scene", SCENES, ids=[p.parent.name for p in SCENES])
def test_home_keyframe_is_valid(scene: Path) -> None:
    """Models with joints have a home keyframe inside the joint and control ranges."""
    model = load(scene)
    if model.njnt == 0:
        return
    key = key_id(model)
    assert key >= 0, "no home keyframe"
    assert model.nkey == 1
    qpos = model.key_qpos[key]
    for j in range(model.njnt):
        if model.jnt_limited[j]:
            low, high = model.jnt_range[j]
            assert low <= qpos[model.jnt_qposadr[j]] <= high, model.joint(j).name
    low, high = model.actuator_ctrlrange.T
    assert np.all(model.key_ctrl[key] >= low) and np.all(model.key_ctrl[key] <= high)


# --------------------------------------------------------------------------------------------
# Names the scene builder relies on.

CONTRACT = {
    "kuka_lwr4/kuka_lwr4.xml": {
        mujoco.mjtObj.mjOBJ_BODY: ARM_BODIES,
        mujoco.mjtObj.mjOBJ_JOINT: ARM_JOINTS,
        mujoco.mjtObj.mjOBJ_ACTUATOR: ARM_ACTUATORS,
        mujoco.mjtObj.mjOBJ_SITE: ["attachment_site"],
    },
    "gripper/gripper.xml": {
        mujoco.mjtObj.mjOBJ_BODY: ["gripper_base", "left_finger", "right_finger"],
        mujoco.mjtObj.mjOBJ_JOINT: ["left_finger_joint", "right_finger_joint"],
        mujoco.mjtObj.mjOBJ_ACTUATOR: ["gripper"],
        mujoco.mjtObj.mjOBJ_SITE: ["tcp"],
        mujoco.mjtObj.mjOBJ_EQUALITY: ["finger_coupling"],
    },
    "mobile_base/mobile_base.xml": {
        mujoco.mjtObj.mjOBJ_BODY: ["mobile_base"],
        mujoco.mjtObj.mjOBJ_JOINT: ["base_x", "base_y", "base_yaw"],
        mujoco.mjtObj.mjOBJ_ACTUATOR: ["actuator_base_x", "actuator_base_y", "actuator_base_yaw"],
        mujoco.mjtObj.mjOBJ_SITE: ["tray"],
        mujoco.mjtObj.mjOBJ_GEOM: ["tray_surface"],
    },
    "mobile_manipulator/mobile_manipulator.xml": {
        mujoco.mjtObj.mjOBJ_BODY: ["mobile_base", *ARM_BODIES],
        mujoco.mjtObj.mjOBJ_JOINT: ["base_x", "base_y", "base_yaw", *ARM_JOINTS],
        mujoco.mjtObj.mjOBJ_ACTUATOR: [
            "actuator_base_x",
            "actuator_base_y",
            "actuator_base_yaw",
            *ARM_ACTUATORS,
        ],
        mujoco.mjtObj.mjOBJ_SITE: ["tray", "attachment_site"],
        mujoco.mjtObj.mjOBJ_GEOM: ["tray_surface"],
    },
    "table/table.xml": {
        mujoco.mjtObj.mjOBJ_BODY: ["table"],
        mujoco.mjtObj.mjOBJ_SITE: ["surface"],
        mujoco.mjtObj.mjOBJ_GEOM: ["table_top"],
    },
    "shelf/shelf.xml": {
        mujoco.mjtObj.mjOBJ_BODY: ["shelf"],
        mujoco.mjtObj.mjOBJ_SITE: ["board0", "board1", "board2"],
    },
    "conveyor/conveyor.xml": {
        mujoco.mjtObj.mjOBJ_BODY: ["conveyor", "pallet"],
        mujoco.mjtObj.mjOBJ_JOINT: ["pallet_slide"],
        mujoco.mjtObj.mjOBJ_ACTUATOR: ["pallet_drive"],
        mujoco.mjtObj.mjOBJ_SITE: ["pallet"],
        mujoco.mjtObj.mjOBJ_GEOM: ["belt"],
    },
}


@pytest.mark.parametrize("rel", sorted(CONTRACT))
def test_named_elements_exist(rel: str) -> None:
    model = load(MODELS / rel)
    counts = {
        mujoco.mjtObj.mjOBJ_BODY: model.nbody,
        mujoco.mjtObj.mjOBJ_JOINT: model.njnt,
        mujoco.mjtObj.mjOBJ_ACTUATOR: model.nu,
        mujoco.mjtObj.mjOBJ_SITE: model.nsite,
        mujoco.mjtObj.mjOBJ_GEOM: model.ngeom,
        mujoco.mjtObj.mjOBJ_EQUALITY: model.neq,
    }
    for obj, wanted in CONTRACT[rel].items():
        missing = set(wanted) - names(model, obj, counts[obj])
        assert not missing, f"{rel}: missing {obj.name} {sorted(missing)}"
    if mujoco.mjtObj.mjOBJ_ACTUATOR in CONTRACT[rel]:
        order = [model.actuator(i).name for i in range(model.nu)]
        assert order == CONTRACT[rel][mujoco.mjtObj.mjOBJ_ACTUATOR]


# --------------------------------------------------------------------------------------------
# KUKA LWR 4+.


@pytest.fixture(scope="module")
def arm() -> mujoco.MjModel:
    return load(MODELS / "kuka_lwr4" / "scene.xml")


def flange_pose(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    site = data.site("attachment_site")
    return site.xpos.copy(), site.xmat.reshape(3, 3).copy()


def test_arm_straight_up_flange_height(arm: mujoco.MjModel) -> None:
    data = mujoco.MjData(arm)
    data.qpos[:] = 0.0
    mujoco.mj_forward(arm, data)
    base = data.body("base").xpos
    pos, rot = flange_pose(arm, data)
    expected = LWR_D_BASE_J2 + LWR_D_J2_J4 + LWR_D_J4_J6 + LWR_D_J6_FLANGE
    assert expected == pytest.approx(1.178)
    np.testing.assert_allclose(pos - base, [0.0, 0.0, expected], atol=1e-3)
    np.testing.assert_allclose(rot[:, 2], [0.0, 0.0, 1.0], atol=1e-9)  # z out of the flange


def test_arm_home_matches_independent_forward_kinematics(arm: mujoco.MjModel) -> None:
    data = mujoco.MjData(arm)
    mujoco.mj_resetDataKeyframe(arm, data, key_id(arm))
    np.testing.assert_allclose(data.qpos, LWR_HOME)
    mujoco.mj_forward(arm, data)
    pos, rot = flange_pose(arm, data)
    expected_pos, expected_rot = lwr_flange(LWR_HOME)
    base = data.body("base")
    base_rot = base.xmat.reshape(3, 3)
    np.testing.assert_allclose(base_rot.T @ (pos - base.xpos), expected_pos, atol=1e-6)
    np.testing.assert_allclose(base_rot.T @ rot, expected_rot, atol=1e-6)
    # Bent and not singular: the 6x7 flange Jacobian has full rank.
    jacp, jacr = np.zeros((3, arm.nv)), np.zeros((3, arm.nv))
    mujoco.mj_jacSite(arm, data, jacp, jacr, arm.site("attachment_site").id)
    singular_values = np.linalg.svd(np.vstack([jacp, jacr]), compute_uv=False)
    assert singular_values.min() > 0.05


def test_arm_random_configurations_match_forward_kinematics(arm: mujoco.MjModel) -> None:
    data = mujoco.MjData(arm)
    rng = np.random.default_rng(7)
    for _ in range(20):
        q = rng.uniform(*arm.jnt_range.T)
        data.qpos[:] = q
        mujoco.mj_kinematics(arm, data)
        pos, rot = flange_pose(arm, data)
        expected_pos, expected_rot = lwr_flange(q)
        np.testing.assert_allclose(pos - data.body("base").xpos, expected_pos, atol=1e-6)
        np.testing.assert_allclose(rot, expected_rot, atol=1e-6)


def test_arm_joint_limits_are_published(arm: mujoco.MjModel) -> None:
    assert [arm.joint(i).name for i in range(arm.njnt)] == ARM_JOINTS
    assert np.all(arm.jnt_limited)
    limits = np.deg2rad(LWR_LIMITS_DEG)
    np.testing.assert_allclose(arm.jnt_range, np.column_stack([-limits, limits]), atol=1e-5)
    np.testing.assert_allclose(arm.actuator_ctrlrange, arm.jnt_range)


def test_arm_axes(arm: mujoco.MjModel) -> None:
    axes = np.array([arm.joint(name).axis for name in ARM_JOINTS])
    z, y = [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]
    np.testing.assert_allclose(axes, [z, y, z, -np.array(y), z, y, z])


def test_arm_masses_torques_and_gains(arm: mujoco.MjModel) -> None:
    arm_ids = [arm.body(name).id for name in ARM_BODIES]
    assert arm.body_mass[arm_ids].sum() == pytest.approx(16.0, abs=1.0)
    for i in arm_ids:
        inertia = arm.body_inertia[i]
        assert np.all(inertia > 0)
        assert inertia.max() <= inertia.sum() - inertia.max() + 1e-12  # triangle inequality
    np.testing.assert_allclose(
        arm.actuator_forcerange, np.column_stack([-LWR_TORQUE_NM, LWR_TORQUE_NM])
    )
    np.testing.assert_allclose(arm.jnt_actfrcrange, arm.actuator_forcerange)
    kp = arm.actuator_gainprm[:, 0]
    assert np.all((kp >= 100) & (kp <= 5000))
    assert np.all(arm.actuator_biasprm[:, 2] < 0)  # velocity feedback (kv > 0)


def test_arm_home_has_no_self_collision(arm: mujoco.MjModel) -> None:
    data = mujoco.MjData(arm)
    reset_home(arm, data)
    assert data.ncon == 0


def test_arm_holds_home_and_tracks_steps_without_oscillating(arm: mujoco.MjModel) -> None:
    data = mujoco.MjData(arm)
    reset_home(arm, data)
    mujoco.mj_step(arm, data, nstep=1000)
    np.testing.assert_allclose(data.qpos, LWR_HOME, atol=1e-3)  # gravity is compensated
    step = np.full(7, 0.1)
    data.ctrl[:] = LWR_HOME + step
    trace = []
    for _ in range(1500):  # 3 s
        mujoco.mj_step(arm, data)
        trace.append(data.qpos.copy())
    progress = (np.array(trace) - LWR_HOME) / step
    assert progress.max() < 1.05, "overshoot above 5 %"
    np.testing.assert_allclose(data.qpos, LWR_HOME + step, atol=2e-3)


# --------------------------------------------------------------------------------------------
# Mobile base and mobile manipulator.


def test_mobile_manipulator_arm_is_the_standalone_arm(arm: mujoco.MjModel) -> None:
    mm = load(MODELS / "mobile_manipulator" / "mobile_manipulator.xml")
    for name in ARM_BODIES:
        a, b = arm.body(name), mm.body(name)
        if name != "base":
            np.testing.assert_allclose(a.pos, b.pos, err_msg=name)
            np.testing.assert_allclose(a.quat, b.quat, err_msg=name)
        for field in ("mass", "inertia", "ipos", "iquat"):
            np.testing.assert_allclose(getattr(a, field), getattr(b, field), err_msg=name)
        assert arm.body_gravcomp[a.id] == mm.body_gravcomp[b.id], name
        geoms_a = [g for g in range(arm.ngeom) if arm.geom_bodyid[g] == a.id]
        geoms_b = [g for g in range(mm.ngeom) if mm.geom_bodyid[g] == b.id]
        assert len(geoms_a) == len(geoms_b), name
        for ga, gb in zip(geoms_a, geoms_b, strict=True):
            for field in ("type", "size", "pos", "quat", "contype", "conaffinity", "group"):
                np.testing.assert_allclose(
                    getattr(arm.geom(ga), field), getattr(mm.geom(gb), field), err_msg=name
                )
    for name in ARM_JOINTS:
        a, b = arm.joint(name), mm.joint(name)
        for field in ("axis", "range", "armature", "damping"):
            np.testing.assert_allclose(getattr(a, field), getattr(b, field), err_msg=name)
        np.testing.assert_allclose(arm.jnt_actfrcrange[a.id], mm.jnt_actfrcrange[b.id])
        assert arm.jnt_actgravcomp[a.id] == mm.jnt_actgravcomp[b.id], name
    for name in ARM_ACTUATORS:
        a, b = arm.actuator(name), mm.actuator(name)
        for field in ("gainprm", "biasprm", "forcerange", "ctrlrange"):
            np.testing.assert_allclose(getattr(a, field), getattr(b, field), err_msg=name)
    np.testing.assert_allclose(mm.site("attachment_site").pos, arm.site("attachment_site").pos)


def test_mobile_manipulator_base_is_the_mobile_base() -> None:
    base = load(MODELS / "mobile_base" / "mobile_base.xml")
    mm = load(MODELS / "mobile_manipulator" / "mobile_manipulator.xml")
    a, b = base.body("mobile_base"), mm.body("mobile_base")
    for field in ("mass", "inertia", "ipos"):
        np.testing.assert_allclose(getattr(a, field), getattr(b, field))
    for name in ("base_x", "base_y", "base_yaw"):
        for field in ("type", "axis", "armature", "damping"):
            np.testing.assert_allclose(
                getattr(base.joint(name), field), getattr(mm.joint(name), field)
            )
    assert base.site("tray").pos[2] == pytest.approx(0.35)
    assert mm.site("tray").pos[2] == pytest.approx(0.35)


def test_mobile_base_footprint_and_tray() -> None:
    model = load(MODELS / "mobile_base" / "scene.xml")
    data = mujoco.MjData(model)
    reset_home(model, data)
    chassis = data.geom("chassis_collision")
    size = model.geom("chassis_collision").size
    np.testing.assert_allclose(2 * size[:2], [0.6, 0.45])
    assert chassis.xpos[2] - size[2] > 0.0  # clear of the floor: the joints carry it
    tray = model.geom("tray_surface")
    assert data.geom("tray_surface").xpos[2] + tray.size[2] == pytest.approx(0.35)
    np.testing.assert_allclose(data.site("tray").xpos, [0.0, 0.0, 0.35])


@pytest.mark.parametrize("rel", ["mobile_base/scene.xml", "mobile_manipulator/scene.xml"])
def test_mobile_base_tracks_pose_without_oscillating(rel: str) -> None:
    model = load(MODELS / rel)
    data = mujoco.MjData(model)
    reset_home(model, data)
    ids = [model.actuator(f"actuator_base_{a}").id for a in ("x", "y", "yaw")]
    qadr = [model.joint(f"base_{a}").qposadr[0] for a in ("x", "y", "yaw")]
    target = np.array([0.3, -0.2, 0.5])
    data.ctrl[ids] = target
    peak = np.zeros(3)
    for _ in range(2500):  # 5 s
        mujoco.mj_step(model, data)
        peak = np.maximum(peak, data.qpos[qadr] / target)
    assert peak.max() < 1.05
    np.testing.assert_allclose(data.qpos[qadr], target, atol=5e-3)
    if "attachment_site" in {model.site(i).name for i in range(model.nsite)}:
        arm_ids = [model.joint(n).qposadr[0] for n in ARM_JOINTS]
        np.testing.assert_allclose(data.qpos[arm_ids], LWR_HOME, atol=5e-3)


def test_mobile_manipulator_flange_straight_up() -> None:
    model = load(MODELS / "mobile_manipulator" / "scene.xml")
    data = mujoco.MjData(model)
    x, y, yaw = 0.4, -0.3, 0.7
    data.qpos[:] = 0.0
    data.qpos[:3] = [x, y, yaw]
    mujoco.mj_forward(model, data)
    mount = np.array([x, y, 0.0]) + rot_z(yaw) @ np.array([0.15, 0.0, 0.35])
    np.testing.assert_allclose(data.body("base").xpos, mount, atol=1e-9)
    np.testing.assert_allclose(
        data.site("attachment_site").xpos, mount + np.array([0.0, 0.0, 1.178]), atol=1e-3
    )
    reset_home(model, data)
    assert data.ncon == 0


# --------------------------------------------------------------------------------------------
# Gripper and the weld grasp.


def test_gripper_opening_and_tcp() -> None:
    model = load(MODELS / "gripper" / "gripper.xml")
    data = mujoco.MjData(model)

    def gap(travel: float) -> float:
        data.qpos[:] = travel
        mujoco.mj_kinematics(model, data)
        left = data.geom("left_pad").xpos[1] - model.geom("left_pad").size[1]
        right = data.geom("right_pad").xpos[1] + model.geom("right_pad").size[1]
        return float(left - right)

    low, high = model.actuator("gripper").ctrlrange
    assert gap(high) >= 0.07 + 0.02  # 7 cm cylinder (and 6 cm box) with 1 cm each side
    assert 0.0 < gap(low) < 0.01
    data.qpos[:] = high
    mujoco.mj_kinematics(model, data)
    tcp = data.site("tcp").xpos
    pad = data.geom("left_pad")
    assert abs(tcp[1]) < 1e-9
    assert abs(tcp[2] - pad.xpos[2]) <= model.geom("left_pad").size[2]


def test_gripper_fingers_move_together() -> None:
    model = load(MODELS / "gripper" / "scene.xml")
    data = mujoco.MjData(model)
    reset_home(model, data)
    for target in (0.01, 0.04, 0.0):
        data.ctrl[0] = target
        mujoco.mj_step(model, data, nstep=500)
        left = data.joint("left_finger_joint").qpos[0]
        right = data.joint("right_finger_joint").qpos[0]
        assert left == pytest.approx(target, abs=1e-3)
        assert right == pytest.approx(left, abs=1e-3)


def relative_pose(data: mujoco.MjData, body1: str, body2: str) -> tuple[np.ndarray, np.ndarray]:
    """Pose of body2 in the frame of body1."""
    b1, b2 = data.body(body1), data.body(body2)
    pos = b1.xmat.reshape(3, 3).T @ (b2.xpos - b1.xpos)
    inv = np.zeros(4)
    mujoco.mju_negQuat(inv, b1.xquat)
    quat = np.zeros(4)
    mujoco.mju_mulQuat(quat, inv, b2.xquat)
    return pos, quat


def switch_weld_on(model: mujoco.MjModel, data: mujoco.MjData, weld: int) -> None:
    """Freeze the current pose of body2 relative to body1 into the weld and activate it.

    eq_data of a weld: [0:3] anchor (a point in body2's frame), [3:6] where that anchor sits
    in body1's frame, [6:10] orientation of body2 relative to body1, [10] torque scale.
    """
    b1, b2 = data.body(model.eq_obj1id[weld]), data.body(model.eq_obj2id[weld])
    rot1 = b1.xmat.reshape(3, 3)
    anchor_world = b2.xpos + b2.xmat.reshape(3, 3) @ model.eq_data[weld, 0:3]
    model.eq_data[weld, 3:6] = rot1.T @ (anchor_world - b1.xpos)
    inv = np.zeros(4)
    mujoco.mju_negQuat(inv, b1.xquat)
    mujoco.mju_mulQuat(model.eq_data[weld, 6:10], inv, b2.xquat)
    data.eq_active[weld] = 1


def test_weld_grasp_holds_and_releases_object() -> None:
    """The scene builder's recipe: attach the gripper at the flange, add an inactive weld per
    object, and at grasp time copy the current relative pose into the weld and switch it on."""
    spec = mujoco.MjSpec.from_file(str(MODELS / "kuka_lwr4" / "scene.xml"))
    gripper = mujoco.MjSpec.from_file(str(MODELS / "gripper" / "gripper.xml"))
    spec.site("attachment_site").attach_body(gripper.body("gripper_base"), "gripper/", "")
    box = mujoco.MjSpec.from_file(str(MODELS / "objects" / "box.xml"))
    frame = spec.worldbody.add_frame(pos=[0.5, 0.5, 0.0])
    frame.attach_body(box.body("box"), "box/", "")
    weld_spec = spec.add_equality(
        name="grasp_box",
        type=mujoco.mjtEq.mjEQ_WELD,
        objtype=mujoco.mjtObj.mjOBJ_BODY,
        name1="gripper/gripper_base",
        name2="box/box",
        active=False,
        solref=[0.005, 1.0],  # stiffer than the default 0.02 s; at least 2 timesteps
    )
    weld_spec.data[0:3] = spec.site("box/grasp_centre").pos  # anchor the weld at the grasp point
    model = spec.compile()
    data = mujoco.MjData(model)
    reset_home(model, data)
    opening = model.actuator("gripper/gripper").ctrlrange[1]
    data.joint("gripper/left_finger_joint").qpos = opening
    data.joint("gripper/right_finger_joint").qpos = opening
    data.ctrl[model.actuator("gripper/gripper").id] = opening
    mujoco.mj_forward(model, data)

    # Put the box upright-relative-to-the-gripper with its grasp_centre on the tcp.
    tcp = data.site("gripper/tcp")
    flip = np.array([0.0, 1.0, 0.0, 0.0])  # half turn about x: box z against the approach
    tcp_quat = np.zeros(4)
    mujoco.mju_mat2Quat(tcp_quat, tcp.xmat)
    box_quat = np.zeros(4)
    mujoco.mju_mulQuat(box_quat, tcp_quat, flip)
    box_rot = np.zeros(9)
    mujoco.mju_quat2Mat(box_rot, box_quat)
    offset = model.site("box/grasp_centre").pos
    free = model.joint("box/box_joint").qposadr[0]
    data.qpos[free : free + 3] = tcp.xpos - box_rot.reshape(3, 3) @ offset
    data.qpos[free + 3 : free + 7] = box_quat
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.site("box/grasp_centre").xpos, tcp.xpos, atol=1e-9)

    weld = model.equality("grasp_box").id
    pos, quat = relative_pose(data, "gripper/gripper_base", "box/box")
    switch_weld_on(model, data, weld)
    mujoco.mj_step(model, data)
    np.testing.assert_allclose(
        relative_pose(data, "gripper/gripper_base", "box/box")[0], pos, atol=1e-4
    )  # switching on does not make the box jump

    data.ctrl[model.actuator("actuator1").id] = 0.8
    data.ctrl[model.actuator("actuator2").id] = 0.3
    mujoco.mj_step(model, data, nstep=1500)
    assert abs(data.joint("joint1").qpos[0] - 0.8) < 0.01  # the arm really moved
    held_pos, held_quat = relative_pose(data, "gripper/gripper_base", "box/box")
    np.testing.assert_allclose(held_pos, pos, atol=1e-3)
    assert abs(np.dot(held_quat, quat)) > np.cos(0.01 / 2)  # within 0.01 rad
    assert not warnings_raised(data)

    data.eq_active[weld] = 0
    z_before = data.body("box/box").xpos[2]
    mujoco.mj_step(model, data, nstep=100)
    assert data.body("box/box").xpos[2] < z_before - 0.03  # released: it falls


# --------------------------------------------------------------------------------------------
# Fixtures and conveyor.


def test_table_and_shelf_sites() -> None:
    table = load(MODELS / "table" / "table.xml")
    data = mujoco.MjData(table)
    mujoco.mj_forward(table, data)
    np.testing.assert_allclose(data.site("surface").xpos, [0.0, 0.0, 0.75])
    top = table.geom("table_top")
    np.testing.assert_allclose(2 * top.size[:2], [1.2, 0.8])
    assert data.geom("table_top").xpos[2] + top.size[2] == pytest.approx(0.75)

    shelf = load(MODELS / "shelf" / "shelf.xml")
    data = mujoco.MjData(shelf)
    mujoco.mj_forward(shelf, data)
    heights = [data.site(f"board{i}").xpos[2] for i in range(3)]
    assert heights == sorted(heights)
    for i, z in enumerate(heights):
        geom = shelf.geom(f"board{i}_geom")
        assert data.geom(f"board{i}_geom").xpos[2] + geom.size[2] == pytest.approx(z)


def test_conveyor_geometry_and_pallet_drive() -> None:
    model = load(MODELS / "conveyor" / "scene.xml")
    data = mujoco.MjData(model)
    reset_home(model, data)
    belt = model.geom("belt")
    np.testing.assert_allclose(2 * belt.size[:2], [2.0, 0.4])
    assert data.geom("belt").xpos[2] + belt.size[2] == pytest.approx(0.75)
    np.testing.assert_allclose(model.joint("pallet_slide").axis, [1.0, 0.0, 0.0])
    data.ctrl[model.actuator("pallet_drive").id] = 0.6
    mujoco.mj_step(model, data, nstep=2000)  # 4 s
    assert data.joint("pallet_slide").qpos[0] == pytest.approx(0.6, abs=5e-3)
    np.testing.assert_allclose(data.site("pallet").xpos[:2], [0.6, 0.0], atol=5e-3)
    assert data.site("pallet").xpos[2] > 0.75


# --------------------------------------------------------------------------------------------
# Objects.

OBJECT_MASS = {  # kg: (low, high)
    "cylinder": (0.2, 0.5),
    "ball": (0.05, 0.3),
    "box": (0.15, 0.4),
    "pitcher": (0.2, 0.8),
    "colander": (0.15, 0.6),
    "assembly_peg": (0.05, 0.3),
    "assembly_socket": (0.3, 1.5),
}


@pytest.mark.parametrize("path", OBJECT_FILES, ids=lambda p: p.stem)
def test_object_file(path: Path) -> None:
    model = load(path)
    name = path.stem
    assert model.nbody == 2 and model.body(1).name == name
    assert model.njnt == 1 and model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert model.joint(0).name == f"{name}_joint"
    assert model.site("grasp_centre").bodyid[0] == 1
    low, high = OBJECT_MASS[name]
    assert low <= model.body_mass[1] <= high
    assert np.all(model.body_inertia[1] > 0)


def test_object_dimensions() -> None:
    cyl = load(MODELS / "objects" / "cylinder.xml").geom("cylinder_collision")
    np.testing.assert_allclose(cyl.size[:2], [0.035, 0.07])  # radius, half height
    ball = load(MODELS / "objects" / "ball.xml").geom("ball_collision")
    assert ball.size[0] == pytest.approx(0.04)
    box = load(MODELS / "objects" / "box.xml").geom("box_collision")
    np.testing.assert_allclose(2 * box.size, [0.06, 0.06, 0.10])


def test_objects_scene_holds_every_object() -> None:
    model = load(MODELS / "objects" / "scene.xml")
    bodies = names(model, mujoco.mjtObj.mjOBJ_BODY, model.nbody)
    sites = names(model, mujoco.mjtObj.mjOBJ_SITE, model.nsite)
    for path in OBJECT_FILES:
        assert f"{path.stem}/{path.stem}" in bodies
        assert f"{path.stem}/grasp_centre" in sites
    np.testing.assert_allclose(model.key_qpos[key_id(model)], model.qpos0, atol=1e-6)
    data = mujoco.MjData(model)
    reset_home(model, data)
    start = data.xpos.copy()
    mujoco.mj_step(model, data, nstep=1000)
    np.testing.assert_allclose(data.xpos, start, atol=2e-3)  # everything rests on the floor


def peg_socket_penetration(peg_quat: np.ndarray) -> float:
    """Deepest peg-socket penetration (m, >= 0) with the peg frame on peg_target."""
    spec = mujoco.MjSpec()
    for name, pos in (("assembly_socket", [0.0, 0.0, 0.0]), ("assembly_peg", [0.5, 0.0, 0.0])):
        part = mujoco.MjSpec.from_file(str(MODELS / "objects" / f"{name}.xml"))
        spec.worldbody.add_frame(pos=pos).attach_body(part.body(name), f"{name}/", "")
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    target = data.site("assembly_socket/peg_target")
    free = model.joint("assembly_peg/assembly_peg_joint").qposadr[0]
    data.qpos[free : free + 3] = target.xpos
    data.qpos[free + 3 : free + 7] = peg_quat
    mujoco.mj_forward(model, data)
    depth = 0.0
    for contact in data.contact[: data.ncon]:
        depth = max(depth, -contact.dist)
    return depth


def test_assembly_peg_fits_socket_only_upright() -> None:
    assert peg_socket_penetration(np.array([1.0, 0.0, 0.0, 0.0])) < 1e-6
    lying = np.array([np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0])  # as in objects/scene.xml
    assert peg_socket_penetration(lying) > 0.005


def peg_tilt_after(tilt_deg: float, seconds: float = 2.0) -> float:
    """The upright peg's tilt [deg] after ``seconds`` on a floor, let go at rest on the edge of
    its foot with its top turned ``tilt_deg`` towards its leg (+x)."""
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1.0, 1.0, 0.1])
    part = mujoco.MjSpec.from_file(str(MODELS / "objects" / "assembly_peg.xml"))
    spec.worldbody.add_frame().attach_body(part.body("assembly_peg"), "peg/", "")
    model = spec.compile()
    data = mujoco.MjData(model)
    theta = np.radians(tilt_deg)
    data.qpos[:3] = [0.0, 0.0, 0.015 * np.sin(theta)]  # the foot's +x edge on the floor
    data.qpos[3:7] = [np.cos(theta / 2), 0.0, np.sin(theta / 2), 0.0]  # about +y
    mujoco.mj_step(model, data, nstep=round(seconds / model.opt.timestep))
    z_axis = data.xmat[model.body("peg/assembly_peg").id].reshape(3, 3)[:, 2]
    return float(np.degrees(np.arccos(np.clip(z_axis[2], -1.0, 1.0))))


def test_assembly_peg_stands_upright_on_its_foot() -> None:
    # its centre of mass lies over the stem's foot, 8 degrees of tilt from the foot's edge
    assert peg_tilt_after(0.0) < 0.5
    assert peg_tilt_after(6.0) < 0.5  # rights itself
    assert peg_tilt_after(10.0) > 30.0  # tips over onto its leg


# --------------------------------------------------------------------------------------------
# Rendering (headless EGL, set in conftest.py).


def test_offscreen_render_of_the_arm(arm: mujoco.MjModel) -> None:
    data = mujoco.MjData(arm)
    reset_home(arm, data)
    with mujoco.Renderer(arm, height=90, width=120) as renderer:
        renderer.update_scene(data)
        pixels = renderer.render()
    assert pixels.shape == (90, 120, 3)
    assert pixels.std() > 5.0
