"""Inverse kinematics with mink, and cuboid approximations of an arm's reachable region.

:func:`solve_ik` moves a site (usually a gripper's tool centre point) to a target position,
optionally with a target orientation (a full quaternion) or a target direction of the site's
z axis (rotation about it left free). Only the listed joints move; joint limits are kept and,
for the geom pairs given, collisions are avoided during the iterations. The result reports the
remaining errors, whether the joints are within their limits and which penetrating contacts
the moving bodies make, so a failure is always explicit.

:func:`reach_cuboid` samples an arm's joint space in a small scene (floor, arm, gripper) and
approximates the region its tool centre point reaches, optionally with the gripper pointing
down (top grasps), by one axis-aligned cuboid in front of the arm whose test grid is checked
with :func:`solve_ik`. :func:`format_reach_yaml` writes such a cuboid as a scenario ``reach``
entry.

Units: lengths in metres, angles in radians unless a name says degrees; quaternions are
MuJoCo's ``(w, x, y, z)``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Literal

import mink
import mujoco
import numpy as np
import numpy.typing as npt

from mhandling.geometry import Box
from mhandling.io.resources import data_dir
from mhandling.sim.scene import names

#: a contact deeper than this [m] (a negative distance) counts as a penetration
PENETRATION = 1e-4
#: the QP solver mink hands the problems to
SOLVER = "daqp"

_DT = 1.0  # the QP's time step [s]: with 1 s, a velocity is the joint displacement per iteration
_DAMPING = 1e-4  # Levenberg-Marquardt damping of every step (unitless)
_POSTURE_COST = 1e-3  # weight of the pull towards q0, against 1 for the frame task
_STEP_LIMIT = 0.5  # largest change per iteration of a hinge [rad] or slide [m] joint
_COLLISION_DETECTION = 0.1  # distance [m] below which mink's collision limit acts
_STALL_WINDOW = 10  # iterations over which an attempt must improve ...
_STALL_RATIO = 0.98  # ... its error by at least 2 %, or it stops

ArrayLike = npt.ArrayLike
#: geom pairs for :class:`mink.CollisionAvoidanceLimit`: each side a geom name (or id), or a
#: sequence of them
GeomGroup = str | int | Sequence[str | int]
CollisionPairs = Sequence[tuple[GeomGroup, GeomGroup]]


@dataclass(frozen=True)
class IKResult:
    """The outcome of :func:`solve_ik`.

    Attributes:
        q: the full configuration ``qpos`` of the model (length ``nq``) at the end.
        success: the position (and orientation) are within tolerance, the moving joints are
            within their limits and the moving bodies penetrate nothing (see ``contacts``).
        pos_error: distance from the site to the target position [m].
        rot_error: angle between the site's orientation and the target orientation, or
            between its z axis and the target axis [rad]; 0 without an orientation target.
        iterations: IK iterations over all attempts.
        in_limits: the moving joints are within their limits.
        collision_free: no penetrating contact of a moving body.
        contacts: the penetrating contacts, ``"geom1 ~ geom2"`` (geoms without a name are
            written ``<body>#<geom id>``).
        attempts: starting postures tried (1 when the first one succeeded).
    """

    q: np.ndarray
    success: bool
    pos_error: float
    rot_error: float
    iterations: int
    in_limits: bool
    collision_free: bool
    contacts: list[str] = field(default_factory=list)
    attempts: int = 1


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


# --------------------------------------------------------------------------------------------
# solve_ik


class _MovingJointLimit(mink.Limit):
    """:class:`mink.ConfigurationLimit` whose rows for frozen joints cannot make the QP
    infeasible.

    mink limits every limited joint of the model. A frozen joint whose value lies outside its
    range (a finger or a pallet beyond its range, say) would then demand a step that the DOF
    freezing constraint forbids; its bound is relaxed to allow the zero step.
    """

    def __init__(self, model: mujoco.MjModel, moving_dofs: np.ndarray) -> None:
        self.inner = mink.ConfigurationLimit(model)
        self.moving = np.zeros(model.nv, dtype=bool)
        self.moving[moving_dofs] = True

    def compute_qp_inequalities(
        self, configuration: mink.Configuration, dt: float
    ) -> mink.Constraint:
        c = self.inner.compute_qp_inequalities(configuration, dt)
        if c.G is None or c.h is None:
            return c
        frozen_rows = ~np.any(c.G[:, self.moving] != 0.0, axis=1)
        h = c.h.copy()
        h[frozen_rows] = np.maximum(h[frozen_rows], 0.0)
        return mink.Constraint(G=c.G, h=h)


class _Setup:
    """What :func:`solve_ik` builds for one model, set of moving joints and collision pairs,
    kept between calls: an ``MjData`` alone takes about 0.6 ms to allocate."""

    def __init__(
        self,
        model: mujoco.MjModel,
        configuration: mink.Configuration,
        joints: tuple[str, ...],
        pairs: tuple[tuple[tuple[str | int, ...], tuple[str | int, ...]], ...],
    ) -> None:
        self.model = model
        self.configuration = configuration
        self.joint_ids = _joint_ids(model, joints)
        self.moving_dofs = np.array([int(model.jnt_dofadr[j]) for j in self.joint_ids])
        self.qadr = np.array([int(model.jnt_qposadr[j]) for j in self.joint_ids])
        self.limited = np.array([bool(model.jnt_limited[j]) for j in self.joint_ids])
        self.lo = model.jnt_range[self.joint_ids, 0].copy()
        self.hi = model.jnt_range[self.joint_ids, 1].copy()
        self.moving_bodies = _moving_bodies(model, self.joint_ids)
        self.joint_limit = mink.ConfigurationLimit(model)
        self.relaxed_joint_limit = _MovingJointLimit(model, self.moving_dofs)
        self.step_limit = mink.VelocityLimit(model, {name: _STEP_LIMIT / _DT for name in joints})
        self.collision_limit: mink.CollisionAvoidanceLimit | None = (
            mink.CollisionAvoidanceLimit(
                model,
                [(list(a), list(b)) for a, b in pairs],
                collision_detection_distance=_COLLISION_DETECTION,
            )
            if pairs
            else None
        )
        self.pair_ids: frozenset[tuple[int, int]] = frozenset(
            (int(a), int(b))
            for a, b in (self.collision_limit.geom_id_pairs if self.collision_limit else [])
        )
        frozen = sorted(set(range(model.nv)) - {int(d) for d in self.moving_dofs})
        self.frozen_dofs = np.array(frozen, dtype=int)
        self.constraints: list[mink.Task] = [mink.DofFreezingTask(model, frozen)] if frozen else []
        # limited joints that do not move: if one starts outside its range, the plain
        # configuration limit would make the QP infeasible
        moving = set(self.joint_ids)
        self.frozen_limited = [
            j
            for j in range(model.njnt)
            if j not in moving
            and model.jnt_limited[j]
            and model.jnt_type[j] in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)
        ]
        posture_cost = np.zeros(model.nv)
        posture_cost[self.moving_dofs] = _POSTURE_COST
        self.posture_task = mink.PostureTask(model, cost=posture_cost)

    def limits(self, q: np.ndarray) -> list[mink.Limit]:
        """The limits for a start at ``q``."""
        m = self.model
        outside = any(
            not m.jnt_range[j, 0] <= q[m.jnt_qposadr[j]] <= m.jnt_range[j, 1]
            for j in self.frozen_limited
        )
        out: list[mink.Limit] = [
            self.relaxed_joint_limit if outside else self.joint_limit,
            self.step_limit,
        ]
        if self.collision_limit is not None:
            out.append(self.collision_limit)
        return out


_SETUPS: dict[tuple[int, tuple[str, ...], tuple[object, ...]], _Setup] = {}
_CONFIGURATIONS: dict[int, mink.Configuration] = {}
_CACHE_SIZE = 32


def _setup(
    model: mujoco.MjModel, joints: Sequence[str], collision_pairs: CollisionPairs | None
) -> _Setup:
    pairs = tuple((tuple(_group(a)), tuple(_group(b))) for a, b in (collision_pairs or ()))
    key = (id(model), tuple(joints), pairs)
    entry = _SETUPS.get(key)
    if entry is not None and entry.model is model:
        return entry
    configuration = _CONFIGURATIONS.get(id(model))
    if configuration is None or configuration.model is not model:
        configuration = mink.Configuration(model)
        _CONFIGURATIONS[id(model)] = configuration
    entry = _Setup(model, configuration, tuple(joints), pairs)
    while len(_SETUPS) >= _CACHE_SIZE:  # forget the oldest
        _SETUPS.pop(next(iter(_SETUPS)))
    while len(_CONFIGURATIONS) >= _CACHE_SIZE:
        _CONFIGURATIONS.pop(next(iter(_CONFIGURATIONS)))
    _SETUPS[key] = entry
    _CONFIGURATIONS[id(model)] = configuration
    return entry


def _joint_ids(model: mujoco.MjModel, joints: Sequence[str]) -> list[int]:
    ids = []
    for name in joints:
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0:
            raise ValueError(f"no joint {name!r} in the model")
        jtype = int(model.jnt_type[jid])
        if jtype not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
            raise ValueError(f"joint {name!r} is not a hinge or slide joint")
        ids.append(jid)
    if len(set(ids)) != len(ids):
        raise ValueError(f"joints listed twice: {list(joints)}")
    return ids


def _moving_bodies(model: mujoco.MjModel, joint_ids: Sequence[int]) -> np.ndarray:
    """Mask over bodies: the body moves with one of the joints (it or an ancestor holds one)."""
    holders = {int(model.jnt_bodyid[j]) for j in joint_ids}
    moving = np.zeros(model.nbody, dtype=bool)
    for b in range(1, model.nbody):  # parents come before their children
        moving[b] = b in holders or moving[int(model.body_parentid[b])]
    return moving


def _geom_label(model: mujoco.MjModel, g: int) -> str:
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g)
    if name:
        return name
    body = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.geom_bodyid[g]))
    return f"{body or 'world'}#{g}"


def _matches(model: mujoco.MjModel, g: int, name: str) -> bool:
    """Geom ``g`` is named by ``name``: its own name or its body's name, or, for a name ending
    in ``/`` (a prefix such as ``"KL/"``), a geom or body name starting with it."""
    own = {_geom_label(model, g)}
    body = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.geom_bodyid[g]))
    own.add(body or "world")
    if name.endswith(names.SEP):
        return any(n.startswith(name) for n in own)
    return name in own


def penetrating_contacts(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    moving_bodies: np.ndarray | None = None,
    allowed_contacts: Iterable[tuple[str, str]] = (),
    depth: float = PENETRATION,
) -> list[str]:
    """Penetrating contacts at ``data.qpos``, found by running kinematics and collision.

    Args:
        model, data: the model and a data whose ``qpos`` (and mocap poses) are set; its
            kinematics and contacts are recomputed.
        moving_bodies: mask over bodies; only contacts with a geom of such a body count. None
            counts every contact.
        allowed_contacts: pairs of names whose contacts do not count: a geom or body name, or
            a prefix ending in ``/`` (``("O/", "KL/gripper/")``: object O with KL's gripper).
        depth: a contact counts when its distance is below ``-depth`` [m].

    Returns:
        The penetrating geom pairs as ``"geom1 ~ geom2"``, each once.
    """
    mujoco.mj_kinematics(model, data)
    mujoco.mj_collision(model, data)
    allowed = [(a, b) for a, b in allowed_contacts]
    out = []
    for i in range(data.ncon):
        con = data.contact[i]
        if con.dist >= -depth:
            continue
        g1, g2 = int(con.geom[0]), int(con.geom[1])
        if moving_bodies is not None and not (
            moving_bodies[model.geom_bodyid[g1]] or moving_bodies[model.geom_bodyid[g2]]
        ):
            continue
        if any(
            (_matches(model, g1, a) and _matches(model, g2, b))
            or (_matches(model, g1, b) and _matches(model, g2, a))
            for a, b in allowed
        ):
            continue
        label = f"{_geom_label(model, g1)} ~ {_geom_label(model, g2)}"
        if label not in out:  # one line per geom pair, however many contact points
            out.append(label)
    return out


def _group(g: GeomGroup) -> list[str | int]:
    return [g] if isinstance(g, str | int) else list(g)


def _site_errors(
    data: mujoco.MjData,
    site_id: int,
    target_pos: np.ndarray,
    target_mat: np.ndarray | None,
    target_axis: np.ndarray | None,
) -> tuple[float, float]:
    pos_err = float(np.linalg.norm(data.site_xpos[site_id] - target_pos))
    rot_err = 0.0
    if target_mat is not None:
        rel = target_mat.T @ data.site_xmat[site_id].reshape(3, 3)
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, rel.ravel())
        rot_err = float(2.0 * math.atan2(np.linalg.norm(quat[1:]), abs(quat[0])))
    elif target_axis is not None:
        z = data.site_xmat[site_id].reshape(3, 3)[:, 2]
        rot_err = float(math.acos(max(-1.0, min(1.0, float(z @ target_axis)))))
    return pos_err, rot_err


def _random_start(
    model: mujoco.MjModel,
    scratch: mujoco.MjData,
    q0: np.ndarray,
    joint_ids: Sequence[int],
    moving_bodies: np.ndarray,
    rng: np.random.Generator,
    tries: int = 20,
) -> np.ndarray:
    """``q0`` with the moving joints drawn uniformly within 95 % of their ranges, the first of
    ``tries`` draws whose moving bodies penetrate nothing (else the last draw). Unlimited
    hinges turn by up to half a turn from ``q0``; unlimited slides (a mobile base) stay.
    ``scratch`` is a data whose ``qpos`` may be overwritten."""
    q = q0.copy()
    for _ in range(tries):
        for j in joint_ids:
            adr = int(model.jnt_qposadr[j])
            if model.jnt_limited[j]:
                lo, hi = model.jnt_range[j]
                mid, half = 0.5 * (lo + hi), 0.475 * (hi - lo)
                q[adr] = rng.uniform(mid - half, mid + half)
            elif model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
                q[adr] = q0[adr] + rng.uniform(-math.pi, math.pi)
        scratch.qpos[:] = q
        if not penetrating_contacts(model, scratch, moving_bodies):
            break
    return q


def _pair_penetration(
    model: mujoco.MjModel, data: mujoco.MjData, pair_ids: frozenset[tuple[int, int]]
) -> float:
    """Total depth [m] of the penetrating contacts between the geom pairs ``pair_ids``
    (``(smaller id, larger id)``) at ``data.qpos``, whose kinematics must be current."""
    mujoco.mj_collision(model, data)
    depth = 0.0
    for i in range(data.ncon):
        con = data.contact[i]
        if con.dist < -PENETRATION:
            g1, g2 = int(con.geom[0]), int(con.geom[1])
            if (min(g1, g2), max(g1, g2)) in pair_ids:
                depth -= float(con.dist)
    return depth


def _guarded_step(
    configuration: mink.Configuration,
    v: np.ndarray,
    pair_ids: frozenset[tuple[int, int]],
    halvings: int = 6,
) -> bool:
    """Take the step ``v`` (over :data:`_DT`), halved until the listed geom pairs penetrate
    no deeper than before it; False, with the configuration unchanged, if no step passes.

    mink's collision limit acts on pairs closer than :data:`_COLLISION_DETECTION` and holds
    them to first order; a long step can carry a farther geom into an obstacle, after which
    the limit only stops it from going deeper. Any shorter step satisfies the QP's (convex)
    constraints as well, since the zero step does."""
    model, data = configuration.model, configuration.data
    q_prev = data.qpos.copy()
    before = _pair_penetration(model, data, pair_ids)
    scale = 1.0
    for _ in range(halvings + 1):
        configuration.integrate_inplace(scale * v, _DT)
        if _pair_penetration(model, data, pair_ids) <= before + PENETRATION:
            return True
        configuration.update(q_prev)
        scale *= 0.5
    return False


def solve_ik(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    site: str,
    joints: Sequence[str],
    target_pos: ArrayLike,
    target_quat: ArrayLike | None = None,
    *,
    target_axis: ArrayLike | None = None,
    q0: ArrayLike | None = None,
    max_iters: int = 200,
    pos_tol: float = 1e-3,
    rot_tol: float = 1e-2,
    collision_pairs: CollisionPairs | None = None,
    allowed_contacts: Iterable[tuple[str, str]] = (),
    seed: int | None = None,
    restarts: int = 4,
) -> IKResult:
    """Move ``site`` to a target pose by moving only ``joints``, with mink.

    Each iteration solves mink's QP: a :class:`mink.FrameTask` on the site (orientation cost 0
    without ``target_quat``), a :class:`mink.AxisAlignTask` on the site's z axis when
    ``target_axis`` is given, a :class:`mink.PostureTask` with a small cost towards ``q0``,
    the joint limits (:class:`mink.ConfigurationLimit`), a step limit of 0.5 rad (or m) per
    joint and iteration, and, with ``collision_pairs``, a :class:`mink.CollisionAvoidanceLimit`
    that keeps those geoms 5 mm apart once they come within 0.1 m. Because that limit is a
    first-order one, each step is also halved until no listed pair penetrates deeper than
    before it (a long step could otherwise carry a geom through a thin obstacle, after which
    the limit only holds it there). The joints not listed are held exactly with a
    :class:`mink.DofFreezingTask` used as an equality constraint. An attempt stops at
    tolerance, after ``max_iters`` iterations or when its error stalls. When it does not
    succeed, up to ``restarts`` more attempts start from random postures within the limits
    (seeded by ``seed``); the first success, or else the best attempt, is returned.

    Args:
        model: the MuJoCo model.
        data: supplies the current ``qpos`` (the start when ``q0`` is None, and the value of
            every joint not listed) and mocap poses. It is not modified.
        site: name of the site to move, e.g. ``names.tcp_site("KL")``.
        joints: names of the hinge or slide joints that may move: an arm's seven, or a
            mobile manipulator's ``base_x``, ``base_y``, ``base_yaw`` and its arm's seven.
        target_pos: target position of the site, world frame [m].
        target_quat: target orientation of the site ``(w, x, y, z)``, world frame; None leaves
            the orientation free.
        target_axis: target direction of the site's z axis, world frame (e.g. ``(0, 0, -1)``
            for a gripper pointing down), rotation about it free. Ignored with ``target_quat``.
        q0: the starting and preferred configuration: a full ``qpos`` (length ``nq``) or the
            values of ``joints`` in order; None takes ``data.qpos``. It is clipped into the
            joint limits.
        max_iters: iterations per attempt.
        pos_tol: position tolerance [m].
        rot_tol: orientation tolerance [rad].
        collision_pairs: geom pairs kept apart during the iterations, in mink's form: each
            side a geom name or a sequence of geom names (see :func:`arm_collision_pairs`).
            Without them, nothing steers the arm clear of collisions; they are only checked
            at the end. For the LWR model, pass at least its self-collision pairs: its wrist
            collides with itself beyond about 1.35 rad of joint 6, and IK without avoidance
            often ends there.
        allowed_contacts: pairs of names whose penetrating contacts do not count against
            success (a gripper touching the object it grasps, say): a geom or body name, or a
            prefix ending in ``/`` such as ``"KL/gripper/"``.
        seed: seed of the random restarts; None uses 0, so that results repeat.
        restarts: further attempts from random postures after a failed one.

    Returns:
        The :class:`IKResult`; ``success`` is False, with the errors and contacts that say
        why, when no attempt met every condition.
    """
    site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
    if site_id < 0:
        raise ValueError(f"no site {site!r} in the model")
    if not joints:
        raise ValueError("no joints to move")
    setup = _setup(model, joints, collision_pairs)
    joint_ids, qadr, limited = setup.joint_ids, setup.qadr, setup.limited
    lo, hi = setup.lo, setup.hi

    pos = np.asarray(target_pos, dtype=float).reshape(3)
    target_mat: np.ndarray | None = None
    axis: np.ndarray | None = None
    if target_quat is not None:
        quat = np.asarray(target_quat, dtype=float).reshape(4)
        quat = quat / np.linalg.norm(quat)
        mat = np.empty(9)
        mujoco.mju_quat2Mat(mat, quat)
        target_mat = mat.reshape(3, 3)
        target = mink.SE3.from_rotation_and_translation(mink.SO3(wxyz=quat), pos)
    else:
        target = mink.SE3.from_translation(pos)
        if target_axis is not None:
            axis = np.asarray(target_axis, dtype=float).reshape(3)
            axis = axis / np.linalg.norm(axis)

    # Start and preferred posture.
    start = np.array(data.qpos, dtype=float)
    if q0 is not None:
        q0_arr = np.asarray(q0, dtype=float).ravel()
        if q0_arr.shape[0] == model.nq:
            start[qadr] = q0_arr[qadr]
        elif q0_arr.shape[0] == len(joint_ids):
            start[qadr] = q0_arr
        else:
            raise ValueError(
                f"q0 has {q0_arr.shape[0]} values, expected {model.nq} or {len(joints)}"
            )
    start[qadr[limited]] = np.clip(start[qadr[limited]], lo[limited], hi[limited])

    configuration = setup.configuration
    cdata = configuration.data
    cdata.mocap_pos[:] = data.mocap_pos
    cdata.mocap_quat[:] = data.mocap_quat

    frame_task = mink.FrameTask(
        site, "site", position_cost=1.0, orientation_cost=1.0 if target_mat is not None else 0.0
    )
    frame_task.set_target(target)
    posture_task = setup.posture_task
    posture_task.set_target(start)
    tasks: list[mink.Task] = [frame_task, posture_task]
    if axis is not None:
        axis_task = mink.AxisAlignTask(site, "site", axis=(0.0, 0.0, 1.0), cost=1.0)
        axis_task.set_target(axis)
        tasks.append(axis_task)
    limits = setup.limits(start)
    constraints = setup.constraints
    frozen_dofs = setup.frozen_dofs
    moving_bodies = setup.moving_bodies

    rng = np.random.default_rng(0 if seed is None else seed)
    best: IKResult | None = None
    total_iters = 0
    for attempt in range(restarts + 1):
        q_start = (
            start
            if attempt == 0
            else _random_start(model, cdata, start, joint_ids, moving_bodies, rng)
        )
        configuration.update(q_start)
        history: list[float] = []
        pos_err, rot_err = _site_errors(cdata, site_id, pos, target_mat, axis)
        for _ in range(max_iters):
            if pos_err <= pos_tol and rot_err <= rot_tol:
                break
            history.append(pos_err + rot_err)
            if (
                len(history) > _STALL_WINDOW
                and history[-1] > _STALL_RATIO * history[-1 - _STALL_WINDOW]
            ):
                break
            try:
                v = mink.solve_ik(
                    configuration,
                    tasks,
                    _DT,
                    SOLVER,
                    damping=_DAMPING,
                    limits=limits,
                    constraints=constraints,
                )
            except mink.NoSolutionFound:
                break
            v[frozen_dofs] = 0.0  # exactly: the equality constraint holds them to ~1e-15
            if setup.collision_limit is None:
                configuration.integrate_inplace(v, _DT)
            elif not _guarded_step(configuration, v, setup.pair_ids):
                break  # every shorter step penetrates deeper: stuck against an obstacle
            total_iters += 1
            pos_err, rot_err = _site_errors(cdata, site_id, pos, target_mat, axis)

        q = cdata.qpos.copy()
        qm = q[qadr]
        in_limits = bool(
            np.all((qm[limited] >= lo[limited] - 1e-6) & (qm[limited] <= hi[limited] + 1e-6))
        )
        contacts = penetrating_contacts(model, cdata, moving_bodies, allowed_contacts)
        reached = pos_err <= pos_tol and rot_err <= rot_tol
        result = IKResult(
            q=q,
            success=reached and in_limits and not contacts,
            pos_error=pos_err,
            rot_error=rot_err,
            iterations=total_iters,
            in_limits=in_limits,
            collision_free=not contacts,
            contacts=contacts,
            attempts=attempt + 1,
        )
        if result.success:
            return result
        if best is None or _rank(result) < _rank(best):
            best = result
    assert best is not None
    return IKResult(
        q=best.q,
        success=False,
        pos_error=best.pos_error,
        rot_error=best.rot_error,
        iterations=total_iters,
        in_limits=best.in_limits,
        collision_free=best.collision_free,
        contacts=best.contacts,
        attempts=restarts + 1,
    )


def _rank(r: IKResult) -> tuple[int, float]:
    """Order of failed attempts: valid postures (in limits, free of collision) first, then
    the smaller error (a radian counts as a metre)."""
    return (0 if r.in_limits and r.collision_free else 1, r.pos_error + r.rot_error)


def collision_geoms(model: mujoco.MjModel, prefix: str = "") -> list[str | int]:
    """The geoms that take part in collisions (contype or conaffinity set) of the bodies whose
    names start with ``prefix``, e.g. ``"KL/"`` for an arm and its gripper: names, or ids for
    geoms without a name. Useful for ``collision_pairs`` of :func:`solve_ik`."""
    out: list[str | int] = []
    for g in range(model.ngeom):
        if not (model.geom_contype[g] or model.geom_conaffinity[g]):
            continue
        body = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.geom_bodyid[g]))
        if (body or "").startswith(prefix):
            out.append(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or g)
    return out


def arm_collision_pairs(
    model: mujoco.MjModel, prefix: str, obstacles: Sequence[str | int] = ()
) -> list[tuple[list[str | int], list[str | int]]]:
    """``collision_pairs`` for :func:`solve_ik`: the robot with prefix ``prefix`` against
    itself (mink leaves out geoms of one body and of parent and child bodies) and against
    the geoms ``obstacles``."""
    own = collision_geoms(model, prefix)
    pairs: list[tuple[list[str | int], list[str | int]]] = [(own, own)]
    if obstacles:
        pairs.append((own, list(obstacles)))
    return pairs


# --------------------------------------------------------------------------------------------
# reach_cuboid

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
