"""Object poses and grasp poses of the states of a graph plan.

:class:`Pose` (a rigid pose), where an object is in a state (:func:`object_pose`: resting in a
slot on a passive holder, held in the air, carried above where it is set down; its
:func:`initial_pose` and :func:`goal_pose`), and the pose of the holding frame that realises a
grasp (:func:`grasp_pose`, from the approach of the faces it covers, :func:`approach_of`).
Units: metres, radians; quaternions ``(w, x, y, z)``. See docs/conversion.md.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from enum import StrEnum

import mujoco
import numpy as np

from mhandling.io.scenario import GraspApproach
from mhandling.planning.domain import State
from mhandling.sim.grasp.context import _Context, _ctx
from mhandling.sim.kinematics.reachability import Z_TOL
from mhandling.sim.scene import names
from mhandling.sim.scene.builder import EEInfo, Scene, _object_bottom, _quat_from_euler_deg

#: faces whose grasps approach from above the object (along its -z)
TOP_FACES = frozenset({"top", "upper", "rim"})


#: faces whose grasps approach from the side (horizontally, from the arm's base)
SIDE_FACES = frozenset({"side", "handle"})


#: spacing [m] of the slots along y in one workspace (the scene builder's spacing)
SLOT_SPACING = 0.14


#: object models whose top grasps may turn freely about the approach (round about their z)
AXISYMMETRIC_MODELS = frozenset({"cylinder", "ball"})


#: rest height [m] of an object's lowest point above the surface (as the scene builder)
REST_GAP = 1e-4


#: how high [m] an arm holds an object at the end of a displacement above where it would be
#: set down: clear of a tray or pallet coming in under it, a short descent for the transfer
CARRY_CLEARANCE = 0.05


_DEFAULT_APPROACH = GraspApproach()


Vec3 = tuple[float, float, float]


Quat = tuple[float, float, float, float]


class Approach(StrEnum):
    """How an arm's tcp approaches an object for a grasp."""

    TOP = "top"  #: along the object's -z
    SIDE = "side"  #: horizontally from the arm's base (or tilted down from there)
    FIXED = "fixed"  #: along a direction given in the object's frame (the type's approaches)


@dataclass(frozen=True)
class Pose:
    """A rigid pose: ``position`` [m] in the world frame and ``quaternion`` ``(w, x, y, z)``."""

    position: Vec3
    quaternion: Quat

    @classmethod
    def of(cls, position: Sequence[float] | np.ndarray, rotation: np.ndarray) -> Pose:
        """A pose from a position and a rotation: a 3x3 matrix or a quaternion ``(w, x, y, z)``."""
        r = np.asarray(rotation, dtype=float)
        if r.shape == (3, 3):
            q = np.empty(4)
            mujoco.mju_mat2Quat(q, r.ravel())
        else:
            q = r.reshape(4) / np.linalg.norm(r)
        if q[0] < 0:  # one of the two equal quaternions, for repeatable comparisons
            q = -q
        p = np.asarray(position, dtype=float).reshape(3)
        return cls(
            (float(p[0]), float(p[1]), float(p[2])),
            (float(q[0]), float(q[1]), float(q[2]), float(q[3])),
        )

    @property
    def matrix(self) -> np.ndarray:
        """The rotation as a 3x3 matrix (columns: the frame's axes in world coordinates)."""
        m = np.empty(9)
        mujoco.mju_quat2Mat(m, np.asarray(self.quaternion, dtype=float))
        return m.reshape(3, 3)

    @property
    def pos(self) -> np.ndarray:
        """The position as an array [m]."""
        return np.asarray(self.position, dtype=float)

    def apply(self, local: Sequence[float] | np.ndarray) -> np.ndarray:
        """World coordinates [m] of the point ``local`` given in this frame."""
        return self.pos + self.matrix @ np.asarray(local, dtype=float)

    def angle_to(self, other: Pose) -> float:
        """The rotation angle [rad] between the two orientations."""
        d = abs(float(np.dot(self.quaternion, other.quaternion)))
        return 2.0 * math.acos(min(1.0, d))

    def distance_to(self, other: Pose) -> float:
        """The distance [m] between the two positions."""
        return float(np.linalg.norm(self.pos - other.pos))


@dataclass(frozen=True)
class _Candidate:
    """One tcp orientation to try: a full rotation, or only the z axis (turn free)."""

    rotation: np.ndarray
    free_turn: bool


@functools.lru_cache(maxsize=256)
def _bottom(model_name: str, quat: Quat) -> float:
    """Lowest z [m] of an object model turned by ``quat`` (its body origin at 0)."""
    return _object_bottom(model_name, np.asarray(quat, dtype=float))


def slot_xy(scene: Scene, workspace: str, slot: int = 0) -> tuple[float, float]:
    """The spot [m] of slot ``slot`` in ``workspace``: the centre shifted along y by
    :data:`SLOT_SPACING` times ``ceil(slot / 2)``, to +y for odd slots, to -y for even ones."""
    if slot < 0:
        raise ValueError(f"slot must not be negative, got {slot}")
    cx, cy, _ = scene.scenario.workspace(workspace).box.centre
    return cx, cy + SLOT_SPACING * ((slot + 1) // 2) * (1 if slot % 2 else -1)


def _orientation(ctx: _Context, obj: str, grasp: str) -> Quat:
    rpy = ctx.sc.object_types[ctx.object_type(obj)].orientations.get(grasp, (0.0, 0.0, 0.0))
    q = _quat_from_euler_deg(rpy)
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def _surface(ctx: _Context, info: EEInfo, workspace: str, x: float, y: float) -> Pose:
    """The holding site of a passive holder under ``(x, y)`` [m], at its height at home (a
    mobile robot's tray and a pallet keep their height wherever they drive), turned as at
    home."""
    box = ctx.sc.workspace(workspace).box
    sites = list(info.hold_sites)
    if info.model == "shelf":
        sites = [s[: -len("board1")] + f"board{i}" for s in info.hold_sites for i in range(3)]
    home = ctx.home

    def rank(s: str) -> tuple[int, float]:
        p = home.site(s).xpos
        inside = box.lo[2] - Z_TOL <= p[2] <= box.hi[2] + Z_TOL
        # a shelf's default board (the scene builder's) wins ties with the others
        return (0 if inside else 1 if s in info.hold_sites else 2, math.hypot(p[0] - x, p[1] - y))

    site = min(sites, key=rank)
    st = home.site(site)
    return Pose.of((x, y, float(st.xpos[2])), st.xmat.reshape(3, 3))


def object_pose(
    scene: Scene,
    obj: str,
    state: State,
    slot: int = 0,
    *,
    xy: tuple[float, float] | None = None,
) -> Pose:
    """The pose of object ``obj``'s body frame in ``state`` (see the module docstring).

    Args:
        scene: The scene.
        obj: An object of the scenario (its model and type give the geometry).
        state: Held by ``state.ee`` with grasp ``state.grasp`` in ``state.workspace``.
        slot: For a passive holder, the slot in the workspace (:func:`slot_xy`).
        xy: For a passive holder, the spot [m] instead of the slot's.

    Returns:
        The pose [m, quaternion ``(w, x, y, z)``] of the body frame.
    """
    ctx = _ctx(scene)
    return _object_pose(ctx, obj, state, slot, xy)


def _object_pose(
    ctx: _Context, obj: str, state: State, slot: int, xy: tuple[float, float] | None
) -> Pose:
    info = ctx.info(state.ee)
    quat = _orientation(ctx, obj, state.grasp)
    if info.active:
        centre = np.asarray(ctx.sc.workspace(state.workspace).box.centre)
        turned = Pose.of(centre, np.asarray(quat))
        local = _grasp_point(ctx, obj, state.grasp)
        return Pose.of(centre - turned.matrix @ local, np.asarray(quat))
    x, y = xy if xy is not None else slot_xy(ctx.scene, state.workspace, slot)
    surface = _surface(ctx, info, state.workspace, x, y)
    z = surface.position[2] - _bottom(ctx.object_model(obj), quat) + REST_GAP
    return Pose((float(x), float(y), float(z)), quat)


def _as_state(spec: object) -> State:
    from mhandling.io.scenario import StateSpec

    assert isinstance(spec, StateSpec)
    return State(spec.ee, spec.grasp, spec.workspace)


def _slot_of(ctx: _Context, obj: str, which: str) -> tuple[int, tuple[float, float] | None]:
    """The slot (or given spot) of ``obj`` in its initial or goal state: objects without a
    position take the slots of their workspace in queue order."""
    entry = ctx.entries[obj]
    spec = entry.initial if which == "initial" else entry.goal
    if spec.position is not None:
        return 0, (spec.position[0], spec.position[1])
    k = 0
    for o in ctx.sc.objects:
        if o.name == obj:
            break
        other = o.initial if which == "initial" else o.goal
        if other.workspace == spec.workspace and other.position is None:
            k += 1
    return k, None


def initial_pose(scene: Scene, obj: str) -> Pose:
    """Where the scenario puts ``obj`` at the start: its given position or its slot on a
    passive holder, or, held in a hand, where the scene builder put it (the hand at home)."""
    ctx = _ctx(scene)
    return _known_pose(ctx, obj, "initial")


def goal_pose(scene: Scene, obj: str) -> Pose:
    """Where the scenario wants ``obj`` at the end: its given position or its slot on a passive
    holder (held in a hand: in the air at the workspace centre)."""
    ctx = _ctx(scene)
    return _known_pose(ctx, obj, "goal")


def _known_pose(ctx: _Context, obj: str, which: str) -> Pose:
    entry = ctx.entries[obj]
    state = _as_state(entry.initial if which == "initial" else entry.goal)
    if which == "initial" and ctx.info(state.ee).active:
        b = ctx.obj_body[obj]
        return Pose.of(ctx.home.xpos[b], ctx.home.xquat[b])
    slot, xy = _slot_of(ctx, obj, which)
    return _object_pose(ctx, obj, state, slot, xy)


def _pose_in_plan(
    ctx: _Context, obj: str, state: State, *, carried: bool = False
) -> tuple[Pose, bool]:
    """The object's pose in ``state`` within a plan (its initial or goal pose for those
    states, above its goal spot when an arm holds it in its goal's workspace, slot 0
    elsewhere) and whether it is fixed: only the initial pose is, since the
    scene puts the object there; elsewhere a hand places it and may turn it about the
    vertical.

    ``carried``: ``state`` is the target of a displacement. An arm then holds the object
    :data:`CARRY_CLEARANCE` above the spot where it would be set down in that workspace
    (:func:`_carried_pose`), not at the workspace's centre, which may lie in a holder's
    surface or where a mobile robot's tray comes in under it."""
    entry = ctx.entries[obj]
    if state == _as_state(entry.initial):
        return _known_pose(ctx, obj, "initial"), True
    goal = _as_state(entry.goal)
    if state == goal:
        return _known_pose(ctx, obj, "goal"), False
    pose = _object_pose(ctx, obj, state, 0, None)
    if not ctx.info(state.ee).active:
        return pose, False
    spot = _known_pose(ctx, obj, "goal") if state.workspace == goal.workspace else None
    if carried:
        lifted = _carried_pose(ctx, obj, state, pose, spot)
        if lifted is not None:
            return lifted, False
    if spot is not None:
        # held in the workspace of its goal: above its goal spot, where it will be set down,
        # not at the workspace's centre where other objects may already stand
        pose = Pose((spot.position[0], spot.position[1], pose.position[2]), pose.quaternion)
    return pose, False


def _carried_pose(
    ctx: _Context, obj: str, state: State, held: Pose, goal: Pose | None
) -> Pose | None:
    """Where an arm holds ``obj`` at the end of a displacement to ``state.workspace``, above
    the spot where it would be set down there: in its goal's workspace, when a passive holder
    is to hold it at the goal, its goal pose raised by :data:`CARRY_CLEARANCE`; elsewhere
    turned as ``held`` (its pose in the air at the centre) above slot 0, resting (its lowest
    point :data:`REST_GAP` above) on the highest surface there of the passive holders that
    reach the workspace and hold its type, then raised by :data:`CARRY_CLEARANCE`. None when
    no passive holder does (the object is handed over in the air, at the centre)."""
    if goal is not None and not ctx.info(ctx.entries[obj].goal.ee).active:
        x, y, z = goal.position
        return Pose((x, y, z + CARRY_CLEARANCE), goal.quaternion)
    x, y = slot_xy(ctx.scene, state.workspace)
    otype = ctx.object_type(obj)
    heights = [
        _surface(ctx, ctx.info(e.name), state.workspace, x, y).position[2]
        for e in ctx.sc.end_effectors
        if not e.active
        and e.grasps.get(otype)
        and ctx.sc.reaches(e.name, state.workspace)
        and e.name in ctx.scene.end_effectors
    ]
    if not heights:
        return None
    rest = max(heights) - _bottom(ctx.object_model(obj), held.quaternion) + REST_GAP
    return Pose((float(x), float(y), float(rest + CARRY_CLEARANCE)), held.quaternion)


def approach_of(faces: Iterable[str]) -> Approach:
    """The approach of a grasp covering ``faces``: top for top/upper/rim, side for side/handle,
    top for anything else (a grasp covering both kinds counts as top)."""
    fs = set(faces)
    if fs & TOP_FACES:
        return Approach.TOP
    if fs & SIDE_FACES:
        return Approach.SIDE
    return Approach.TOP


def _approach(ctx: _Context, obj: str, grasp: str) -> Approach:
    if _spec(ctx, obj, grasp).direction is not None:
        return Approach.FIXED
    return approach_of(ctx.sc.object_types[ctx.object_type(obj)].grasps.get(grasp, frozenset()))


def _spec(ctx: _Context, obj: str, grasp: str) -> GraspApproach:
    """The object type's approach for ``grasp`` (the defaults when it lists none)."""
    return ctx.sc.object_types[ctx.object_type(obj)].approaches.get(grasp, _DEFAULT_APPROACH)


def _grasp_point(ctx: _Context, obj: str, grasp: str) -> np.ndarray:
    """Where the tcp goes for ``grasp``, in the object's frame [m]."""
    point = _spec(ctx, obj, grasp).point
    return ctx.grasp_local[obj] if point is None else np.asarray(point, dtype=float)


def grasp_point(scene: Scene, obj: str, grasp: str) -> np.ndarray:
    """Where the tool centre point goes for ``grasp`` of ``obj``, in the object's frame [m]."""
    return _grasp_point(_ctx(scene), obj, grasp)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _arm_base(ctx: _Context, ee: str) -> np.ndarray:
    """World position [m] of an arm's base (the LWR's ``base`` body), at home."""
    name = f"{names.prefix(ee)}base"
    if mujoco.mj_name2id(ctx.model, mujoco.mjtObj.mjOBJ_BODY, name) >= 0:
        return ctx.home.body(name).xpos.copy()
    return ctx.home.body(ctx.info(ee).root_body).xpos.copy()


def _candidates(ctx: _Context, obj: str, state: State, at: Pose) -> list[_Candidate]:
    """tcp orientations realising ``state.grasp`` on ``obj`` at ``at``, the preferred first."""
    approach = _approach(ctx, obj, state.grasp)
    spec = _spec(ctx, obj, state.grasp)
    r_obj = at.matrix
    x_o, y_o, z_o = r_obj[:, 0], r_obj[:, 1], r_obj[:, 2]
    if approach is Approach.FIXED:
        assert spec.direction is not None
        a = _unit(r_obj @ np.asarray(spec.direction, dtype=float))
        closing = y_o if abs(float(y_o @ a)) < 0.99 else x_o
    elif approach is Approach.TOP:
        a = -z_o
        closing = y_o
    else:
        grasp = at.apply(_grasp_point(ctx, obj, state.grasp))
        d = grasp - _arm_base(ctx, state.ee)
        a = np.zeros(3)
        for raw in (np.array([d[0], d[1], 0.0]), np.array([0.0, 0.0, -1.0])):
            if np.linalg.norm(raw) < 1e-9:
                continue
            cand = _unit(raw)
            perp = cand - float(cand @ z_o) * z_o
            if np.linalg.norm(perp) >= 0.3:
                a = _unit(perp)
                break
        else:  # an object lying with its axis towards the arm and no way down: face-on
            a = -x_o
        closing = _unit(np.cross(z_o, a)) if np.linalg.norm(np.cross(z_o, a)) > 1e-6 else y_o
        if spec.tilt and abs(a[2]) < 1e-6:  # pitched down from the horizontal
            t = math.radians(spec.tilt)
            a = math.cos(t) * a + math.sin(t) * np.array([0.0, 0.0, -1.0])
    if spec.closing is not None:
        closing = r_obj @ np.asarray(spec.closing, dtype=float)
    closing = _unit(closing - float(closing @ a) * a)
    x = np.cross(closing, a)
    base = np.column_stack([x, closing, a])
    free = (
        approach is Approach.TOP
        and spec.closing is None
        and ctx.object_model(obj) in AXISYMMETRIC_MODELS
    )
    out = [_Candidate(base, free)]
    if not free and approach is not Approach.FIXED and spec.closing is None:
        # quarter turns close across the object's axis only for top grasps; for side grasps
        # (closing across the axis already) only the half turn keeps doing so. A grasp whose
        # direction or closing the type gives has one candidate: the hand holds the object
        # the same way in every step, so that consecutive steps agree on where it is.
        quarter = 0.5 * math.pi
        turns = (math.pi,) if approach is Approach.SIDE else (math.pi, quarter, -quarter)
        for turn in turns:
            c, s = math.cos(turn), math.sin(turn)
            rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            out.append(_Candidate(base @ rz, False))
    return out


def grasp_pose(scene: Scene, obj: str, state: State, at: Pose | None = None) -> Pose:
    """The pose of ``state.ee``'s holding frame that realises grasp ``state.grasp`` on ``obj``.

    Args:
        scene: The scene.
        obj: The object.
        state: The holding state.
        at: The object's pose; by default :func:`object_pose` of ``state`` (slot 0).

    Returns:
        For an arm, its tcp pose (the first candidate of the module docstring's mapping); for
        a passive holder, its surface site under the object.
    """
    ctx = _ctx(scene)
    pose = at if at is not None else _object_pose(ctx, obj, state, 0, None)
    info = ctx.info(state.ee)
    if not info.active:
        return _surface(ctx, info, state.workspace, pose.position[0], pose.position[1])
    cand = _candidates(ctx, obj, state, pose)[0]
    return Pose.of(pose.apply(_grasp_point(ctx, obj, state.grasp)), cand.rotation)
