"""Motion planning (mhandling.sim.motion): arm paths with OMPL, mobile-base paths on an
occupancy grid, time parameterisation, and the benchmark's figures."""

from __future__ import annotations

import dataclasses
import io
import math
import subprocess
import sys
import time

import mujoco
import numpy as np
import pytest
from rich.console import Console

from mhandling.bench.motion import bench_motion
from mhandling.errors import MhandlingError
from mhandling.io.resources import bundled_scenarios
from mhandling.io.scenario import load_scenario
from mhandling.sim.kinematics.ik import solve_ik
from mhandling.sim.motion import paths
from mhandling.sim.motion.arm import plan_arm
from mhandling.sim.motion.base import plan_base
from mhandling.sim.motion.errors import MotionError
from mhandling.sim.motion.grid import OccupancyGrid
from mhandling.sim.motion.paths import JointPath, time_parameterize
from mhandling.sim.motion.validity import ArmValidity
from mhandling.sim.scene.builder import Scene, build_scene

#: two configurations of KL whose straight segment collides (the arm sweeps from beside the
#: left workbench round to the mobile robot's side)
Q_A = np.array([-1.2, 0.9, 0.0, -1.0, 0.0, 0.8, 0.0])
Q_B = np.array([0.8, 0.6, 0.0, -0.5, 0.0, 0.8, 0.0])
RIGHT_EXCHANGE = (1.25, 0.0, math.pi / 2)
PENETRATION = 1e-4


@pytest.fixture(scope="module")
def scene() -> Scene:
    return build_scene(load_scenario(bundled_scenarios()["two_arms_two_mobiles"]))


@pytest.fixture(scope="module")
def crate_scene(scene: Scene) -> Scene:
    """The same factory with a crate across the room between the exchange areas."""
    spec = scene.spec.copy()
    spec.worldbody.add_geom(
        name="crate", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.3, 1.5, 0.4], pos=[0, 0, 0.4]
    )
    return dataclasses.replace(scene, spec=spec, model=spec.compile())


def arm_contacts(model: mujoco.MjModel, data: mujoco.MjData, prefix: str) -> list[str]:
    """Penetrating contacts of the whole model that involve a geom named ``prefix...``: an
    independent check on the original model, without the planner's filtered copy."""
    mujoco.mj_kinematics(model, data)
    mujoco.mj_collision(model, data)
    found = []
    for i in range(data.ncon):
        c = data.contact[i]
        names = [model.geom(int(g)).name for g in c.geom]
        if c.dist < -PENETRATION and any(n.startswith(prefix) for n in names):
            found.append(" ~ ".join(names))
    return found


def recheck_arm(scene_model: mujoco.MjModel, data: mujoco.MjData, path: JointPath) -> None:
    """Every configuration along the path, 0.005 rad apart, is free on the whole model."""
    probe = mujoco.MjData(scene_model)
    probe.qpos[:] = data.qpos
    adr = [scene_model.joint(j).qposadr[0] for j in path.joints]
    dense = path.dense(0.005)
    assert len(dense) > len(path.waypoints)
    for q in dense:
        probe.qpos[adr] = q
        hits = arm_contacts(scene_model, probe, "KL/")
        assert not hits, (q, hits)


def limits(model: mujoco.MjModel, joints: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    r = np.array([model.joint(j).range for j in joints])
    return r[:, 0], r[:, 1]


# ------------------------------------------------------------------------------------ arms


def test_validity_agrees_with_the_whole_model(scene: Scene) -> None:
    data = scene.data_at_home()
    check = ArmValidity(scene, data, "KL")
    assert check.joints == tuple(f"KL/joint{i}" for i in range(1, 8))
    assert check.is_valid(check.q0) and check.contacts(check.q0) == []
    rng = np.random.default_rng(0)
    probe = mujoco.MjData(scene.model)
    probe.qpos[:] = data.qpos
    adr = [scene.model.joint(j).qposadr[0] for j in check.joints]
    colliding = 0
    for _ in range(300):
        q = rng.uniform(check.lower, check.upper)
        probe.qpos[adr] = q
        free = not arm_contacts(scene.model, probe, "KL/")
        assert check.is_valid(q) == free
        colliding += not free
    assert 0 < colliding < 300
    # the data given is not touched
    assert np.array_equal(data.qpos, scene.data_at_home().qpos)


def test_segment_check_is_conservative(scene: Scene) -> None:
    data = scene.data_at_home()
    check = ArmValidity(scene, data, "KL")
    assert not check.segment_valid(Q_A, Q_B)
    rng = np.random.default_rng(2)
    free = 0
    for _ in range(40):
        a = check.random_valid(rng)
        assert a is not None
        b = np.clip(a + rng.normal(0.0, 0.4, 7), check.lower, check.upper)
        if not check.is_valid(b):
            continue
        if check.segment_valid(a, b):
            free += 1
            assert check.segment_valid(a, b, 0.005)  # nothing between the sampled points
    assert free > 5


def test_arm_path_is_collision_free_and_within_limits(scene: Scene) -> None:
    data = scene.data_at_home()
    path = plan_arm(scene, data, "KL", Q_B, q_start=Q_A)
    assert path.planner == "rrtconnect"
    assert path.joints == tuple(f"KL/joint{i}" for i in range(1, 8))
    assert np.array_equal(path.waypoints[0], Q_A) and np.array_equal(path.waypoints[-1], Q_B)
    assert len(path.waypoints) >= 3 and path.validity_checks > 0 and path.planning_time > 0
    lo, hi = limits(scene.model, path.joints)
    assert np.all(path.waypoints >= lo - 1e-9) and np.all(path.waypoints <= hi + 1e-9)
    recheck_arm(scene.model, data, path)


def test_rrt_star_plans_too(scene: Scene) -> None:
    data = scene.data_at_home()
    started = time.perf_counter()
    path = plan_arm(scene, data, "KL", Q_B, q_start=Q_A, planner="rrtstar", timeout=0.2)
    assert time.perf_counter() - started >= 0.2  # RRT* spends its whole budget
    assert path.planner == "rrtstar"
    assert np.array_equal(path.start, Q_A) and np.array_equal(path.goal, Q_B)
    recheck_arm(scene.model, data, path)


def test_start_at_the_current_pose_and_full_simplification(scene: Scene) -> None:
    data = scene.data_at_home()
    home = ArmValidity(scene, data, "KL").q0
    reduced = plan_arm(scene, data, "KL", Q_B, q_start=Q_A)
    full = plan_arm(scene, data, "KL", Q_B, q_start=Q_A, simplify="full")
    assert full.length <= reduced.length
    recheck_arm(scene.model, data, full)
    nearby = home + np.array([0.3, 0.1, 0.0, 0.2, 0.0, 0.0, 0.5])
    direct = plan_arm(scene, data, "KL", nearby)
    assert direct.planner == "direct" and np.array_equal(direct.start, home)
    assert np.array_equal(direct.waypoints, [home, nearby])


def test_goal_or_start_in_collision_names_the_contacts(scene: Scene) -> None:
    data = scene.data_at_home()
    into_mobile = ArmValidity(scene, data, "KL").q0.copy()
    into_mobile[1] = 2.0  # shoulder forward and down onto M1
    with pytest.raises(MotionError, match=r"KL: the goal configuration is in collision") as err:
        plan_arm(scene, data, "KL", into_mobile)
    assert isinstance(err.value, MhandlingError) and err.value.ee == "KL"
    assert any("M1/chassis_collision" in c for c in err.value.contacts)
    assert "M1/chassis_collision" in str(err.value)
    with pytest.raises(MotionError, match="the start configuration is in collision"):
        plan_arm(scene, data, "KL", Q_B, q_start=into_mobile)
    beyond = Q_B.copy()
    beyond[0] = 3.5
    with pytest.raises(MotionError, match=r"outside the joint limits.*KL/joint1 = 3\.500"):
        plan_arm(scene, data, "KL", beyond)
    with pytest.raises(MotionError, match="unknown planner"):
        plan_arm(scene, data, "KL", Q_B, planner="prm")  # type: ignore[arg-type]
    with pytest.raises(MotionError, match="no arm joints"):
        ArmValidity(scene, data, "M1")


def ring_around_upper_arm(scene: Scene) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The factory with a square ring around KL's upper arm at its home pose (the upper arm is
    anchored at the shoulder and longer than its distance to the ring: it cannot enter or
    leave the ring without passing through it)."""
    data = scene.data_at_home()
    shoulder = data.joint("KL/joint2").xanchor.copy()
    elbow = data.joint("KL/joint4").xanchor.copy()
    axis = (elbow - shoulder) / np.linalg.norm(elbow - shoulder)
    x = np.cross(axis, [1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    rot = np.column_stack([x, np.cross(axis, x), axis])
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot.ravel())
    spec = scene.spec.copy()
    ring = spec.worldbody.add_body(name="ring", pos=(shoulder + 0.25 * axis).tolist(), quat=quat)
    inner, half = 0.1, 0.015  # aperture half-size and bar half-thickness [m]
    for pos, size in (
        ([inner + half, 0, 0], [half, inner + 2 * half, half]),
        ([-inner - half, 0, 0], [half, inner + 2 * half, half]),
        ([0, inner + half, 0], [inner + 2 * half, half, half]),
        ([0, -inner - half, 0], [inner + 2 * half, half, half]),
    ):
        ring.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=size, pos=pos)
    model = spec.compile()
    ringed = mujoco.MjData(model)
    ringed.qpos[:] = data.qpos
    mujoco.mj_forward(model, ringed)
    return model, ringed


def test_a_goal_enclosed_by_an_obstacle_times_out(scene: Scene) -> None:
    model, data = ring_around_upper_arm(scene)
    check = ArmValidity(model, data, "KL")
    goal = check.q0.copy()  # the upper arm through the ring
    start = goal.copy()
    start[0] = 2.5  # turned away: the upper arm outside the ring
    assert check.is_valid(goal) and check.is_valid(start)
    started = time.perf_counter()
    with pytest.raises(MotionError, match=r"KL: no path found within 0\.3 s"):
        plan_arm(model, data, "KL", goal, q_start=start, timeout=0.3, validity=check)
    assert 0.3 <= time.perf_counter() - started < 3.0


def hold_in_gripper(scene: Scene, data: mujoco.MjData, obj: str) -> None:
    """Put ``obj`` (a cylinder) in KL's gripper: its grasp centre at the tool centre point."""
    model = scene.model
    site = data.site("KL/gripper/tcp")
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, site.xmat)
    local = model.site(f"{obj}/grasp_centre").pos
    adr = model.joint(f"{obj}/cylinder_joint").qposadr[0]
    data.qpos[adr : adr + 3] = site.xpos - site.xmat.reshape(3, 3) @ local
    data.qpos[adr + 3 : adr + 7] = quat
    mujoco.mj_forward(model, data)


def test_a_held_object_moves_with_the_gripper(scene: Scene) -> None:
    data = scene.data_at_home()
    hold_in_gripper(scene, data, "object2")
    others = ("object1", "object3")
    held = ArmValidity(scene, data, "KL", held_object="object2", ignore_objects=others)
    left_behind = ArmValidity(scene, data, "KL", ignore_objects=others)
    home = held.q0
    # the object inside the gripper counts only when it is not held
    assert held.is_valid(home)
    assert not left_behind.is_valid(home)
    assert any("object2/" in c for c in left_behind.contacts(home))
    # gripper pointing down 3 cm above the workbench: the held cylinder reaches into it
    joints = scene.end_effectors["KL"].joints
    low = solve_ik(
        scene.model, data, "KL/gripper/tcp", joints, [-1.75, 0.0, 0.78], target_axis=[0, 0, -1],
        seed=0, allowed_contacts=[("KL/", "object")],
    )  # fmt: skip
    assert low.success
    q_low = np.asarray(low.q)[[scene.model.joint(j).qposadr[0] for j in joints]]
    assert left_behind.is_valid(q_low)
    assert not held.is_valid(q_low)
    assert any("object2/" in c and "table_left/table_top" in c for c in held.contacts(q_low))
    with pytest.raises(MotionError, match=r"goal configuration is in collision.*object2"):
        plan_arm(scene, data, "KL", q_low, held_object="object2", ignore_objects=others)
    with pytest.raises(MotionError, match="held object 'nothing'"):
        ArmValidity(scene, data, "KL", held_object="nothing")


# ------------------------------------------------------------------------------- mobiles


def recheck_base(scene: Scene, data: mujoco.MjData, path: JointPath, ignore: str) -> None:
    """Every pose along the path (1 cm, 0.5° apart) is free for M1's geometry in 3D on the
    whole model; contacts with ``ignore`` (a robot left out of the plan) do not count."""
    model = scene.model
    probe = mujoco.MjData(model)
    probe.qpos[:] = data.qpos
    adr = [model.joint(j).qposadr[0] for j in path.joints]
    scale = np.array([1.0, 1.0, 0.2])  # 0.5° of yaw counts as 1 cm
    for a, b in zip(path.waypoints[:-1], path.waypoints[1:], strict=True):
        n = max(1, math.ceil(float(np.max(np.abs((b - a) * scale))) / 0.01))
        for s in np.linspace(0.0, 1.0, n + 1):
            probe.qpos[adr] = a + s * (b - a)
            hits = [h for h in arm_contacts(model, probe, "M1/") if ignore not in h]
            assert not hits, (a + s * (b - a), hits)


def test_occupancy_grid_of_the_factory(scene: Scene) -> None:
    data = scene.data_at_home()
    grid = OccupancyGrid.from_scene(scene, data, exclude=("M1", "M2"), z_band=(0.0, 0.8))
    x0, y0, x1, y1 = grid.bounds
    assert x0 < -2.4 and x1 > 2.65 and y0 < -0.6 and y1 > 0.6
    assert grid.obstacles(np.array([[-2.0, 0.0]])) == ["table_left"]
    assert grid.obstacles(np.array([[2.25, 0.3]])) == ["table_right"]
    assert grid.free(np.array([[0.0, 0.0], [1.25, 0.0]]))
    assert not grid.free(np.array([[x1 + 1.0, 0.0]]))
    assert "M1" not in grid.entities and "M2" not in grid.entities
    with_m2 = OccupancyGrid.from_scene(scene, data, exclude=("M1",), z_band=(0.0, 0.8))
    assert with_m2.obstacles(np.array([[1.25, 0.0]])) == ["M2"]
    grown = OccupancyGrid.from_scene(
        scene, data, exclude=("M1", "M2"), inflate=0.2, z_band=(0.0, 0.8)
    )
    assert grown.occupied.sum() > grid.occupied.sum()
    assert grown.obstacles(np.array([[-1.5, 0.71]])) == ["table_left"]  # 0.11 m off its edge
    assert grid.free(np.array([[-1.5, 0.71]]))


def test_a_point_on_a_cell_boundary_lies_in_the_same_cell_whatever_the_origin(
    scene: Scene,
) -> None:
    # the grid's extent (so its origin) follows where the mobile robots stand: a footprint
    # point on a cell boundary must not change cells with it (M2 parked aside once made its
    # goal at the left exchange area overlap KL's pedestal, and the run deadlocked)
    data = scene.data_at_home()
    grid = OccupancyGrid.from_scene(scene, data, exclude=("M1",), z_band=(0.0, 0.8))
    m2 = data.qpos[scene.model.jnt_qposadr[scene.model.joint("M2/base_y").id]]
    assert m2 == 0.0
    data.qpos[scene.model.jnt_qposadr[scene.model.joint("M2/base_y").id]] = -0.83
    mujoco.mj_forward(scene.model, data)
    moved = OccupancyGrid.from_scene(scene, data, exclude=("M1",), z_band=(0.0, 0.8))
    assert moved.origin != grid.origin
    r = grid.resolution
    on_lines = np.array([[k * r, j * r] for k in range(-40, 41, 3) for j in range(-10, 11)])
    for g in (grid, moved):
        i, j, inside = g.cells(on_lines)
        assert inside.all()
        # the cell whose lower corner is the point itself
        lower = np.column_stack((g.origin[0] + i * r, g.origin[1] + j * r))
        assert np.allclose(lower, on_lines, atol=1e-9)


def test_mobile_base_path_avoids_the_furniture(scene: Scene, crate_scene: Scene) -> None:
    data = scene.data_at_home()
    path = plan_base(scene, data, "M1", RIGHT_EXCHANGE, exclude=("M2",))
    assert path.joints == ("M1/base_x", "M1/base_y", "M1/base_yaw")
    assert np.allclose(path.start, [-1.25, 0.0, math.pi / 2])
    assert np.allclose(path.goal, RIGHT_EXCHANGE)
    recheck_base(scene, data, path, "M2/")
    # a crate across the room: around it
    crate_data = crate_scene.data_at_home()
    detour = plan_base(crate_scene, crate_data, "M1", RIGHT_EXCHANGE, exclude=("M2",))
    assert detour.planner == "rrtconnect" and len(detour.waypoints) >= 3
    assert np.allclose(detour.goal[:2], RIGHT_EXCHANGE[:2])
    assert math.isclose(
        math.remainder(detour.goal[2] - RIGHT_EXCHANGE[2], 2 * math.pi), 0.0, abs_tol=1e-9
    )
    assert np.max(np.abs(detour.waypoints[:, 1])) > 1.5  # past the crate's end
    recheck_base(crate_scene, crate_data, detour, "M2/")


def test_mobile_base_goal_inside_a_table_fails(scene: Scene) -> None:
    data = scene.data_at_home()
    with pytest.raises(MotionError, match=r"M1: the goal pose .* overlaps obstacles \(table_right"):
        plan_base(scene, data, "M1", (2.25, 0.0, 0.0), exclude=("M2",))
    with pytest.raises(MotionError, match=r"overlaps obstacles \(M2\)"):
        plan_base(scene, data, "M1", RIGHT_EXCHANGE)
    with pytest.raises(MotionError, match="not a mobile robot"):
        plan_base(scene, data, "KL", RIGHT_EXCHANGE)


def test_seeded_results_repeat(scene: Scene, crate_scene: Scene) -> None:
    data = scene.data_at_home()
    first = plan_arm(scene, data, "KL", Q_B, q_start=Q_A, seed=3)
    again = plan_arm(scene, data, "KL", Q_B, q_start=Q_A, seed=3)
    assert np.array_equal(first.waypoints, again.waypoints)
    crate_data = crate_scene.data_at_home()
    runs = [
        plan_base(crate_scene, crate_data, "M1", RIGHT_EXCHANGE, exclude=("M2",), seed=5)
        for _ in range(2)
    ]
    assert np.array_equal(runs[0].waypoints, runs[1].waypoints)


# ---------------------------------------------------------------------------------- timing


def finite_differences(traj: paths.Trajectory, dt: float) -> tuple[np.ndarray, np.ndarray]:
    ts = np.arange(0.0, traj.duration + dt, dt)
    q = traj.sample_many(ts)
    v = np.diff(q, axis=0) / dt
    a = np.diff(v, axis=0) / dt
    return v, a


def test_time_parameterisation_respects_the_limits(scene: Scene) -> None:
    path = plan_arm(scene, scene.data_at_home(), "KL", Q_B, q_start=Q_A)
    # a short extra segment never reaches its cruise speed
    tail = path.waypoints[-1] + np.array([0.02, 0, 0, 0, 0, 0, 0.01])
    path = JointPath(path.joints, np.vstack([path.waypoints, tail]))
    vmax = np.array(paths.ARM_VMAX)
    amax = np.array(paths.ARM_AMAX)
    traj = time_parameterize(path, vmax, amax)
    assert traj.duration == traj.times[-1] > 0
    for k, w in enumerate(path.waypoints):  # through every waypoint, at rest
        assert np.allclose(traj.sample(traj.times[k]), w, atol=1e-12)
        assert np.allclose(traj.velocity(traj.times[k]), 0.0, atol=1e-9)
    assert np.array_equal(traj.sample(-1.0), path.start)
    assert np.array_equal(traj.sample(traj.duration + 1.0), path.goal)
    dt = 1e-3
    v, a = finite_differences(traj, dt)
    assert np.all(np.abs(v) <= vmax * (1 + 1e-6) + 1e-9)
    assert np.all(np.abs(a) <= amax * (1 + 1e-6) + 1e-6)
    # the slowest joint sets each segment's time: it reaches its speed or its acceleration
    for k, (q0, q1) in enumerate(zip(path.waypoints[:-1], path.waypoints[1:], strict=True)):
        lower = float(np.max(np.abs(q1 - q0) / vmax))
        assert traj.times[k + 1] - traj.times[k] >= lower
    assert np.max(np.abs(v) / vmax) > 0.99  # some joint cruises at its limit
    # limits given as one number; the LWR limits by default
    slow = time_parameterize(path, 0.5, 1.0)
    assert np.all(np.abs(finite_differences(slow, dt)[0]) <= 0.5 + 1e-9)
    default = time_parameterize(path)
    assert math.isclose(default.duration, traj.duration)
    assert np.allclose(vmax, 0.7 * np.radians([110, 110, 128, 128, 204, 184, 184]))


def test_time_parameterisation_of_a_mobile_base() -> None:
    joints = ("M1/base_x", "M1/base_y", "M1/base_yaw")
    path = JointPath(joints, np.array([[0.0, 0.0, 0.0], [2.0, 2.0, 0.5], [2.0, 2.0, 2.0]]))
    traj = time_parameterize(path)
    v, a = finite_differences(traj, 1e-3)
    planar = np.linalg.norm(v[:, :2], axis=1)
    assert np.max(planar) <= paths.BASE_VMAX[0] + 1e-9  # speed in the plane, not per axis
    assert np.max(planar) > 0.99 * paths.BASE_VMAX[0]
    assert np.max(np.abs(v[:, 2])) <= paths.BASE_VMAX[2] + 1e-9
    assert np.max(np.linalg.norm(a[:, :2], axis=1)) <= paths.BASE_AMAX[0] + 1e-6
    assert np.allclose(traj.sample(traj.duration), path.goal)
    # without the group, each axis on its own
    per_axis = time_parameterize(path, groups=())
    assert per_axis.duration < traj.duration


# ------------------------------------------------------------------------------- benchmark


def test_bench_motion_reports_planning_and_check_costs(scene: Scene) -> None:
    out = io.StringIO()
    rows = bench_motion(
        {"two_arms_two_mobiles": scene},
        queries=4,
        blocked=2,
        checks=200,
        timeout=0.5,
        console=Console(file=out, width=100),
    )
    assert [r.ee for r in rows] == ["KL", "KR"]
    for r in rows:
        assert r.queries == 6 and r.blocked >= 2 and r.solved >= 4
        assert math.isfinite(r.median_ms) and r.median_ms > 0
        assert 0 < r.bare_us <= r.check_us * 1.5 and r.ompl_us > 0
        assert r.checks > 0
    text = out.getvalue()
    assert "RRT-Connect" in text and "is_valid" in text and "KR" in text


def test_planning_prints_nothing() -> None:
    code = (
        "import numpy as np\n"
        "from mhandling.io.resources import bundled_scenarios\n"
        "from mhandling.io.scenario import load_scenario\n"
        "from mhandling.sim.scene.builder import build_scene\n"
        "from mhandling.sim.motion.arm import plan_arm\n"
        "from mhandling.sim.motion.errors import MotionError\n"
        "s = build_scene(load_scenario(bundled_scenarios()['two_arms_two_mobiles']))\n"
        "d = s.data_at_home()\n"
        "a = np.array([-1.2, 0.9, 0.0, -1.0, 0.0, 0.8, 0.0])\n"
        "b = np.array([0.8, 0.6, 0.0, -0.5, 0.0, 0.8, 0.0])\n"
        "for seed in range(3):\n"
        "    plan_arm(s, d, 'KL', b, q_start=a, seed=seed)\n"
        "try:\n"
        "    plan_arm(s, d, 'KL', b, q_start=a, planner='rrtstar', timeout=0.05)\n"
        "except MotionError:\n"  # on a loaded machine 50 ms may not be enough: still silent
        "    pass\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True
    )
    assert done.stdout == "" and done.stderr == "", done.stderr[:500]


def test_the_best_of_several_arm_paths_is_the_fastest_of_their_seeds(scene: Scene) -> None:
    """``tries=3`` plans the paths of seeds s, s + 1000 and s + 2000 (each as ``tries=1``
    does) and keeps the one whose time-optimal motion is shortest."""
    from mhandling.sim.motion.arm import RUN_SIMPLIFY, RUN_TRIES, TRY_SEED_STEP
    from mhandling.sim.motion.timing import time_optimal

    assert RUN_TRIES == 3 and RUN_SIMPLIFY == "full"
    data = scene.data_at_home()

    def duration(path: JointPath) -> float:
        return time_optimal(path).duration

    singles = [
        plan_arm(scene, data, "KL", Q_B, q_start=Q_A, seed=7 + TRY_SEED_STEP * k, simplify="full")
        for k in range(3)
    ]
    best = plan_arm(scene, data, "KL", Q_B, q_start=Q_A, seed=7, simplify="full", tries=3)
    fastest = min(singles, key=duration)
    assert np.array_equal(best.waypoints, fastest.waypoints)
    assert duration(best) <= min(duration(p) for p in singles) + 1e-12
    recheck_arm(scene.model, data, best)
