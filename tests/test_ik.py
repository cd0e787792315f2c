"""Inverse kinematics (mhandling.sim.kinematics.ik) and the reach cuboids built on it.

Every result is checked independently: forward kinematics and MuJoCo's own contact detection at
the returned configuration, and the joint ranges of the model. The timing test prints the IK
time per pose and per iteration (run with ``-s`` to see it); it asserts no time.
"""

from __future__ import annotations

import math
import time

import mujoco
import numpy as np
import pytest
import yaml

from mhandling.geometry import Box
from mhandling.sim.kinematics import ik, reach
from mhandling.sim.scene import names

EE = reach.REACH_EE
TCP = names.tcp_site(EE)
ARM = names.arm_joints(EE)
BASE = (0.0, 0.0, 0.4, 0.0)  # an arm on a 0.4 m pedestal, facing +x


def _scene(spec: mujoco.MjSpec) -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = spec.compile()
    data = mujoco.MjData(model)
    data.qpos[:] = reach.home_qpos(model)
    mujoco.mj_forward(model, data)
    return model, data


@pytest.fixture(scope="module")
def arm() -> tuple[mujoco.MjModel, mujoco.MjData]:
    return _scene(reach.reach_spec("kuka_lwr4", BASE))


@pytest.fixture(scope="module")
def walled() -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The arm with a thin wall in front of it in the plane y = 0; the arm starts turned to
    the +y side of the wall (joint 1 at 0.6 rad)."""
    spec = reach.reach_spec("kuka_lwr4", BASE)
    spec.worldbody.add_geom(
        name="wall", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.3, 0.02, 0.4], pos=[0.6, 0.0, 0.8]
    )
    model, data = _scene(spec)
    data.qpos[model.joint(ARM[0]).qposadr[0]] = 0.6
    mujoco.mj_forward(model, data)
    assert data.site(TCP).xpos[1] > 0.3 and data.ncon == 0
    return model, data


def _fk(model: mujoco.MjModel, q: np.ndarray) -> mujoco.MjData:
    data = mujoco.MjData(model)
    data.qpos[:] = q
    mujoco.mj_forward(model, data)
    return data


def _within_ranges(model: mujoco.MjModel, q: np.ndarray, joints: list[str]) -> bool:
    for name in joints:
        j = model.joint(name)
        if (
            model.jnt_limited[j.id]
            and not j.range[0] - 1e-9 <= q[j.qposadr[0]] <= j.range[1] + 1e-9
        ):
            return False
    return True


def _penetrations(model: mujoco.MjModel, q: np.ndarray) -> list[tuple[str, str]]:
    data = _fk(model, q)
    return [
        (model.geom(c.geom[0]).name, model.geom(c.geom[1]).name)
        for c in data.contact[: data.ncon]
        if c.dist < -ik.PENETRATION
    ]


@pytest.mark.parametrize(
    "target", [(0.5, 0.0, 0.6), (0.4, 0.3, 0.8), (0.6, -0.2, 0.4), (0.3, 0.0, 1.0)]
)
def test_reaches_points_in_front_within_a_millimetre(arm, target) -> None:
    model, data = arm
    q_before = data.qpos.copy()
    pairs = ik.arm_collision_pairs(model, names.prefix(EE), [reach.FLOOR])
    r = ik.solve_ik(model, data, TCP, ARM, target, collision_pairs=pairs)
    assert r.success and r.in_limits and r.collision_free and r.contacts == []
    assert r.pos_error <= 1e-3 and r.rot_error == 0.0
    assert np.linalg.norm(_fk(model, r.q).site(TCP).xpos - target) <= 1e-3
    assert _within_ranges(model, r.q, ARM)
    assert _penetrations(model, r.q) == []
    np.testing.assert_array_equal(data.qpos, q_before)  # the caller's data is left alone


def test_a_solution_inside_an_obstacle_is_reported_not_hidden(arm) -> None:
    """Without avoidance pairs, a target under the floor is reached in position but the
    gripper is inside the floor: the result says so instead of claiming success."""
    model, data = arm
    r = ik.solve_ik(model, data, TCP, ARM, (0.5, 0.0, -0.02))
    _consistent(model, r)
    assert r.pos_error <= 1e-3
    assert not r.success and not r.collision_free
    assert any("floor" in c for c in r.contacts)


def test_point_out_of_reach_fails_clearly(arm) -> None:
    model, data = arm
    r = ik.solve_ik(model, data, TCP, ARM, (2.0, 0.0, 0.6), restarts=2)
    assert not r.success
    assert r.pos_error > 0.9  # shoulder to target 2 m, shoulder to tcp at most 0.99 m
    assert r.attempts == 3 and r.iterations <= 3 * 200
    assert r.in_limits and _within_ranges(model, r.q, ARM)
    assert r.q.shape == (model.nq,)


def test_only_the_listed_joints_move(arm) -> None:
    model, data = arm
    joints = ARM[:4]
    r = ik.solve_ik(model, data, TCP, joints, (0.55, 0.1, 0.5), q0=[0.1, 0.6, 0.0, -1.0])
    moving = {model.joint(j).qposadr[0] for j in joints}
    frozen = [i for i in range(model.nq) if i not in moving]
    np.testing.assert_array_equal(r.q[frozen], data.qpos[frozen])
    assert r.success and r.pos_error <= 1e-3


@pytest.mark.parametrize("how", ["quat", "axis"])
def test_orientation_target_points_the_tcp_down(arm, how) -> None:
    model, data = arm
    target = (0.5, 0.1, 0.45)
    if how == "quat":  # half a turn about x: the tcp z axis along -z
        r = ik.solve_ik(model, data, TCP, ARM, target, (0.0, 1.0, 0.0, 0.0))
    else:
        r = ik.solve_ik(model, data, TCP, ARM, target, target_axis=(0.0, 0.0, -1.0))
    assert r.success and r.pos_error <= 1e-3 and r.rot_error <= 1e-2
    site = _fk(model, r.q).site(TCP)
    z_axis = site.xmat.reshape(3, 3)[:, 2]
    assert z_axis @ np.array([0.0, 0.0, -1.0]) >= math.cos(1e-2)
    if how == "quat":
        x_axis = site.xmat.reshape(3, 3)[:, 0]
        assert x_axis @ np.array([1.0, 0.0, 0.0]) >= math.cos(1e-2)


def _consistent(model: mujoco.MjModel, r: ik.IKResult) -> None:
    """The result never hides a penetration: its flags match MuJoCo's contacts at r.q."""
    found = _penetrations(model, r.q)
    assert r.collision_free == (not found)
    assert bool(r.contacts) == bool(found)
    if r.success:
        assert found == []


@pytest.mark.parametrize("target", [(0.55, -0.3, 0.6), (0.6, -0.21, 0.73), (0.66, -0.29, 0.55)])
def test_obstacle_between_start_and_target(walled, target) -> None:
    model, data = walled
    pairs = ik.arm_collision_pairs(model, names.prefix(EE), ["wall", reach.FLOOR])
    # with collision avoidance for every pair, no attempt ends penetrating anything
    guarded = ik.solve_ik(model, data, TCP, ARM, target, collision_pairs=pairs, restarts=0)
    _consistent(model, guarded)
    assert guarded.collision_free
    # restarts from other postures find a way around the wall
    r = ik.solve_ik(model, data, TCP, ARM, target, collision_pairs=pairs)
    _consistent(model, r)
    assert r.success
    # without avoidance the result may penetrate, but then says so
    for restarts in (0, 4):
        _consistent(model, ik.solve_ik(model, data, TCP, ARM, target, restarts=restarts))


def test_target_inside_an_obstacle_is_reported(walled) -> None:
    model, data = walled
    r = ik.solve_ik(model, data, TCP, ARM, (0.5, 0.0, 0.7), restarts=1)
    _consistent(model, r)
    assert not r.success and not r.collision_free
    assert r.pos_error <= 1e-3
    assert any("wall" in c for c in r.contacts)
    # the caller may allow contacts with the wall
    allowed = ik.solve_ik(
        model,
        data,
        TCP,
        ARM,
        (0.5, 0.0, 0.7),
        restarts=1,
        allowed_contacts=[("wall", names.prefix(EE))],
    )
    assert not any("wall" in c for c in allowed.contacts)


def test_mobile_manipulator_moves_its_base_to_reach_far(arm) -> None:
    model, data = _scene(reach.reach_spec("mobile_manipulator", (0.0, 0.0, 0.0, 0.0)))
    target = (2.0, 0.5, 0.6)
    fixed = ik.solve_ik(model, data, TCP, ARM, target, restarts=1)
    assert not fixed.success and fixed.pos_error > 0.5
    joints = names.base_joints(EE) + ARM
    r = ik.solve_ik(model, data, TCP, joints, target)
    assert r.success and r.pos_error <= 1e-3 and r.collision_free
    base_xy = r.q[[model.joint(j).qposadr[0] for j in names.base_joints(EE)[:2]]]
    assert np.linalg.norm(base_xy) > 0.5
    assert np.linalg.norm(_fk(model, r.q).site(TCP).xpos - target) <= 1e-3
    down = ik.solve_ik(model, data, TCP, joints, (-1.5, 1.5, 0.5), target_axis=(0, 0, -1))
    assert down.success and down.rot_error <= 1e-2


def test_reach_cuboid_top_grasps() -> None:
    r = reach.reach_cuboid("kuka_lwr4", base=BASE)
    assert r.box.contains((0.5, 0.0, 0.3))
    assert not r.box.contains((2.0, 0.0, 0.3))
    assert r.reachable_fraction >= 0.95
    assert r.points.ndim == 2 and r.points.shape[1] == 3 and len(r.points) > 100
    assert np.all(r.points[:, 2] > 0.0)
    # the box lies in front of the arm
    assert r.box.lo[0] > BASE[0]
    line = reach.format_reach_yaml(r.box)
    entry = yaml.safe_load(f"reach:\n  {line}\n")["reach"][0]
    assert all(lo < hi for lo, hi in zip(entry["min"], entry["max"], strict=True))
    assert r.box.contains_box(Box(tuple(entry["min"]), tuple(entry["max"])))
    print(f"\nreach cuboid (top grasps) at base {BASE}: {line}")


def test_reach_cuboid_is_deterministic_for_a_seed() -> None:
    kw = dict(base=(1.0, -0.5, 0.4, 90.0), samples=400, lattice=4, rounds=1, orientation="any")
    a = reach.reach_cuboid("kuka_lwr4", seed=3, **kw)
    b = reach.reach_cuboid("kuka_lwr4", seed=3, **kw)
    assert a.box == b.box and a.reachable_fraction == b.reachable_fraction
    np.testing.assert_array_equal(a.points, b.points)
    assert a.box.lo[1] > -0.5  # facing +y: in front of the base
    c = reach.reach_cuboid("kuka_lwr4", seed=4, **kw)
    assert not np.array_equal(a.points, c.points)


def test_format_reach_yaml_rounds_inwards_to_centimetres() -> None:
    box = Box((0.123, -0.456, 0.3), (0.789, 0.5, 1.0))
    assert reach.format_reach_yaml(box) == "- {min: [0.13, -0.45, 0.3], max: [0.78, 0.5, 1.0]}"
    two = reach.format_reach_yaml([box, Box((-0.004, 0.0, 0.0), (0.004, 1.0, 2.0))])
    assert two.splitlines()[1] == "- {min: [0.0, 0.0, 0.0], max: [0.0, 1.0, 2.0]}"


def test_ik_time_per_pose(arm) -> None:
    """Targets from random collision-free postures: the time per pose and per iteration."""
    model, data = arm
    rng = np.random.default_rng(7)
    lo, hi = (np.array([model.joint(j).range[i] for j in ARM]) for i in (0, 1))
    scratch = mujoco.MjData(model)
    scratch.qpos[:] = data.qpos
    adr = [model.joint(j).qposadr[0] for j in ARM]
    targets = []
    while len(targets) < 40:
        scratch.qpos[adr] = rng.uniform(0.95 * lo, 0.95 * hi)
        mujoco.mj_forward(model, scratch)
        if scratch.ncon or scratch.site(TCP).xpos[2] < 0.05:
            continue
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, scratch.site(TCP).xmat)
        targets.append((scratch.site(TCP).xpos.copy(), quat))
    pairs = ik.arm_collision_pairs(model, names.prefix(EE), [reach.FLOOR])
    lines = []
    for label, kwargs in [
        ("position", {}),
        ("position + orientation", {"quat": True}),
        ("position + orientation, collision pairs", {"quat": True, "pairs": pairs}),
    ]:
        ok = first = iters = 0
        elapsed = 0.0
        for pos, quat in targets:
            t0 = time.perf_counter()
            r = ik.solve_ik(
                model,
                data,
                TCP,
                ARM,
                pos,
                quat if kwargs.get("quat") else None,
                collision_pairs=kwargs.get("pairs"),
            )
            elapsed += time.perf_counter() - t0
            ok += r.success
            first += r.success and r.attempts == 1
            iters += r.iterations
        n = len(targets)
        lines.append(
            f"{label}: {ok}/{n} solved ({first} at the first attempt), "
            f"{1e3 * elapsed / n:.2f} ms per pose, {iters / n:.1f} iterations per pose, "
            f"{1e6 * elapsed / max(iters, 1):.0f} us per iteration"
        )
        assert ok >= 0.85 * n
    print("\nIK on a 7-joint LWR, targets from random postures:\n  " + "\n  ".join(lines))
