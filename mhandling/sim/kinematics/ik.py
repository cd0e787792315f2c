"""Inverse kinematics with mink: :func:`solve_ik`.

It moves a site (usually a gripper's tool centre point) to a target position, optionally with a
target orientation (a full quaternion) or a target direction of the site's z axis (rotation
about it left free). Only the listed joints move; joint limits are kept and, for the geom pairs
given, collisions are avoided during the iterations. The result (:class:`IKResult`) reports the
remaining errors, whether the joints are within their limits and which penetrating contacts the
moving bodies make, so a failure is always explicit. Units: metres, radians; quaternions are
MuJoCo's ``(w, x, y, z)``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import mink
import mujoco
import numpy as np
import numpy.typing as npt

from mhandling._compat import moved_names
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


#: the reach names this module held until 0.2 (through the old path ``mhandling.sim.ik``)
__getattr__ = moved_names(
    __name__,
    dict.fromkeys(
        ("ReachResult", "REACH_EE", "FLOOR", "reach_spec", "reach_scene", "home_qpos",
         "reach_cuboid", "format_reach_yaml"),
        "mhandling.sim.kinematics.reach",
    ),
)  # fmt: skip
