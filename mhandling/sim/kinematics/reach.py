"""Cuboid approximations of the region an arm's tool centre point reaches.

:func:`reach_cuboid` samples an arm's joint space in a small scene (floor, arm, gripper;
:func:`reach_scene`), optionally with the gripper pointing down (top grasps), and returns one
axis-aligned cuboid in front of the arm whose test grid
:func:`~mhandling.sim.kinematics.ik.solve_ik` reaches (:class:`ReachResult`);
:func:`format_reach_yaml` writes it as a scenario ``reach`` entry.
Units: metres, radians.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Literal

import mujoco
import numpy as np

from mhandling.geometry import Box
from mhandling.io.resources import data_dir
from mhandling.sim.kinematics.ik import PENETRATION, arm_collision_pairs, solve_ik
from mhandling.sim.scene import names


@dataclass(frozen=True)
class ReachResult:
    """The outcome of :func:`reach_cuboid`.

    Attributes:
        box: the cuboid approximation of the reachable region, world frame [m].
        points: the tcp positions of the kept samples, shape ``(n, 3)``, world frame [m]:
            free of collision, above the floor and, for top grasps, with the gripper down.
        reachable_fraction: fraction of the final test grid inside ``box`` that
            :func:`solve_ik` reached.
    """

    box: Box
    points: np.ndarray
    reachable_fraction: float


#: the end-effector name of the scene :func:`reach_cuboid` builds
REACH_EE = "R"


#: name of the floor geom in that scene
FLOOR = "floor"


#: a posture of the LWR's seven joints from which top grasps in front of it converge fast
_ARM_HOME = (0.0, 0.5, 0.0, -1.2, 0.0, 0.9, 0.0)


_ASPECT = 2.0  # in the volume that picks the box, no side counts more than twice the shortest


_ROOTS = {"kuka_lwr4": "base", "mobile_manipulator": "mobile_base"}


def reach_spec(
    model_name: str = "kuka_lwr4", base: Sequence[float] = (0, 0, 0, 0)
) -> mujoco.MjSpec:
    """The scene of :func:`reach_cuboid`, not yet compiled (add obstacles to it at will).

    A floor (geom :data:`FLOOR`) and one arm ``model_name`` (``kuka_lwr4`` or
    ``mobile_manipulator``) attached with prefix ``R/`` at ``base`` = ``(x [m], y [m], z [m],
    yaw [deg])``, with the gripper at its ``attachment_site`` (prefix ``R/gripper/``), as
    ``docs/models/README.md`` shows; the integrator is implicitfast. A mobile manipulator's
    base joints are at 0 in ``qpos0``, which puts its chassis at ``base``.
    """
    if model_name not in _ROOTS:
        raise ValueError(f"reach_spec needs an arm model {sorted(_ROOTS)}, not {model_name!r}")
    x, y, z, yaw_deg = (float(v) for v in base)
    models = data_dir("models")
    spec = mujoco.MjSpec()
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.worldbody.add_geom(name=FLOOR, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5.0, 5.0, 0.1])
    arm = mujoco.MjSpec.from_file(str(models / model_name / f"{model_name}.xml"))
    half = math.radians(yaw_deg) / 2.0
    frame = spec.worldbody.add_frame(pos=[x, y, z], quat=[math.cos(half), 0.0, 0.0, math.sin(half)])
    frame.attach_body(arm.body(_ROOTS[model_name]), names.prefix(REACH_EE), "")
    gripper = mujoco.MjSpec.from_file(str(models / "gripper" / "gripper.xml"))
    spec.site(f"{names.prefix(REACH_EE)}attachment_site").attach_body(
        gripper.body("gripper_base"), names.gripper_prefix(REACH_EE), ""
    )
    return spec


def reach_scene(
    model_name: str = "kuka_lwr4", base: Sequence[float] = (0, 0, 0, 0)
) -> mujoco.MjModel:
    """:func:`reach_spec`, compiled."""
    model: mujoco.MjModel = reach_spec(model_name, base).compile()
    return model


def home_qpos(model: mujoco.MjModel, ee: str = REACH_EE) -> np.ndarray:
    """``qpos0`` with the arm of end-effector ``ee`` in a home posture (joints 2, 4 and 6 at
    0.5, -1.2 and 0.9 rad, the model's ``home`` key) and its fingers open."""
    q = model.qpos0.copy()
    for name, value in zip(names.arm_joints(ee), _ARM_HOME, strict=True):
        q[model.joint(name).qposadr[0]] = value
    for finger in ("left_finger_joint", "right_finger_joint"):
        j = model.joint(f"{names.gripper_prefix(ee)}{finger}")
        q[j.qposadr[0]] = j.range[1]
    return q


def _point_down(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    qadr: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    link5: int,
    link6: int,
    tilt: float,
) -> bool:
    """Set joints 5 and 6 of the LWR in ``data.qpos`` so that the tcp z axis points down,
    tilted by ``tilt`` [rad] about the joint 6 axis; False if the limits do not allow it.

    Joint 5 turns about the forearm (the z axis of ``link5``), joint 6 about the y axis of
    ``link5`` and joint 7 about the tool axis. Joint 5 makes the joint 6 axis horizontal (two
    solutions, half a turn apart; the first within limits is taken), then joint 6 turns the
    tool (the z axis of ``link6``) straight down.
    """
    data.qpos[qadr[4]] = 0.0
    mujoco.mj_kinematics(model, data)
    up = data.xmat[link5].reshape(3, 3)[2]  # world z in link5 coordinates
    base5 = math.atan2(up[1], up[0])
    for q5 in (base5, base5 - math.pi if base5 > 0 else base5 + math.pi):
        if not lo[4] <= q5 <= hi[4]:
            continue
        data.qpos[qadr[4]] = q5
        data.qpos[qadr[5]] = 0.0
        mujoco.mj_kinematics(model, data)
        u = data.xmat[link6].reshape(3, 3)[2]  # world z in link6 coordinates
        q6 = math.atan2(-u[0], -u[2]) + tilt
        if lo[5] <= q6 <= hi[5]:
            data.qpos[qadr[5]] = q6
            return True
    return False


def reach_cuboid(
    model_name: str = "kuka_lwr4",
    *,
    base: Sequence[float] = (0, 0, 0, 0),
    samples: int = 2000,
    seed: int = 0,
    quantile: float = 0.1,
    orientation: Literal["top", "any"] = "top",
    max_tilt_deg: float = 30.0,
    lattice: int = 6,
    min_reachable: float = 0.95,
    rounds: int = 3,
) -> ReachResult:
    """An axis-aligned cuboid in front of an arm that its tool centre point reaches.

    Method:

    1. Build :func:`reach_scene` (floor, arm at ``base`` = ``(x, y, z [m], yaw [deg])``,
       gripper) and draw ``samples`` joint configurations of the arm uniformly within its
       limits (seeded by ``seed``; fingers open). For ``orientation="top"``, joints 5 and 6
       are then solved so that the tcp z axis points straight down, tilted by a random angle
       of up to ``max_tilt_deg`` about the joint 6 axis (uniform joint samples point down
       within 30 degrees only about 2 % of the time); draws the limits do not allow are
       dropped.
    2. Keep the configurations free of penetrating contact (self and floor) with the tcp
       above the floor. Their tcp positions are ``points``.
    3. Keep the points in front of the arm, within 45 degrees of its forward direction (the
       yaw): one box around the base would hold the arm itself. Trim ``quantile / 2`` of them
       at each end of each axis; the box between those quantiles is the first guess. When the
       arm faces along x or y (yaw a multiple of 90 degrees), the box is kept symmetric about
       its forward line, as the arm is, here and in step 5.
    4. Lay a ``lattice`` x ``lattice`` x ``lattice`` grid of points over the first guess and
       check each with :func:`solve_ik`: within 1 mm, for top grasps with the tcp z axis aimed
       straight down (and within ``max_tilt_deg``), self and floor collisions avoided during
       the iterations and none at the end, starting from a home posture turned towards the
       point, with two random restarts.
    5. The box is the sub-box of that grid (its corners on grid points, at least two points
       per axis) of the largest volume in which at least ``min_reachable`` of the grid points
       were reached, found exhaustively with prefix sums. In that volume no side counts for
       more than twice the shortest one: the top-grasp region of an arm is a thick shell
       around its shoulder, and a plain largest volume picks thin slabs along the shell.
    6. Repeat 4 and 5 ``rounds`` times in all, each time with a new grid over the last box
       grown by one grid spacing on every side, so the box's faces settle at a finer step.
       ``reachable_fraction`` refers to the last grid.

    Args:
        model_name: ``kuka_lwr4`` or ``mobile_manipulator`` (its base joints held at 0).
        base: ``(x [m], y [m], z [m], yaw [deg])`` of the model's root body.
        samples: joint configurations drawn.
        seed: seed of the sampling and of the IK restarts; the result repeats for a seed.
        quantile: fraction of the front points trimmed per axis (half at each end).
        orientation: ``"top"`` (gripper pointing down) or ``"any"``.
        max_tilt_deg: largest angle [deg] between the tcp z axis and straight down for top
            grasps.
        lattice: grid points per axis over the first guess (at least 2).
        min_reachable: fraction of the grid points in the box that must be reached.
        rounds: grids checked: ``rounds * lattice**3`` IK problems, about 1 ms each when
            reached and 10 to 20 ms when not (3 to 5 s in all with the defaults).

    Returns:
        The :class:`ReachResult`: the box, the kept sample points and the fraction of the
        grid points inside the box that were reached.
    """
    if orientation not in ("top", "any"):
        raise ValueError(f"orientation must be 'top' or 'any', not {orientation!r}")
    if lattice < 2:
        raise ValueError("lattice needs at least 2 points per axis")
    model = reach_scene(model_name, base)
    data = mujoco.MjData(model)
    joints = names.arm_joints(REACH_EE)
    tcp = names.tcp_site(REACH_EE)
    site_id = model.site(tcp).id
    home = home_qpos(model)
    data.qpos[:] = home
    qadr = np.array([model.joint(j).qposadr[0] for j in joints])
    lo = np.array([model.joint(j).range[0] for j in joints])
    hi = np.array([model.joint(j).range[1] for j in joints])

    # 1-2: sample
    rng = np.random.default_rng(seed)
    link5 = model.body(f"{names.prefix(REACH_EE)}link5").id
    link6 = model.body(f"{names.prefix(REACH_EE)}link6").id
    max_tilt = math.radians(max_tilt_deg)
    kept = []
    for q in rng.uniform(lo, hi, size=(samples, len(joints))):
        data.qpos[qadr] = q
        if orientation == "top" and not _point_down(
            model, data, qadr, lo, hi, link5, link6, rng.uniform(-max_tilt, max_tilt)
        ):
            continue
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        if data.ncon and np.any(data.contact.dist[: data.ncon] < -PENETRATION):
            continue
        p = data.site_xpos[site_id]
        if p[2] <= 0.0:
            continue
        kept.append(p.copy())
    points = np.array(kept).reshape(-1, 3)

    # 3: first guess from the points in front of the base
    yaw = math.radians(float(base[3]))
    dx, dy = points[:, 0] - float(base[0]), points[:, 1] - float(base[1])
    ahead = dx * math.cos(yaw) + dy * math.sin(yaw)
    aside = -dx * math.sin(yaw) + dy * math.cos(yaw)
    front = points[ahead > np.abs(aside)]
    if len(front) < 10:
        raise ValueError(f"only {len(front)} sample points in front of the arm; raise samples")
    box_lo = np.quantile(front, quantile / 2.0, axis=0)
    box_hi = np.quantile(front, 1.0 - quantile / 2.0, axis=0)
    # an arm facing along x or y is mirror-symmetric about its forward line: so is the box
    quarter = float(base[3]) / 90.0
    mirror: int | None = None
    if abs(quarter - round(quarter)) < 1e-9:
        mirror = 1 if round(quarter) % 2 == 0 else 0  # the lateral world axis
        centre = float(base[mirror])
        half = max(centre - box_lo[mirror], box_hi[mirror] - centre)
        box_lo[mirror], box_hi[mirror] = centre - half, centre + half

    # 4-5: check a grid with IK and take its largest well-reached sub-box; refine
    pairs = arm_collision_pairs(model, names.prefix(REACH_EE), [FLOOR])
    target_axis = (0.0, 0.0, -1.0) if orientation == "top" else None

    def reached(p: np.ndarray) -> bool:
        q0 = home[qadr].copy()
        q0[0] = _wrap(math.atan2(p[1] - float(base[1]), p[0] - float(base[0])) - yaw)
        return solve_ik(
            model,
            data,
            tcp,
            joints,
            p,
            target_axis=target_axis,
            q0=q0,
            max_iters=100,
            rot_tol=max_tilt,
            collision_pairs=pairs,
            seed=seed,
            restarts=2,
        ).success

    fraction = 0.0
    for round_ in range(rounds):
        axes = [np.linspace(box_lo[i], box_hi[i], lattice) for i in range(3)]
        ok = np.zeros((lattice, lattice, lattice), dtype=int)
        for idx in np.ndindex(ok.shape):
            ok[idx] = reached(np.array([axes[d][idx[d]] for d in range(3)]))
        (i0, i1), (j0, j1), (k0, k1) = _largest_sub_box(ok, axes, min_reachable, mirror)
        fraction = float(ok[i0 : i1 + 1, j0 : j1 + 1, k0 : k1 + 1].mean())
        box_lo = np.array([axes[0][i0], axes[1][j0], axes[2][k0]])
        box_hi = np.array([axes[0][i1], axes[1][j1], axes[2][k1]])
        if round_ + 1 < rounds:  # the next grid: this box grown by one spacing per side
            spacing = np.array([axes[d][1] - axes[d][0] for d in range(3)])
            box_lo, box_hi = box_lo - spacing, box_hi + spacing
    box = Box(
        (float(box_lo[0]), float(box_lo[1]), float(box_lo[2])),
        (float(box_hi[0]), float(box_hi[1]), float(box_hi[2])),
    )
    return ReachResult(box=box, points=points, reachable_fraction=fraction)


def _wrap(angle: float) -> float:
    """``angle`` [rad] wrapped into [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _largest_sub_box(
    ok: np.ndarray, axes: Sequence[np.ndarray], min_reachable: float, mirror: int | None = None
) -> tuple[tuple[int, int], tuple[int, int], tuple[int, int]]:
    """Inclusive index ranges of the grid sub-box of largest volume (each side counted at
    most :data:`_ASPECT` times the shortest; at least two grid points per axis) in which at
    least ``min_reachable`` of the grid points are reached; ties go to more points, then to
    the first in index order. Without such a box, the sub-box with
    the largest reached fraction. Along axis ``mirror`` only ranges symmetric about the
    grid's middle are considered. Prefix sums make each candidate O(1)."""
    n = ok.shape
    s = np.zeros((n[0] + 1, n[1] + 1, n[2] + 1), dtype=int)
    s[1:, 1:, 1:] = ok.cumsum(0).cumsum(1).cumsum(2)

    def count(i0: int, i1: int, j0: int, j1: int, k0: int, k1: int) -> int:
        i1, j1, k1 = i1 + 1, j1 + 1, k1 + 1
        return int(
            s[i1, j1, k1]
            - s[i0, j1, k1]
            - s[i1, j0, k1]
            - s[i1, j1, k0]
            + s[i0, j0, k1]
            + s[i0, j1, k0]
            + s[i1, j0, k0]
            - s[i0, j0, k0]
        )

    spans = [
        [
            (a, b)
            for a in range(n[d])
            for b in range(a + 1, n[d])
            if d != mirror or a + b == n[d] - 1
        ]
        for d in range(3)
    ]
    best_key: tuple[float, ...] | None = None
    best = ((0, 1), (0, 1), (0, 1))
    for i0, i1 in spans[0]:
        for j0, j1 in spans[1]:
            for k0, k1 in spans[2]:
                points = (i1 - i0 + 1) * (j1 - j0 + 1) * (k1 - k0 + 1)
                fraction = count(i0, i1, j0, j1, k0, k1) / points
                sides = (
                    axes[0][i1] - axes[0][i0],
                    axes[1][j1] - axes[1][j0],
                    axes[2][k1] - axes[2][k0],
                )
                cap = _ASPECT * min(sides)
                volume = math.prod(min(side, cap) for side in sides)
                feasible = fraction >= min_reachable - 1e-12
                key = (1.0, volume, points) if feasible else (0.0, fraction, volume)
                if best_key is None or key > best_key:
                    best_key, best = key, ((i0, i1), (j0, j1), (k0, k1))
    return best


def _fmt(v: float) -> str:
    s = f"{v:.2f}".rstrip("0")
    s = s + "0" if s.endswith(".") else s
    return "0.0" if s == "-0.0" else s


def format_reach_yaml(box: Box | Iterable[Box]) -> str:
    """The ``reach`` entries of a scenario file for one or more boxes, one line each:
    ``- {min: [x, y, z], max: [x, y, z]}`` [m], rounded inwards to centimetres (``min`` up,
    ``max`` down) so that the written box stays inside the given one; an axis shorter than
    2 cm is rounded to the nearest centimetre instead."""
    boxes = [box] if isinstance(box, Box) else list(box)
    lines = []
    for b in boxes:
        lo = [math.ceil(round(v * 100.0, 6)) / 100.0 for v in b.lo]
        hi = [math.floor(round(v * 100.0, 6)) / 100.0 for v in b.hi]
        for i in range(3):
            if lo[i] >= hi[i]:
                lo[i], hi[i] = round(b.lo[i], 2), round(b.hi[i], 2)
        lo_s = ", ".join(_fmt(v) for v in lo)
        hi_s = ", ".join(_fmt(v) for v in hi)
        lines.append(f"- {{min: [{lo_s}], max: [{hi_s}]}}")
    return "\n".join(lines)
