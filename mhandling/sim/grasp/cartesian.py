"""GraphToCartesian, GetFailedConversion and Backtracking (Algorithm 1 of the paper, section IV).

A graph plan says which end-effector holds an object with which grasp in which workspace. This
module turns each of its steps into Cartesian poses and joint configurations in the scene of
:func:`mhandling.sim.scene.builder.build_scene`, and reports the steps that the robots cannot
realise,
so that the planner can remove the arc and search again.

Object poses (:func:`object_pose`)
    * Resting on a passive holder (table, shelf, tray, pallet): on the holder's surface under
      the workspace, turned by the object type's ``orientations`` for the holder's grasp
      (upright when it lists none), its body frame (the centre of the face it rests on) lifted
      so that its lowest collision point is 0.1 mm above the surface, as the scene builder
      does. The surface is the holder's holding site (a shelf: the board within the
      workspace's height, else ``board1``) nearest to the spot. Several objects waiting in one
      workspace take *slots*: slot ``k`` lies at the workspace centre shifted along y by
      ``0.14 m * ceil(k / 2)``, to +y for odd ``k`` and to -y for even ``k`` (0, +0.14,
      -0.14, +0.28, ...). This is the scene builder's rule for objects without an explicit
      position, so an object's initial pose is one of these slots or its given position.
      0.14 m keeps the bundled objects (at most 0.13 m across) apart; slots beyond the region's
      width continue along the same line.
    * Held by an active end-effector (an arm): in the air, with its ``grasp_centre`` site at
      the workspace centre (where :mod:`mhandling.sim.kinematics.reachability` checks the arm),
      turned by
      ``orientations`` for that grasp if the type lists it, else upright.
    * Carried by an arm to the end of a displacement (:func:`_carried_pose`): above the spot
      where it would be set down in that workspace, not at the centre, which may lie inside a
      conveyor's belt or just above a table where a mobile robot's tray comes in under the
      object. In its goal's workspace, when a passive holder takes it at the goal: its goal
      pose raised by :data:`CARRY_CLEARANCE`. Elsewhere: turned as held in the air, at its
      rest pose in slot 0 on the highest surface there of the passive holders that reach the
      workspace and hold its type, raised by :data:`CARRY_CLEARANCE` (a tray or pallet keeps
      its height wherever it drives, so it may come in under the object). Where no passive holder
      reaches, the object is handed over in the air and stays at the centre. The transfer
      that follows lowers it straight onto its holder. Transitions keep the poses above, and
      in a merged plan a displacement that leads into a transfer takes the transfer's
      conversion, so plan-mode runs use this pose only where an environment runs the
      displacement as an arc of its own (the bundled scenarios' plans did not change).

    In a plan, the object of a step that leaves its initial state, or arrives at its goal
    state, is where the scenario puts it there (its given position or its slot); elsewhere it
    takes slot 0.

Grasp poses (:func:`grasp_pose`)
    The pose of the end-effector's holding frame that realises the grasp. For a passive holder
    it is its surface site moved under the object. For an arm it is the gripper's ``tcp``
    site, whose z axis points out of the gripper and whose y axis is the fingers' closing
    direction. The approach follows the faces the grasp covers in the scenario's object type
    (:func:`approach_of`):

    ========================  ==============================================================
    faces covered             tcp pose
    ========================  ==============================================================
    ``top``, ``upper``,       *top*: tcp at ``grasp_centre``, z along the object's -z (down
    ``rim``                   for an upright object), closing along the object's y (the
                              axis the object models name for top grasps)
    ``side``, ``handle``      *side*: tcp at ``grasp_centre``, z horizontal, pointing from the
                              arm's base towards the object (made perpendicular to the
                              object's axis; straight down for a lying object whose axis
                              points at the arm), closing across the object's axis
    anything else             *top* (the fallback)
    ========================  ==============================================================

    A grasp covering both kinds of faces counts as *top*. The object type's ``approaches``
    (:class:`~mhandling.io.scenario.GraspApproach`) override this per grasp, in the object's
    frame, so that the grasp follows the object's orientation in each state: a ``direction``
    (*fixed*: the tcp z axis is that direction turned with the object), a ``closing`` axis, a
    ``point`` for the tcp instead of ``grasp_centre``, a ``tilt`` [deg] pointing a side
    approach down from the horizontal. The inverse kinematics also tries the same approach
    turned about it by a half turn (the fingers swapped) and, for top grasps, by quarter turns,
    unless the type gives the direction or the closing (then the hand holds the object one way
    only, and consecutive steps agree on where the held object is); it leaves the turn free for
    top grasps of the rotationally symmetric ``cylinder`` and ``ball``. :func:`grasp_pose`
    returns the first candidate. The tcp z axis is held to the approach within
    :data:`ROT_TOL`.

GraphToCartesian (:func:`convert_step`)
    * A grasp transition in workspace ``w``: the object's pose there (resting on the passive
      partner, or in the air when both hold actively), a mobile robot or pallet taking part
      placed under ``w``, and the configuration of each active end-effector involved from
      :func:`~mhandling.sim.kinematics.ik.solve_ik` at its grasp pose: an arm's seven joints, a
      mobile
      manipulator's base and arm. In a hand-over between two arms the giver is solved first
      and the taker kept clear of it, then, if that fails, the other way round.
    * A displacement to ``w``: an arm's configuration holding the object above its spot in
      ``w`` (the carried pose above); a mobile
      robot's base pose under ``w`` (``x``, ``y`` so that its tray is under the centre, yaw
      kept), checked free of collision; a conveyor's pallet position along the belt, within
      the pallet's travel.

    Held in the air by arms, an object that an arm grasps other than from the top may be
    turned about the vertical through its grasp point by quarter turns (the hand that holds it
    turns it), so that a handle faces the arm. A resting object is never turned: it lies as the
    hand that put it there left it, so the steps that put it down and pick it up agree. Each
    step is converted on its own: a robot's configuration is not carried from one step to the
    next (that is the motion planner's part).

    An arm putting an object down on a passive holder holds it :data:`PLACE_LIFT` above its
    resting pose (the grasp's and the placing's tolerances would otherwise press it into the
    surface). A transition from an arm also gives the giver's *retreat*
    (:attr:`StepConversion.retreat`): its tcp backed off by :data:`RETREAT` along its approach,
    then lifted by the first of :data:`RETREAT_LIFTS` it can reach, each on a straight
    joint-space path free of collision (with the scene, the arm itself and the object left
    behind); a giver that cannot back off fails the conversion. The kinematic executor runs it
    after the release, so that the new holder does not drive the object through the fingers.

    The gripper is open, as the kinematic executor leaves it; the jaw must fit the object
    along the closing line through the tcp (an object in the way of the open fingers fails the
    grasp). The scene is the ``home`` keyframe: furniture, pedestals and
    the other arms (at their home posture) are obstacles. Not counted are contacts with the
    object being grasped, with objects resting in the workspace at the start (their pose in
    the plan is not known per step), and with the mobile robots and pallets that take no part
    in the step (they drive elsewhere). A failure is a result with ``ok`` False and a reason
    naming the end-effector and the cause, not an exception.

GetFailedConversion and Backtracking (:func:`make_checker`, :func:`plan_with_kinematics`)
    The checker converts the steps of each candidate path in order and returns the first step
    that fails, as the arc key ``(source, target)`` that
    :func:`mhandling.planning.planner.plan_domain` removes before searching again. Conversions are
    cached
    per arc, object type and object pose, that is per (end-effector, grasp, workspace, object
    type) of the states involved and where the object stands: the objects of a queue share
    them.

Units: lengths in metres, angles in radians (degrees in scenario ``orientations``), times in
seconds; quaternions are MuJoCo's ``(w, x, y, z)``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum

import mujoco
import numpy as np

from mhandling.io.scenario import GraspApproach, ObjectEntry, Scenario
from mhandling.planning.domain import Arc, ArcKind, Domain, ObjectSpec, State
from mhandling.planning.planner import PlanStats, plan_domain
from mhandling.plans.plan import Plan, Step
from mhandling.sim.kinematics.ik import PENETRATION, arm_collision_pairs, collision_geoms, solve_ik
from mhandling.sim.kinematics.reachability import Z_TOL
from mhandling.sim.scene import names
from mhandling.sim.scene.builder import (
    GRIPPER_OPEN,
    EEInfo,
    Scene,
    _object_bottom,
    _quat_from_euler_deg,
    build_scene,
)

#: faces whose grasps approach from above the object (along its -z)
TOP_FACES = frozenset({"top", "upper", "rim"})
#: faces whose grasps approach from the side (horizontally, from the arm's base)
SIDE_FACES = frozenset({"side", "handle"})
#: spacing [m] of the slots along y in one workspace (the scene builder's spacing)
SLOT_SPACING = 0.14
#: object models whose top grasps may turn freely about the approach (round about their z)
AXISYMMETRIC_MODELS = frozenset({"cylinder", "ball"})
#: gap [m] from a closed finger's inner face to the tcp's closing axis (jaw gap 2 * (0.002 + q))
FINGER_INNER = 0.002
#: thickness [m] of a finger across the closing direction (the gripper model's)
FINGER_THICKNESS = 0.01
#: clearance [m] left between a finger and the object when closed onto it
FINGER_CLEARANCE = 0.002
#: an object rests in a workspace when its body origin is within the region grown by this [m]
RESTING_MARGIN = 0.05
#: orientation tolerance [rad] of the grasp poses
ROT_TOL = 0.02
#: position tolerance [m] of the grasp poses
POS_TOL = 1e-3
#: penetration [m] of a mobile robot placed under a workspace that counts as a collision
BASE_PENETRATION = 1e-3
#: rest height [m] of an object's lowest point above the surface (as the scene builder)
REST_GAP = 1e-4
#: height [m] above its resting pose from which an arm lets go of an object it puts down
PLACE_LIFT = 5e-3
#: how high [m] an arm holds an object at the end of a displacement above where it would be
#: set down: clear of a tray or pallet coming in under it, a short descent for the transfer
CARRY_CLEARANCE = 0.05
#: how far [m] an arm's tcp backs off along its approach after letting go of an object
RETREAT = 0.08
#: how far [m] it then lifts the gripper, clear of the object when its holder drives off:
#: the first of these it can
RETREAT_LIFTS = (0.2, 0.1, 0.05)
#: joint-space samples checked for collision along the straight path of a retreat
RETREAT_SAMPLES = 8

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


# --------------------------------------------------------------------------- scene context


@dataclass(frozen=True)
class _Candidate:
    """One tcp orientation to try: a full rotation, or only the z axis (turn free)."""

    rotation: np.ndarray
    free_turn: bool


class _Context:
    """What the conversions need of one scene, worked out once: joint addresses, the home
    configuration, object geometry, a scratch ``MjData``."""

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        model = scene.model
        self.model = model
        self.home = scene.data_at_home()
        self.data = mujoco.MjData(model)
        self.sc = scene.scenario
        self.entries: dict[str, ObjectEntry] = {o.name: o for o in self.sc.objects}
        self.obj_qadr = {
            o: int(model.jnt_qposadr[model.joint(info.joint).id])
            for o, info in scene.objects.items()
        }
        self.obj_body = {o: int(model.body(info.body).id) for o, info in scene.objects.items()}
        self.grasp_local = {
            o: np.asarray(model.site(f"{names.prefix(o)}grasp_centre").pos, dtype=float).copy()
            for o in scene.objects
        }
        self.obj_geoms: dict[str, list[int]] = {}
        for o, b in self.obj_body.items():
            self.obj_geoms[o] = [
                g
                for g in range(model.ngeom)
                if int(model.geom_bodyid[g]) == b
                and (model.geom_contype[g] or model.geom_conaffinity[g])
            ]
        self.home_obj_pos = {o: self.home.xpos[b].copy() for o, b in self.obj_body.items()}
        self.pairs: dict[str, list[tuple[list[str | int], list[str | int]]]] = {}
        self.fingers: dict[str, tuple[int, int]] = {}
        self.base_adr: dict[str, tuple[int, int, int]] = {}
        self.tray_offset: dict[str, np.ndarray] = {}
        for e, info in scene.end_effectors.items():
            if info.model in names.ARM_MODELS:
                g = names.gripper_prefix(e)
                self.fingers[e] = (
                    int(model.joint(f"{g}left_finger_joint").qposadr[0]),
                    int(model.joint(f"{g}right_finger_joint").qposadr[0]),
                )
            if info.model in names.BASE_MODELS:
                adr = tuple(int(model.joint(j).qposadr[0]) for j in names.base_joints(e))
                self.base_adr[e] = (adr[0], adr[1], adr[2])
                tray = f"{names.prefix(e)}tray"
                if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, tray) >= 0:
                    self.tray_offset[e] = (
                        self.home.site(tray).xpos[:2] - self.home.qpos[[adr[0], adr[1]]]
                    )
        self.subtree: dict[str, np.ndarray] = {}

    # -- scene facts

    def info(self, ee: str) -> EEInfo:
        return self.scene.end_effectors[ee]

    def object_model(self, obj: str) -> str:
        return self.scene.objects[obj].model

    def object_type(self, obj: str) -> str:
        return self.entries[obj].type

    def self_pairs(
        self, ee: str, others: Sequence[str] = ()
    ) -> list[tuple[list[str | int], list[str | int]]]:
        """Collision pairs for :func:`solve_ik`: the arm against itself and against the
        geoms of the end-effectors ``others`` (another arm in a hand-over)."""
        key = ee if not others else f"{ee}|{'|'.join(others)}"
        if key not in self.pairs:
            obstacles = [g for o in others for g in collision_geoms(self.model, names.prefix(o))]
            self.pairs[key] = arm_collision_pairs(self.model, names.prefix(ee), obstacles)
        return self.pairs[key]

    def mask(self, ee: str) -> np.ndarray:
        """Bodies of ``ee`` (the subtree of each of its root bodies)."""
        if ee not in self.subtree:
            m = self.model
            mask = np.zeros(m.nbody, dtype=bool)
            prefix = names.prefix(ee)
            for b in range(1, m.nbody):
                name = m.body(b).name
                mask[b] = name.startswith(prefix) or bool(mask[int(m.body_parentid[b])])
            self.subtree[ee] = mask
        return self.subtree[ee]

    def roaming(self, ee: str) -> bool:
        """Whether ``ee`` drives about without holding actively: a mobile robot or a pallet."""
        info = self.info(ee)
        return not info.active and (info.model in names.BASE_MODELS or info.model == "conveyor")

    def roaming_names(self, exclude: Iterable[str]) -> list[str]:
        """Name prefixes (for ``allowed_contacts``) of the roaming parts of the end-effectors
        not in ``exclude``: whole mobile robots, the pallet of a conveyor."""
        out = []
        skip = set(exclude)
        for e, info in self.scene.end_effectors.items():
            if e in skip or not self.roaming(e):
                continue
            out.append(f"{names.prefix(e)}pallet" if info.model == "conveyor" else names.prefix(e))
        return out

    def resting_in(self, ws: str) -> list[str]:
        """Objects whose initial pose lies in workspace ``ws`` (its region grown by
        :data:`RESTING_MARGIN`)."""
        box = self.sc.workspace(ws).box.grown(RESTING_MARGIN)
        out = []
        for o, p in self.home_obj_pos.items():
            lo, hi = box.lo, box.hi
            if lo[0] <= p[0] <= hi[0] and lo[1] <= p[1] <= hi[1] and lo[2] - 0.3 <= p[2] <= hi[2]:
                out.append(o)
        return out

    # -- data

    def reset(self) -> mujoco.MjData:
        """The scratch data at the home configuration, kinematics done."""
        d = self.data
        d.qpos[:] = self.home.qpos
        d.eq_active[:] = 0
        mujoco.mj_kinematics(self.model, d)
        return d

    def place_object(self, data: mujoco.MjData, obj: str, pose: Pose) -> None:
        adr = self.obj_qadr[obj]
        data.qpos[adr : adr + 3] = pose.position
        data.qpos[adr + 3 : adr + 7] = pose.quaternion
        mujoco.mj_kinematics(self.model, data)


_CONTEXTS: dict[int, tuple[Scene, _Context]] = {}


def _ctx(scene: Scene) -> _Context:
    entry = _CONTEXTS.get(id(scene))
    if entry is not None and entry[0] is scene and entry[1].model is scene.model:
        return entry[1]
    while len(_CONTEXTS) >= 8:
        _CONTEXTS.pop(next(iter(_CONTEXTS)))
    ctx = _Context(scene)
    _CONTEXTS[id(scene)] = (scene, ctx)
    return ctx


@functools.lru_cache(maxsize=256)
def _bottom(model_name: str, quat: Quat) -> float:
    """Lowest z [m] of an object model turned by ``quat`` (its body origin at 0)."""
    return _object_bottom(model_name, np.asarray(quat, dtype=float))


# --------------------------------------------------------------------------- object poses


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


# --------------------------------------------------------------------------- grasp poses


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


# --------------------------------------------------------------------------- conversion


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


# --------------------------------------------------------------------------- checker


@dataclass(frozen=True)
class Rejection:
    """An arc the checker rejected: the object, the arc and the failed conversion."""

    obj: str
    arc: tuple[State, State]
    conversion: StepConversion

    def __str__(self) -> str:
        return f"{self.obj}: {self.arc[0]} -> {self.arc[1]} rejected ({self.conversion.reason})"


@dataclass
class KinematicChecker:
    """GetFailedConversion for :func:`mhandling.planning.planner.plan_domain`: converts the steps
    of a
    candidate path in order and returns the first failing arc ``(source, target)``, else
    None. Records what it did.

    Attributes:
        scene: The scene.
        cache: Whether conversions are kept per arc, object type and object pose.
        rejections: Every rejected arc, in order.
        calls: Candidate paths checked.
        conversions: Steps converted (cache misses).
        hits: Steps answered from the cache.
        seconds: Wall time spent converting [s], per object.
    """

    scene: Scene
    cache: bool = True
    rejections: list[Rejection] = field(default_factory=list)
    calls: int = 0
    conversions: int = 0
    hits: int = 0
    seconds: dict[str, float] = field(default_factory=dict)
    _cache: dict[tuple[object, ...], StepConversion] = field(default_factory=dict, repr=False)

    def __call__(self, obj: ObjectSpec, steps: tuple[Step, ...]) -> tuple[State, State] | None:
        t0 = time.perf_counter()
        self.calls += 1
        name = self._object_name(obj)
        try:
            for step in steps:
                conv = self.convert(name, step)
                if not conv.ok:
                    self.rejections.append(Rejection(obj.name, step.key, conv))
                    return step.key
            return None
        finally:
            self.seconds[obj.name] = self.seconds.get(obj.name, 0.0) + time.perf_counter() - t0

    def convert(self, obj: str, step: Step) -> StepConversion:
        """:func:`convert_step`, through the cache."""
        if not self.cache:
            self.conversions += 1
            return convert_step(self.scene, obj, step)
        ctx = _ctx(self.scene)
        key = self._key(ctx, obj, step)
        hit = self._cache.get(key)
        if hit is not None:
            self.hits += 1
            return dataclasses.replace(hit, obj=obj, step=step, seconds=0.0, cached=True)
        self.conversions += 1
        conv = convert_step(self.scene, obj, step)
        self._cache[key] = conv
        return conv

    @staticmethod
    def _key(ctx: _Context, obj: str, step: Step) -> tuple[object, ...]:
        resting = step.target
        if step.is_transition:
            passive = [s for s in step.key if not ctx.info(s.ee).active]
            resting = passive[-1] if passive else step.source
        pose, _ = _pose_in_plan(ctx, obj, resting, carried=not step.is_transition)
        where = tuple(round(v, 3) for v in pose.position + pose.quaternion)
        return (step.source, step.target, ctx.object_type(obj), ctx.object_model(obj), where)

    def _object_name(self, obj: ObjectSpec) -> str:
        if obj.name in self.scene.objects:
            return obj.name
        for o in self.scene.scenario.objects:  # a domain object of a known type
            if obj.type is not None and o.type == obj.type:
                return o.name
        raise KeyError(f"object {obj.name!r} is not in the scene {self.scene.scenario.name!r}")


def make_checker(scene: Scene, *, cache: bool = True) -> KinematicChecker:
    """The checker (GetFailedConversion) to pass as ``plan_domain(domain, checker=...)``."""
    return KinematicChecker(scene, cache)


def domain_of(scenario: Scenario) -> Domain:
    """The planning domain of a scenario (through the in-memory configuration database)."""
    from mhandling.io.database import domain_from_db, to_memory

    con = to_memory(scenario)
    try:
        return domain_from_db(con, scenario.source)
    finally:
        con.close()


def plan_with_kinematics(
    scenario: Scenario,
    planner: str = "sipp",
    *,
    scene: Scene | None = None,
    checker: KinematicChecker | None = None,
    stats: PlanStats | None = None,
) -> tuple[Plan, Scene, dict[str, list[Arc]]]:
    """Plan a scenario's queue with backtracking on kinematically impossible arcs.

    Args:
        scenario: The scenario.
        planner: ``"sipp"`` or ``"paper"``.
        scene: Its scene, if already built.
        checker: A checker of that scene, to read its records afterwards.
        stats: Filled with the planner's statistics.

    Returns:
        The plan, the scene, and per object (every object of the queue) the arcs the checker
        rejected and the planner removed, in order.
    """
    scene = scene if scene is not None else build_scene(scenario)
    checker = checker if checker is not None else make_checker(scene)
    stats = stats if stats is not None else PlanStats()
    domain = domain_of(scenario)
    plan = plan_domain(domain, planner, checker=checker, stats=stats)
    removed = {o.name: list(stats.removed_arcs.get(o.name, [])) for o in domain.objects}
    return plan, scene, removed


def convert_plan(scene: Scene, plan: Plan) -> dict[str, list[StepConversion]]:
    """GraphToCartesian for every step of every planned object of ``plan``."""
    checker = make_checker(scene)
    return {o.name: [checker.convert(o.name, s) for s in o.steps] for o in plan.planned}


def failed_conversions(conversions: Mapping[str, Sequence[StepConversion]]) -> list[str]:
    """The failed conversions of :func:`convert_plan`, one line each."""
    return [str(c) for convs in conversions.values() for c in convs if not c.ok]
