"""Step conversion (GraphToCartesian): one step of a graph plan as poses and configurations.

:func:`convert_step` places the object, the mobile robots and pallets taking part, and solves
the inverse kinematics of each arm involved (a giver's retreat included), as a
:class:`StepConversion` of :class:`EEConfig`; a step the robots cannot realise is a result with
``ok`` False and the reason, not an exception. Units: metres, radians, seconds. See
docs/conversion.md.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from mhandling.planning.domain import ArcKind, State
from mhandling.plans.plan import Step
from mhandling.sim.grasp.context import _Context, _ctx
from mhandling.sim.grasp.poses import (
    AXISYMMETRIC_MODELS,
    Approach,
    Pose,
    _approach,
    _candidates,
    _grasp_point,
    _pose_in_plan,
    _surface,
)
from mhandling.sim.kinematics.ik import PENETRATION, solve_ik
from mhandling.sim.scene import names
from mhandling.sim.scene.builder import GRIPPER_OPEN, Scene

#: gap [m] from a closed finger's inner face to the tcp's closing axis (jaw gap 2 * (0.002 + q))
FINGER_INNER = 0.002


#: thickness [m] of a finger across the closing direction (the gripper model's)
FINGER_THICKNESS = 0.01


#: clearance [m] left between a finger and the object when closed onto it
FINGER_CLEARANCE = 0.002


#: orientation tolerance [rad] of the grasp poses
ROT_TOL = 0.02


#: position tolerance [m] of the grasp poses
POS_TOL = 1e-3


#: penetration [m] of a mobile robot placed under a workspace that counts as a collision
BASE_PENETRATION = 1e-3


#: height [m] above its resting pose from which an arm lets go of an object it puts down
PLACE_LIFT = 5e-3


#: how far [m] an arm's tcp backs off along its approach after letting go of an object
RETREAT = 0.08


#: how far [m] it then lifts the gripper, clear of the object when its holder drives off:
#: the first of these it can
RETREAT_LIFTS = (0.2, 0.1, 0.05)


#: joint-space samples checked for collision along the straight path of a retreat
RETREAT_SAMPLES = 8


@dataclass(frozen=True)
class EEConfig:
    """Where one end-effector is for a step.

    Attributes:
        ee: The end-effector.
        joints: The joints set (an arm's seven, a mobile base's three, a pallet's slide).
        q: Their values, in the order of ``joints`` [rad for hinges, m for slides].
        target: The pose its holding frame must take (an arm's tcp, a surface site under the
            object), or None.
        pos_error: Distance of the holding frame from ``target`` at ``q`` [m].
        rot_error: Angle of the holding frame from ``target`` at ``q`` [rad] (from its z axis
            only when the turn about it is free).
    """

    ee: str
    joints: tuple[str, ...]
    q: tuple[float, ...]
    target: Pose | None = None
    pos_error: float = 0.0
    rot_error: float = 0.0

    def as_dict(self) -> dict[str, float]:
        """``joint -> value``."""
        return dict(zip(self.joints, self.q, strict=True))


@dataclass(frozen=True)
class StepConversion:
    """The Cartesian form of one step of a graph plan (GraphToCartesian).

    Attributes:
        obj: The object.
        step: The step converted.
        workspace: Where it happens: the workspace of a transition, the target of a
            displacement.
        object_pose: The object's pose there (resting, or held in the air), or None when it
            could not be worked out.
        configs: The configurations of the end-effectors involved, in the order solved.
        ok: Whether every end-effector can take its part.
        reason: Why not, naming the end-effector and the cause ("" when ok).
        failed_ee: The end-effector that cannot, or None.
        seconds: Wall time the conversion took [s] (0 for a cached one).
        cached: Whether the result came from a checker's cache.
        retreat: For a transition from an arm: the giver's way out, two configurations: its
            tcp backed off by :data:`RETREAT` along its approach, then lifted by the first of
            :data:`RETREAT_LIFTS` it can, gripper open, each reached on a straight joint-space path
            free of collision (the object left where it is); empty otherwise.
    """

    obj: str
    step: Step
    workspace: str
    object_pose: Pose | None
    configs: tuple[EEConfig, ...]
    ok: bool
    reason: str = ""
    failed_ee: str | None = None
    seconds: float = 0.0
    cached: bool = False
    retreat: tuple[EEConfig, ...] = ()

    @property
    def key(self) -> tuple[State, State]:
        """The arc ``(source, target)`` of the step."""
        return self.step.key

    @property
    def kind(self) -> ArcKind:
        return ArcKind.TRANSITION if self.step.is_transition else ArcKind.DISPLACEMENT

    def config(self, ee: str) -> EEConfig:
        """The configuration of ``ee``; KeyError when it has none in this step."""
        for c in self.configs:
            if c.ee == ee:
                return c
        raise KeyError(ee)

    def __str__(self) -> str:
        what = f"{self.obj}: {self.step.source} -> {self.step.target}"
        return what if self.ok else f"{what}: {self.reason}"


class _Failure(Exception):
    """A conversion that cannot be done: the end-effector and the cause."""

    def __init__(self, ee: str, reason: str, collision: bool = False) -> None:
        super().__init__(f"{ee}: {reason}")
        self.ee = ee
        self.reason = reason
        self.collision = collision  #: the pose is reached, but in collision


def _inside(model: mujoco.MjModel, data: mujoco.MjData, g: int, pts: np.ndarray) -> np.ndarray:
    """Which of the points ``pts`` (shape ``(n, 3)``, world frame [m]) lie inside geom ``g``
    (a primitive; other types by their bounding box)."""
    rot = data.geom_xmat[g].reshape(3, 3)
    local = (pts - data.geom_xpos[g]) @ rot
    size = model.geom_size[g]
    t = int(model.geom_type[g])
    if t == mujoco.mjtGeom.mjGEOM_SPHERE:
        return np.asarray(np.linalg.norm(local, axis=1) <= size[0])
    if t == mujoco.mjtGeom.mjGEOM_CAPSULE:
        z = np.clip(local[:, 2], -size[1], size[1])
        return np.asarray(np.hypot(np.hypot(local[:, 0], local[:, 1]), local[:, 2] - z) <= size[0])
    if t == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return np.asarray(
            (np.hypot(local[:, 0], local[:, 1]) <= size[0]) & (np.abs(local[:, 2]) <= size[1])
        )
    if t == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        return np.asarray(np.sum((local / size) ** 2, axis=1) <= 1.0)
    if t == mujoco.mjtGeom.mjGEOM_BOX:
        return np.asarray(np.all(np.abs(local) <= size, axis=1))
    centre, half = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
    return np.asarray(np.all(np.abs(local - centre) <= half, axis=1))


def _finger_travel(
    ctx: _Context, data: mujoco.MjData, obj: str, tcp: np.ndarray, rot: np.ndarray
) -> float | None:
    """Finger travel [m] that closes the jaw onto ``obj`` (posed in ``data``) along the
    closing line through a tcp at ``tcp`` turned by ``rot``; None when the open fingers would
    cut into the object (it is wider than the open jaw there).

    Along the line, each finger sweeps from its outer face (open) inwards; it stops at the
    first point inside the object, and the wider side sets the travel of both (they move
    together), plus :data:`FINGER_CLEARANCE`."""
    y = rot[:, 1]
    inner = FINGER_INNER + GRIPPER_OPEN  # inner face of an open finger
    outer = inner + FINGER_THICKNESS
    radii = np.linspace(outer, 0.0, round(outer / 0.001) + 1)  # outwards in, 1 mm apart
    half = 0.0
    for side in (1.0, -1.0):
        pts = tcp + side * radii[:, None] * y
        hit = np.zeros(len(radii), dtype=bool)
        for g in ctx.obj_geoms[obj]:
            hit |= _inside(ctx.model, data, g, pts)
        if np.any(hit[radii >= inner - 1e-9]):
            return None
        if np.any(hit):
            half = max(half, float(radii[int(np.argmax(hit))]))
    travel = half + FINGER_CLEARANCE - FINGER_INNER
    return float(min(max(travel, 0.0), GRIPPER_OPEN))


def _q0(ctx: _Context, data: mujoco.MjData, ee: str, target: np.ndarray) -> np.ndarray:
    """Start posture: the current configuration with the arm at the scene's home posture, its
    first joint turned towards the target."""
    q0 = data.qpos.copy()
    arm = names.arm_joints(ee)
    m = ctx.model
    for j in arm:
        adr = int(m.joint(j).qposadr[0])
        q0[adr] = ctx.home.qpos[adr]
    base = f"{names.prefix(ee)}base"
    if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, base) >= 0:
        b = data.body(base)
        fwd = b.xmat.reshape(3, 3)[:, 0]
        d = target - b.xpos
        angle = math.atan2(d[1], d[0]) - math.atan2(fwd[1], fwd[0])
        angle = (angle + math.pi) % (2 * math.pi) - math.pi
        j1 = m.joint(arm[0])
        lo, hi = j1.range
        q0[int(j1.qposadr[0])] = min(max(angle, lo), hi)
    return q0


def _solve_arm(
    ctx: _Context,
    data: mujoco.MjData,
    obj: str,
    state: State,
    at: Pose,
    allowed: Sequence[str],
    others: Sequence[str] = (),
    lift: float = 0.0,
) -> EEConfig:
    """IK of arm ``state.ee`` grasping ``obj`` at ``at`` (its tcp ``lift`` [m] higher), kept
    clear of the end-effectors ``others`` when it has to; sets its joints in ``data``."""
    info = ctx.info(state.ee)
    m = ctx.model
    grasp = at.apply(_grasp_point(ctx, obj, state.grasp))
    tcp_at = grasp + np.array([0.0, 0.0, lift])
    prefix = names.prefix(state.ee)
    allowed_pairs = [(prefix, a) for a in allowed]
    fingers = ctx.fingers[state.ee]
    best: tuple[float, str, bool] | None = None
    q0 = _q0(ctx, data, state.ee, grasp)
    for cand in _candidates(ctx, obj, state, at):
        travel = _finger_travel(ctx, data, obj, grasp, cand.rotation)
        if travel is None:
            if best is None:
                best = (math.inf, "the object is wider than the open gripper there", False)
            continue
        for finger in fingers:  # open, as the kinematic executor leaves them
            data.qpos[finger] = GRIPPER_OPEN
        target = Pose.of(tcp_at, cand.rotation)
        # first plain IK (fast), checked for collisions at the end; when it ends in a
        # collision, again with the arm's self-collision pairs avoided during the iterations
        for pairs in (None, ctx.self_pairs(state.ee, others)):
            res = solve_ik(
                m,
                data,
                info.hold_site,
                info.joints,
                tcp_at,
                None if cand.free_turn else target.quaternion,
                target_axis=cand.rotation[:, 2] if cand.free_turn else None,
                q0=q0,
                pos_tol=POS_TOL,
                rot_tol=ROT_TOL,
                collision_pairs=pairs,
                allowed_contacts=allowed_pairs,
                seed=0,
                restarts=2 if pairs is None else 4,
            )
            if res.success or res.collision_free or res.pos_error > 0.01:
                break  # avoiding collisions cannot help a pose that is out of reach
        if res.success:
            adr = [int(m.joint(j).qposadr[0]) for j in info.joints]
            data.qpos[adr] = res.q[adr]
            mujoco.mj_kinematics(m, data)
            return EEConfig(
                state.ee,
                tuple(info.joints),
                tuple(float(v) for v in res.q[adr]),
                target,
                res.pos_error,
                res.rot_error,
            )
        if not res.in_limits:
            why, rank = "no inverse-kinematics solution within the joint limits", 3.0
        elif not res.collision_free:
            why = f"the arm collides there ({', '.join(res.contacts[:3])})"
            rank = 1.0
        else:
            why = (
                f"no inverse-kinematics solution (closest {res.pos_error * 100:.1f} cm and "
                f"{math.degrees(res.rot_error):.0f} deg away)"
            )
            rank = 2.0 + res.pos_error + res.rot_error
        if best is None or rank < best[0]:
            best = (rank, why, rank == 1.0)
    assert best is not None
    raise _Failure(state.ee, best[1], best[2])


def _prefix_mask(model: mujoco.MjModel, prefixes: Iterable[str]) -> np.ndarray:
    """Bodies whose name starts with one of ``prefixes``, with their subtrees."""
    ps = tuple(prefixes)
    mask = np.zeros(model.nbody, dtype=bool)
    for b in range(1, model.nbody):
        mask[b] = model.body(b).name.startswith(ps) or bool(mask[int(model.body_parentid[b])])
    return mask


def _retreat(
    ctx: _Context, data: mujoco.MjData, obj: str, grasp: EEConfig, allowed: Sequence[str]
) -> tuple[EEConfig, ...]:
    """The giver's retreat after a transfer (see :class:`StepConversion`): its tcp backed off
    by :data:`RETREAT` along its approach, then lifted by the first of
    :data:`RETREAT_LIFTS` it can (or not), orientation kept, gripper open; the straight
    joint-space paths there are checked at
    :data:`RETREAT_SAMPLES` points each against everything but its own bodies and the
    ``allowed`` ones other than ``obj`` (which stays put)."""
    m = ctx.model
    ee = grasp.ee
    info = ctx.info(ee)
    adr = [int(m.joint(j).qposadr[0]) for j in grasp.joints]
    saved = data.qpos.copy()
    for finger in ctx.fingers[ee]:
        data.qpos[finger] = GRIPPER_OPEN
    mujoco.mj_kinematics(m, data)
    tcp = data.site(info.hold_site)
    rot = tcp.xmat.reshape(3, 3).copy()
    back = tcp.xpos - RETREAT * rot[:, 2]
    own = ctx.mask(ee)
    skip = _prefix_mask(m, [a for a in allowed if a != names.prefix(obj)])

    def segment(q_from: np.ndarray, target: np.ndarray) -> tuple[EEConfig | None, str]:
        """IK to ``target`` (plain, then keeping the arm clear of itself) and the straight
        path there from ``q_from``: the configuration, or None and why not."""
        why = "out of reach"
        for pairs in (None, ctx.self_pairs(ee)):
            data.qpos[adr] = q_from
            res = solve_ik(
                m,
                data,
                info.hold_site,
                info.joints,
                target,
                Pose.of(target, rot).quaternion,
                q0=data.qpos.copy(),
                pos_tol=POS_TOL,
                rot_tol=ROT_TOL,
                collision_pairs=pairs,
                seed=0,
                restarts=2,
            )
            if res.pos_error > 2 * POS_TOL or not res.in_limits:
                continue
            q_to = res.q[adr]
            hits: list[str] = []
            for s in np.linspace(0.0, 1.0, RETREAT_SAMPLES + 1)[1:]:
                data.qpos[adr] = q_from + s * (q_to - q_from)
                mujoco.mj_kinematics(m, data)
                hits = _contacts(m, data, own, skip, PENETRATION)
                hits += _self_contacts(m, data, own)
                if hits:
                    break
            if hits:
                why = f"it collides ({', '.join(hits[:3])})"
                continue
            cfg = EEConfig(
                ee,
                tuple(grasp.joints),
                tuple(float(v) for v in q_to),
                Pose.of(target, rot),
                res.pos_error,
                res.rot_error,
            )
            return cfg, ""
        return None, why

    out: list[EEConfig] = []
    failure: _Failure | None = None
    first, why = segment(np.asarray(grasp.q), back)
    if first is None:
        failure = _Failure(ee, f"cannot back off along its approach: {why}", "collides" in why)
    else:
        out.append(first)
        for lift in RETREAT_LIFTS:  # as high as it can, or not at all
            data.qpos[adr] = first.q
            up, _ = segment(np.asarray(first.q), back + np.array([0.0, 0.0, lift]))
            if up is not None:
                out.append(up)
                break
    data.qpos[:] = saved
    mujoco.mj_kinematics(m, data)
    if failure is not None:
        raise failure
    return tuple(out)


def _place_base(ctx: _Context, data: mujoco.MjData, ee: str, workspace: str) -> EEConfig:
    """Put mobile robot ``ee`` with its tray under the centre of ``workspace`` (yaw kept),
    checked free of collision with everything but objects and the other roaming robots."""
    adr = ctx.base_adr[ee]
    cx, cy, _ = ctx.sc.workspace(workspace).box.centre
    off = ctx.tray_offset.get(ee, np.zeros(2))
    data.qpos[adr[0]] = cx - off[0]
    data.qpos[adr[1]] = cy - off[1]
    mujoco.mj_kinematics(ctx.model, data)
    own = ctx.mask(ee)
    skip = np.zeros(ctx.model.nbody, dtype=bool)
    for o in ctx.obj_body:
        skip |= ctx.mask(o)
    for e in ctx.scene.end_effectors:
        if e != ee and ctx.roaming(e):
            skip |= ctx.mask(e)
    hits = _contacts(ctx.model, data, own, skip)
    joints = tuple(names.base_joints(ee))
    q = tuple(float(data.qpos[a]) for a in adr)
    if hits:
        raise _Failure(ee, f"the robot collides under the workspace ({', '.join(hits[:3])})")
    site = data.site(ctx.info(ee).hold_site)
    return EEConfig(ee, joints, q, Pose.of(site.xpos, site.xmat.reshape(3, 3)))


def _contacts(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    own: np.ndarray,
    skip: np.ndarray,
    depth: float = BASE_PENETRATION,
) -> list[str]:
    """Bodies other than ``own`` and ``skip`` that ``own``'s geoms penetrate deeper than
    ``depth`` [m] at ``data``."""
    mujoco.mj_collision(model, data)
    hits = set()
    for i in range(data.ncon):
        c = data.contact[i]
        if c.dist >= -depth:
            continue
        b1, b2 = int(model.geom_bodyid[c.geom1]), int(model.geom_bodyid[c.geom2])
        if own[b1] == own[b2] or skip[b1] or skip[b2]:
            continue
        other = int(c.geom2) if own[b1] else int(c.geom1)
        hits.add(model.geom(other).name or model.body(int(model.geom_bodyid[other])).name)
    return sorted(hits)


def _self_contacts(model: mujoco.MjModel, data: mujoco.MjData, own: np.ndarray) -> list[str]:
    """Contacts deeper than the motion planner's :data:`~mhandling.sim.kinematics.ik.PENETRATION`
    between
    two bodies of ``own`` at ``data`` (after :func:`_contacts`, which runs the collision
    detection)."""
    hits = set()
    for i in range(data.ncon):
        c = data.contact[i]
        b1, b2 = int(model.geom_bodyid[c.geom1]), int(model.geom_bodyid[c.geom2])
        if c.dist < -PENETRATION and own[b1] and own[b2]:
            hits.add(f"{model.geom(int(c.geom1)).name} ~ {model.geom(int(c.geom2)).name}")
    return sorted(hits)


def _place_pallet(ctx: _Context, data: mujoco.MjData, ee: str, workspace: str) -> EEConfig:
    """Slide conveyor ``ee``'s pallet under the centre of ``workspace``, within its travel."""
    m = ctx.model
    joint = m.joint(f"{names.prefix(ee)}pallet_slide")
    adr = int(joint.qposadr[0])
    data.qpos[adr] = 0.0
    mujoco.mj_kinematics(m, data)
    site = data.site(ctx.info(ee).hold_site)
    axis = data.xmat[int(joint.bodyid[0])].reshape(3, 3) @ np.asarray(joint.axis)
    centre = np.asarray(ctx.sc.workspace(workspace).box.centre)
    offset = centre - site.xpos
    q = float(offset @ axis)
    lo, hi = (float(v) for v in joint.range)
    across = offset - q * axis
    if not lo - 1e-6 <= q <= hi + 1e-6:
        raise _Failure(
            ee, f"the pallet would have to go {q:+.2f} m along the belt, beyond its travel"
        )
    if math.hypot(across[0], across[1]) > 0.05:
        raise _Failure(ee, f"the workspace centre is {math.hypot(*across[:2]):.2f} m off the belt")
    data.qpos[adr] = q
    mujoco.mj_kinematics(m, data)
    site = data.site(ctx.info(ee).hold_site)
    return EEConfig(ee, (joint.name,), (q,), Pose.of(site.xpos, site.xmat.reshape(3, 3)), 0.0, 0.0)


def _place_holder(ctx: _Context, data: mujoco.MjData, ee: str, workspace: str) -> EEConfig | None:
    """Move a roaming passive holder (mobile robot, pallet) under ``workspace``; None for
    furniture that stays."""
    info = ctx.info(ee)
    if info.model in names.BASE_MODELS:
        return _place_base(ctx, data, ee, workspace)
    if info.model == "conveyor":
        return _place_pallet(ctx, data, ee, workspace)
    return None


def convert_step(scene: Scene, obj: str, step: Step) -> StepConversion:
    """GraphToCartesian for one step of object ``obj``'s plan (see the module docstring).

    Args:
        scene: The scene of the scenario.
        obj: The object (a name of the scenario's queue).
        step: A step of its plan: a grasp transition or a displacement.

    Returns:
        The :class:`StepConversion`; ``ok`` False with the reason when an end-effector cannot
        take its part.
    """
    ctx = _ctx(scene)
    t0 = time.perf_counter()
    try:
        pose, configs, retreat = _convert(ctx, obj, step)
    except _Failure as f:
        return StepConversion(
            obj,
            step,
            _where(step),
            None,
            (),
            False,
            f"{f.ee}: {f.reason}",
            f.ee,
            time.perf_counter() - t0,
        )
    return StepConversion(
        obj,
        step,
        _where(step),
        pose,
        tuple(configs),
        True,
        "",
        None,
        time.perf_counter() - t0,
        retreat=retreat,
    )


def _where(step: Step) -> str:
    return step.source.workspace if step.is_transition else step.target.workspace


def _convert(
    ctx: _Context, obj: str, step: Step
) -> tuple[Pose, list[EEConfig], tuple[EEConfig, ...]]:
    src, dst = step.source, step.target
    for s in (src, dst):
        if s.ee not in ctx.scene.end_effectors:
            raise _Failure(s.ee, "no such end-effector in the scene")
    data = ctx.reset()
    configs: list[EEConfig] = []
    if step.is_transition:
        ws = src.workspace
        states = [src, dst]
        passive = [s for s in states if not ctx.info(s.ee).active]
        involved = [s.ee for s in states]
        resting = passive[-1] if passive else src
        for s in passive:
            placed = _place_holder(ctx, data, s.ee, ws)
            if placed is not None:
                configs.append(placed)
        pose, fixed = _pose_in_plan(ctx, obj, resting)
    else:
        ws = dst.workspace
        involved = [dst.ee]
        if not ctx.info(dst.ee).active:
            info = ctx.info(dst.ee)
            if not ctx.roaming(dst.ee):
                raise _Failure(dst.ee, f"a {info.kind} cannot carry objects between workspaces")
            placed = _place_holder(ctx, data, dst.ee, ws)
            if placed is not None:
                configs.append(placed)
        pose, fixed = _pose_in_plan(ctx, obj, dst, carried=True)
        states = [dst]
    allowed = sorted(
        {names.prefix(obj)}
        | {names.prefix(o) for o in ctx.resting_in(ws)}
        | set(ctx.roaming_names(involved))
    )
    for s in states:
        info = ctx.info(s.ee)
        if not info.active and step.is_transition and not ctx.roaming(s.ee):
            surface = _surface(ctx, info, ws, pose.position[0], pose.position[1])
            configs.append(EEConfig(s.ee, (), (), surface))
        if info.active and info.model not in names.ARM_MODELS:
            raise _Failure(s.ee, f"no inverse kinematics for model {info.model}")
    arms = [s for s in states if ctx.info(s.ee).active]
    start = data.qpos.copy()
    first: _Failure | None = None
    # but where the scene put it, the object may be turned about the vertical (the hand that
    # placed it or holds it turns it); that matters for side grasps only, top grasps try the
    # same turns about their approach
    sides = any(_approach(ctx, obj, s.grasp) is not Approach.TOP for s in arms)
    # two arms in a hand-over: the giver first, then the taker kept clear of it; if that
    # fails, the other way round
    orders = [arms] if len(arms) < 2 else [arms, arms[::-1]]
    in_air = all(ctx.info(s.ee).active for s in states)
    # an arm putting the object down holds it PLACE_LIFT above its rest, so that the errors
    # of the grasp and of the placing do not press it into the surface
    lift = PLACE_LIFT if step.is_transition and not ctx.info(dst.ee).active else 0.0
    posed_by = resting if step.is_transition else dst
    # only held in the air may the object turn: a resting pose is where the hand that put it
    # there left it, and the step that picks it up must agree
    turnable = sides and not fixed and in_air
    turns = _turns(ctx, obj, pose, in_air, posed_by.grasp) if turnable else [pose]
    for turned in turns:
        done = False
        for order in orders:
            data.qpos[:] = start
            ctx.place_object(data, obj, turned)
            solved: list[EEConfig] = []
            try:
                for s in order:
                    solved.append(
                        _solve_arm(ctx, data, obj, s, turned, allowed, [c.ee for c in solved], lift)
                    )
            except _Failure as f:
                first = first or f
                failed = next((a for a in arms if a.ee == f.ee), None)
                if (
                    failed is not None
                    and not f.collision
                    and _approach(ctx, obj, failed.grasp) is Approach.TOP
                ):
                    done = True  # its candidates already tried these turns about its approach
                continue
            solved.sort(key=lambda c: [a.ee for a in arms].index(c.ee))
            retreat: tuple[EEConfig, ...] = ()
            if step.is_transition and ctx.info(src.ee).active:
                giver = next(c for c in solved if c.ee == src.ee)
                try:
                    retreat = _retreat(ctx, data, obj, giver, allowed)
                except _Failure as f:
                    first = first or f
                    continue
            return turned, configs + solved, retreat
        if done:
            break
    assert first is not None
    raise first


def _turns(ctx: _Context, obj: str, pose: Pose, in_air: bool, grasp: str) -> list[Pose]:
    """``pose`` and its quarter turns about the vertical through the grasp centre (held in
    the air: it stays at the workspace centre) or through the body origin (resting: it stays
    on its spot), or ``pose`` alone for a round object."""
    if ctx.object_model(obj) in AXISYMMETRIC_MODELS:
        return [pose]
    local = _grasp_point(ctx, obj, grasp) if in_air else np.zeros(3)
    pivot = pose.apply(local)
    out = []
    for k in range(4):
        yaw = 0.5 * math.pi * k
        c, s = math.cos(yaw), math.sin(yaw)
        rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        rot = rz @ pose.matrix
        out.append(Pose.of(pivot - rot @ local, rot))
    return out
