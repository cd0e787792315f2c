"""Collision-free motions for the robots of a scene: arm paths with OMPL, mobile-base paths on
an occupancy grid, and time parameterisation.

* :class:`ArmValidity` decides whether one arm, at joint angles ``q``, touches anything: its
  own links and gripper (geoms prefixed ``E/``) against everything else of the scene where it
  stands in a given ``MjData`` (other robots, furniture, objects), plus self-collision (MuJoCo's
  parent-child filter and the model's ``<exclude>`` pairs apply). A held object moves with the
  gripper by the transform it has at the start and is checked against the environment and the
  arm, not against the gripper holding it. The object the arm goes to take is an obstacle to
  its links like any other object, but not to its gripper (the geoms under
  ``E/gripper/gripper_base``: mount, palm, fingers, pads), which must reach around it. The
  check runs on a private, bitmask-filtered copy of the model
  (:func:`mhandling.sim.collision.focus_model`) compiled without the scene's visual geoms
  (:func:`collision_model`), so the narrow phase only computes contacts of the arm: 7 to 16 µs
  per configuration on the bundled factories, one core.
* :func:`plan_arm` plans in the arm's seven joint angles with OMPL (RRT-Connect by default, or
  RRT*), simplifies with OMPL's simplifier, then shortcuts and re-checks every segment as a
  whole by conservative advancement (:meth:`ArmValidity.segment_valid`): OMPL's motion check
  only samples configurations at its resolution, and thin parts (fingers, table tops) can
  slip between its samples.
* :class:`OccupancyGrid` projects the part of the scene's collision geometry within a z band
  onto the floor; :func:`plan_base` plans a mobile robot's planar joints (``E/base_x``,
  ``E/base_y``, ``E/base_yaw``) in OMPL's SE(2) with its rectangular footprint tested against
  the grid of the band it occupies (by default the floor to its own height plus
  :data:`BASE_HEADROOM`: an arm holding its gripper above a tray is no obstacle). The robots
  are holonomic, so straight segments in SE(2) are feasible motions.
* :func:`time_parameterize` turns a :class:`JointPath` into a :class:`Trajectory`: on each
  segment one trapezoidal (or triangular) profile that all joints share, stopping at every
  waypoint, within per-joint speed and acceleration limits (:data:`ARM_VMAX`, :data:`BASE_VMAX`).
* :func:`bench_motion` measures planning times and the cost of a validity check.

Every failure is a :class:`MotionError` naming the end-effector and the cause.

Units: metres, radians, seconds. OMPL's log level is lowered to warnings while planning, and
OMPL's random generator is seeded for every query, so that results repeat.
"""

from __future__ import annotations

import copy
import itertools
import math
import time
import weakref
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Literal

import mujoco
import numpy as np
import ompl.base as ob
import ompl.geometric as og
import ompl.util as ou
from rich import box
from rich.console import Console
from rich.table import Table

from mhandling.errors import MhandlingError
from mhandling.sim.collision import (
    MOVING,
    FocusedModel,
    focus_model,
    geom_label,
    gripper_root,
    handling_geoms,
    set_collision_fields,
    subtree_mask,
)
from mhandling.sim.kinematics.ik import PENETRATION
from mhandling.sim.scene import names
from mhandling.sim.scene.builder import Scene, geom_entity

# --------------------------------------------------------------------------------------------
# limits

#: commonly cited maximum joint speeds of the KUKA LWR 4+, joints 1 to 7 [deg/s]
LWR4_MAX_SPEED_DEG: tuple[float, ...] = (110.0, 110.0, 128.0, 128.0, 204.0, 184.0, 184.0)
#: fraction of the maximum joint speeds used for planned motions
ARM_SPEED_FRACTION = 0.7
#: joint speed limits of planned arm motions [rad/s]
ARM_VMAX: tuple[float, ...] = tuple(
    ARM_SPEED_FRACTION * math.radians(v) for v in LWR4_MAX_SPEED_DEG
)
#: seconds an arm joint takes to reach its speed limit from rest [s]
ARM_RAMP_TIME = 0.5
#: joint acceleration limits of planned arm motions [rad/s²]
ARM_AMAX: tuple[float, ...] = tuple(v / ARM_RAMP_TIME for v in ARM_VMAX)
#: mobile base limits for (x [m/s], y [m/s], yaw [rad/s]); x and y together bound the speed
#: in the plane (see :func:`time_parameterize`)
BASE_VMAX: tuple[float, float, float] = (0.5, 0.5, 1.0)
#: mobile base acceleration limits (x, y [m/s²], yaw [rad/s²])
BASE_AMAX: tuple[float, float, float] = (0.5, 0.5, 1.0)

# --------------------------------------------------------------------------------------------
# planning constants

#: planners :func:`plan_arm` knows
Planner = Literal["rrtconnect", "rrtstar"]
PLANNERS: tuple[str, ...] = ("rrtconnect", "rrtstar")
#: joint step [rad] of the quick discrete test that rules out colliding shortcuts before the
#: whole-segment test
QUICK_STEP = 0.05
#: distance [m] up to which arm clearances are measured for the segment test
SEGMENT_MARGIN = 0.05
#: default z band [m] of an occupancy grid: the height a mobile robot and its load occupy
BASE_Z_BAND: tuple[float, float] = (0.0, 1.0)
#: clearance [m] above a mobile robot's own height in the band :func:`plan_base` uses
BASE_HEADROOM = 0.03
#: free floor [m] added around the scene's geometry on every side of an occupancy grid
GRID_MARGIN = 1.0
#: how many times a path that fails the fine re-check is planned again (resolution / 4 each)
_RETRIES = 1
#: target of the benchmark: median RRT-Connect planning time [ms]
TARGET_PLAN_MS = 20.0


class MotionError(MhandlingError):
    """A motion cannot be planned: a start or goal in collision or outside the limits, no path
    within the time budget, or a request that does not fit the scene.

    Attributes:
        ee: The end-effector the motion was for.
        cause: What went wrong, in words.
        contacts: The contacts (or obstacles) found, when a state is in collision.
    """

    def __init__(self, ee: str, cause: str, contacts: Sequence[str] = ()) -> None:
        self.ee = ee
        self.cause = cause
        self.contacts = tuple(contacts)
        text = f"{ee}: {cause}"
        if self.contacts:
            shown = ", ".join(self.contacts[:5])
            more = f" and {len(self.contacts) - 5} more" if len(self.contacts) > 5 else ""
            text += f" ({shown}{more})"
        super().__init__(text)


# --------------------------------------------------------------------------------------------
# results


@dataclass(frozen=True, eq=False)
class JointPath:
    """A geometric path: straight segments in joint space between waypoints.

    Attributes:
        joints: Names of the joints, in the order of the columns of ``waypoints``.
        waypoints: Shape ``(k, len(joints))`` (``k >= 2`` from the planners); joint values
            [rad or m]; the first row is the start, the last the goal.
        planner: What produced it (``"direct"`` when the straight segment was free,
            ``"rrtconnect"``, ``"rrtstar"``).
        planning_time: Wall-clock time of the whole planning call [s].
        validity_checks: Collision checks made while planning.
    """

    joints: tuple[str, ...]
    waypoints: np.ndarray
    planner: str = ""
    planning_time: float = 0.0
    validity_checks: int = 0

    def __post_init__(self) -> None:
        w = np.array(self.waypoints, dtype=float)
        if w.ndim != 2 or w.shape[1] != len(self.joints) or w.shape[0] < 1:
            raise ValueError(
                f"waypoints must have shape (k, {len(self.joints)}), not {np.shape(self.waypoints)}"
            )
        w.setflags(write=False)
        object.__setattr__(self, "waypoints", w)
        object.__setattr__(self, "joints", tuple(self.joints))

    @property
    def start(self) -> np.ndarray:
        return self.waypoints[0]

    @property
    def goal(self) -> np.ndarray:
        return self.waypoints[-1]

    @property
    def length(self) -> float:
        """Sum of the Euclidean lengths of the segments in joint space [rad or m]."""
        return float(np.linalg.norm(np.diff(self.waypoints, axis=0), axis=1).sum())

    def dense(self, step: float) -> np.ndarray:
        """Configurations along the path, no joint changing by more than ``step`` between two
        consecutive ones (waypoints included), shape ``(m, len(joints))``."""
        rows = [self.waypoints[:1]]
        for a, b in itertools.pairwise(self.waypoints):
            n = max(1, math.ceil(float(np.max(np.abs(b - a))) / step))
            s = np.arange(1, n + 1)[:, None] / n
            rows.append(a + s * (b - a))
        return np.vstack(rows)


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Joint positions over time, stopping at every knot.

    Between two knots the joints follow the straight segment with one shared profile: a
    trapezoidal (or triangular) speed profile when ``profile`` is given, else a constant
    speed.

    Attributes:
        joints: Joint names, as the columns of ``positions``.
        times: Knot times [s], shape ``(k,)``, starting at 0, non-decreasing.
        positions: Joint values at the knots [rad or m], shape ``(k, len(joints))``.
        duration: ``times[-1]`` [s].
        profile: Per segment ``(t_ramp [s], accel)``: the time to reach the cruise speed, and
            the acceleration of the path parameter ``s`` (0 to 1 along the segment) [1/s²];
            shape ``(k - 1, 2)``.
    """

    joints: tuple[str, ...]
    times: np.ndarray
    positions: np.ndarray
    duration: float
    profile: np.ndarray | None = field(default=None)

    def _segment(self, t: float) -> tuple[int, float, float]:
        """Segment index, time into it and its duration at time ``t`` (clamped)."""
        times = self.times
        if len(times) < 2:
            return 0, 0.0, 0.0
        t = min(max(float(t), 0.0), self.duration)
        k = int(np.searchsorted(times, t, side="right")) - 1
        k = min(max(k, 0), len(times) - 2)
        return k, t - float(times[k]), float(times[k + 1] - times[k])

    def _s(self, k: int, tau: float, length: float) -> tuple[float, float]:
        """Path parameter and its rate [1/s] on segment ``k`` at time ``tau`` into it."""
        if length <= 0.0:
            return 1.0, 0.0
        if self.profile is None:
            return tau / length, 1.0 / length
        ramp, acc = (float(x) for x in self.profile[k])
        if tau < ramp:
            return 0.5 * acc * tau * tau, acc * tau
        if tau <= length - ramp:
            return 0.5 * acc * ramp * ramp + acc * ramp * (tau - ramp), acc * ramp
        rest = max(length - tau, 0.0)
        return 1.0 - 0.5 * acc * rest * rest, acc * rest

    def sample(self, t: float) -> np.ndarray:
        """Joint values at time ``t`` [s] (held at the ends outside ``[0, duration]``)."""
        if len(self.times) < 2:
            return np.array(self.positions[0], dtype=float)
        k, tau, length = self._segment(t)
        s, _ = self._s(k, tau, length)
        a, b = self.positions[k], self.positions[k + 1]
        return np.asarray(a + s * (b - a), dtype=float)

    def velocity(self, t: float) -> np.ndarray:
        """Joint velocities at time ``t`` [rad/s or m/s] (zero outside ``[0, duration]``)."""
        if len(self.times) < 2 or t <= 0.0 or t >= self.duration:
            return np.zeros(len(self.joints))
        k, tau, length = self._segment(t)
        _, rate = self._s(k, tau, length)
        return np.asarray(rate * (self.positions[k + 1] - self.positions[k]), dtype=float)

    def sample_many(self, ts: Sequence[float] | np.ndarray) -> np.ndarray:
        """:meth:`sample` at each time of ``ts``, shape ``(len(ts), len(joints))``."""
        return np.array([self.sample(float(t)) for t in ts])


# --------------------------------------------------------------------------------------------
# arm validity


def _model_of(scene_or_model: Scene | mujoco.MjModel) -> mujoco.MjModel:
    return scene_or_model.model if isinstance(scene_or_model, Scene) else scene_or_model


#: id of a scene -> (the scene, its model, the same model without the geoms that never collide,
#: sites, cameras and lights); an entry goes when its scene does (scenes are not hashable)
_SLIM: dict[int, tuple[weakref.ref[Scene], mujoco.MjModel, mujoco.MjModel]] = {}


def collision_model(scene_or_model: Scene | mujoco.MjModel) -> mujoco.MjModel:
    """The model collision checks run on: for a scene, a copy compiled without its visual
    geoms, sites, cameras and lights (the same bodies, joints and ``qpos``; MuJoCo's fixed
    cost per check falls by about a third), cached per scene; a model is used as it is."""
    if not isinstance(scene_or_model, Scene):
        return scene_or_model
    scene = scene_or_model
    cached = _SLIM.get(id(scene))
    if cached is not None and cached[0]() is scene and cached[1] is scene.model:
        return cached[2]
    slim = scene.model
    try:
        spec = scene.spec.copy()
        for geom in list(spec.geoms):
            if geom.contype == 0 and geom.conaffinity == 0:
                spec.delete(geom)
        for element in [*spec.sites, *spec.cameras, *spec.lights]:
            spec.delete(element)
        compiled = spec.compile()
        if compiled.nq == slim.nq and compiled.nbody == slim.nbody:
            slim = compiled
    except Exception:  # a sensor or tendon on a site, say: check on the whole model
        slim = scene.model
    if id(scene) not in _SLIM:
        weakref.finalize(scene, _SLIM.pop, id(scene), None)
    _SLIM[id(scene)] = (weakref.ref(scene), scene.model, slim)
    return slim


def _body_id(model: mujoco.MjModel, name: str) -> int:
    return int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name))


def _entity_bodies(model: mujoco.MjModel, entity: str) -> np.ndarray:
    """Mask of the bodies whose name starts with ``entity/``."""
    prefix = names.prefix(entity)
    out = np.zeros(model.nbody, dtype=bool)
    for b in range(model.nbody):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or ""
        out[b] = name.startswith(prefix)
    return out


class ArmValidity:
    """Collision check of one arm of a scene at joint angles ``q`` (see the module text).

    Two checks are offered. :meth:`is_valid` tests one configuration. :meth:`segment_valid`
    tests a whole straight segment in joint space by conservative advancement: a second copy
    of the model with a margin of ``margin`` [m] on the arm's geoms reports, at each end, the
    distance of every geom pair closer than the margin; no point of a geom moved by joints
    ``j`` travels farther than ``sum_j r_j |dq_j|`` along the segment (``r_j``: the largest
    distance from joint ``j``'s anchor to a point of a geom it moves), so when the distances at
    both ends add up to at least that travel for every pair (counting only the joints that move
    one geom of the pair relative to the other) no pair can meet in between. Otherwise the
    segment is halved and each half tested in turn. The result holds for the segment as a
    whole, not only at sampled points.

    Args:
        scene_or_model: The scene (or its compiled model); not changed.
        data: Where everything else stands (other robots, objects, the arm's own fingers);
            copied, not changed.
        ee: The arm's end-effector name (joints ``ee/joint1`` ... ``ee/joint7``).
        held_object: An object held by the gripper: its bodies (``O/...``) move with the
            gripper body by their relative pose in ``data``, and are checked against everything
            but the gripper.
        take_object: The object the arm goes to grasp: its gripper's geoms may touch it, its
            links may not.
        ignore_objects: Objects that are no obstacle to any geom of the arm (for measurements
            of the planner alone; a run passes the object it takes as ``take_object``).
        penetration: Contacts deeper than this [m] are collisions.
        margin: Distance [m] up to which :meth:`segment_valid` measures clearances; a larger
            one allows longer steps far from obstacles and costs more contacts per check.

    Raises:
        MotionError: The model has no such arm or object.
    """

    def __init__(
        self,
        scene_or_model: Scene | mujoco.MjModel,
        data: mujoco.MjData,
        ee: str,
        *,
        held_object: str | None = None,
        take_object: str | None = None,
        ignore_objects: Sequence[str] = (),
        penetration: float = PENETRATION,
        margin: float = SEGMENT_MARGIN,
    ) -> None:
        self.source = _model_of(scene_or_model)
        model = collision_model(scene_or_model)
        self.ee = ee
        self.penetration = float(penetration)
        self.margin = float(margin)
        self.held_object = held_object
        self.joints: tuple[str, ...] = tuple(names.arm_joints(ee))
        ids = [int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j)) for j in self.joints]
        if any(i < 0 for i in ids) or any(
            model.jnt_type[i] != mujoco.mjtJoint.mjJNT_HINGE for i in ids
        ):
            raise MotionError(ee, f"the model has no arm joints {self.joints[0]} ... (7 hinges)")
        adr = np.array([model.jnt_qposadr[i] for i in ids])
        first = int(adr[0])
        self._index: slice | np.ndarray = (
            slice(first, first + len(adr))
            if np.array_equal(adr, np.arange(first, first + len(adr)))
            else adr
        )
        limited = model.jnt_limited[ids].astype(bool)
        ranges = np.array(model.jnt_range[ids], dtype=float)
        ranges[~limited] = (-math.pi, math.pi)
        #: joint limits [rad]
        self.lower: np.ndarray = ranges[:, 0].copy()
        self.upper: np.ndarray = ranges[:, 1].copy()

        moving_bodies = subtree_mask(model, int(model.jnt_bodyid[ids[0]]))
        self._gripper = gripper_root(model, ee)

        carried_bodies = np.zeros(model.nbody, dtype=bool)
        self._held_body = -1
        self._held_adr = -1
        if held_object is not None:
            carried_bodies = _entity_bodies(model, held_object)
            roots = [
                b
                for b in np.flatnonzero(carried_bodies)
                if not carried_bodies[model.body_parentid[b]]
            ]
            free = [
                b
                for b in roots
                if model.body_jntnum[b] >= 1
                and model.jnt_type[model.body_jntadr[b]] == mujoco.mjtJoint.mjJNT_FREE
            ]
            if len(free) != 1:
                raise MotionError(
                    ee, f"held object {held_object!r}: no single body with a free joint"
                )
            self._held_body = int(free[0])
            self._held_adr = int(model.jnt_qposadr[model.body_jntadr[self._held_body]])
        ignored_bodies = np.zeros(model.nbody, dtype=bool)
        for obj in ignore_objects:
            bodies = _entity_bodies(model, obj)
            if not bodies.any():
                raise MotionError(ee, f"unknown object {obj!r} to ignore")
            ignored_bodies |= bodies
        taken_bodies = np.zeros(model.nbody, dtype=bool)
        if take_object is not None:
            taken_bodies = _entity_bodies(model, take_object)
            if not taken_bodies.any():
                raise MotionError(ee, f"unknown object {take_object!r} to take")

        gb = model.geom_bodyid
        #: the filtered copy and the class of each geom
        self.focused: FocusedModel = focus_model(
            model,
            moving_bodies[gb],
            carried=carried_bodies[gb],
            skipped=handling_geoms(model, ee),  # the contact rule
            taken=taken_bodies[gb],
            ignored=ignored_bodies[gb],
        )
        self.model = self.focused.model
        self._filter = self.focused.needs_filter
        self.data = self._private_data(self.model, data)
        # the copy with margins on the arm's (and the held object's) geoms, for clearances
        classes = self.focused.classes
        self._near_model = copy.deepcopy(self.model)
        set_collision_fields(self._near_model, classes >= MOVING, margin=self.margin)
        # the midphase's bounding volumes were made at compile time without these margins
        # (only their bodies' margins widen them): it stays off, so that no pair that is near
        # but apart can be dropped
        self._near_model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_MIDPHASE
        self._near_data = self._private_data(self._near_model, data)

        self._rel_pos = np.zeros(3)
        self._rel_quat = np.array([1.0, 0.0, 0.0, 0.0])
        self._tmp3 = np.zeros(3)
        self._tmp4 = np.zeros(4)
        d = self.data
        if self._held_body >= 0:
            g, o = self._gripper, self._held_body
            rot = d.xmat[g].reshape(3, 3)
            self._rel_pos = rot.T @ (d.xpos[o] - d.xpos[g])
            inverse = np.zeros(4)
            mujoco.mju_negQuat(inverse, d.xquat[g])
            mujoco.mju_mulQuat(self._rel_quat, inverse, d.xquat[o])
        #: configuration of the arm in ``data`` [rad]
        self.q0: np.ndarray = np.array(data.qpos[self._index], dtype=float)
        self._place_held(self.model, d)
        self._chain, self.reach = self._lever_arms(model, d, ids, carried_bodies[gb])
        #: number of configurations checked so far (by every method)
        self.calls = 0

    @staticmethod
    def _private_data(model: mujoco.MjModel, data: mujoco.MjData) -> mujoco.MjData:
        own = _kinematics_copy(model, data)
        return own

    def _lever_arms(
        self, model: mujoco.MjModel, d: mujoco.MjData, ids: Sequence[int], carried: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Per geom, how many of the arm's joints move it (0 for the environment, 7 for the
        gripper and a held object); per joint, the largest distance [m] from its anchor to a
        point of a geom it moves (an upper bound, the same at every configuration)."""
        n = len(ids)
        chain = np.zeros(model.ngeom, dtype=np.int64)
        for k, j in enumerate(ids, start=1):
            below = subtree_mask(model, int(model.jnt_bodyid[j]))[model.geom_bodyid]
            chain[below] = k
        chain[carried] = n
        anchors = np.array([d.xanchor[j] for j in ids])
        hops = np.linalg.norm(np.diff(anchors, axis=0), axis=1)  # fixed: both on joint axes
        reach = np.zeros(n)
        for g in np.flatnonzero((chain > 0) & (self.focused.classes >= MOVING)):
            last = int(chain[g]) - 1
            tail = float(np.linalg.norm(d.geom_xpos[g] - anchors[last])) + float(
                model.geom_rbound[g]
            )
            for j in range(last + 1):
                reach[j] = max(reach[j], float(hops[j:last].sum()) + tail)
        return chain, reach

    def _place_held(self, model: mujoco.MjModel, d: mujoco.MjData) -> None:
        """Put the held object where the gripper carries it (after the kinematics)."""
        if self._held_body < 0:
            return
        g, adr = self._gripper, self._held_adr
        mujoco.mju_rotVecQuat(self._tmp3, self._rel_pos, d.xquat[g])
        d.qpos[adr : adr + 3] = d.xpos[g] + self._tmp3
        mujoco.mju_mulQuat(self._tmp4, d.xquat[g], self._rel_quat)
        d.qpos[adr + 3 : adr + 7] = self._tmp4
        mujoco.mj_kinematics(model, d)

    def _pose(self, q: Sequence[float] | np.ndarray, near: bool = False) -> mujoco.MjData:
        model, d = (self._near_model, self._near_data) if near else (self.model, self.data)
        d.qpos[self._index] = q
        mujoco.mj_kinematics(model, d)
        self._place_held(model, d)
        mujoco.mj_collision(model, d)
        return d

    def is_valid(self, q: Sequence[float] | np.ndarray) -> bool:
        """Whether the arm at joint angles ``q`` [rad] penetrates nothing (limits not
        checked)."""
        self.calls += 1
        d = self._pose(q)
        if d.ncon == 0:
            return True
        dist = d.contact.dist
        if self._filter:
            geom = d.contact.geom
            dist = dist[self.focused.relevant(geom[:, 0], geom[:, 1])]
            if dist.size == 0:
                return True
        return bool(dist.min() >= -self.penetration)

    def clearances(self, q: Sequence[float] | np.ndarray) -> np.ndarray | None:
        """Clearances at ``q`` [m], or ``None`` when ``q`` is in collision.

        Entry ``[lo, hi]`` is the smallest distance between a geom moved by the first ``lo``
        joints and one moved by the first ``hi`` joints (0: the environment), capped at
        :attr:`margin`; shape ``(8, 8)`` for a 7-joint arm, ``lo <= hi``.
        """
        self.calls += 1
        d = self._pose(q, near=True)
        n = len(self.joints) + 1
        out = np.full((n, n), self.margin)
        if d.ncon == 0:
            return out
        dist = d.contact.dist
        geom = d.contact.geom
        if self._filter:
            keep = self.focused.relevant(geom[:, 0], geom[:, 1])
            dist, geom = dist[keep], geom[keep]
            if dist.size == 0:
                return out
        if dist.min() < -self.penetration:
            return None
        c1, c2 = self._chain[geom[:, 0]], self._chain[geom[:, 1]]
        np.minimum.at(out, (np.minimum(c1, c2), np.maximum(c1, c2)), dist)
        return out

    def _safe(self, near_a: np.ndarray, near_b: np.ndarray, dq: np.ndarray) -> bool:
        """Whether no geom pair can meet on a segment of joint change ``dq`` whose ends have
        the clearances ``near_a`` and ``near_b`` (see :meth:`clearances`)."""
        step = self.reach * np.abs(dq)  # farthest travel of a point, joint by joint [m]
        total = float(step.sum())
        if total > 2.0 * self.margin:  # pairs farther apart than the margin might meet
            return False
        if float(near_a.min()) + float(near_b.min()) >= total:
            return True
        travel = np.concatenate(([0.0], np.cumsum(step)))
        # relative travel of a geom moved by joints 1..hi against one moved by joints 1..lo
        return bool(np.all(near_a + near_b >= travel[None, :] - travel[:, None]))

    def segment_valid(
        self, a: np.ndarray, b: np.ndarray, step: float | None = None, *, min_step: float = 1e-3
    ) -> bool:
        """Whether the straight segment from ``a`` to ``b`` [rad] is free of collision.

        With ``step`` ``None``, by conservative advancement (see the class text) over the
        whole segment, halving it breadth-first (so a collision is found early) down to pieces
        of ``min_step`` [rad], which are accepted when both their ends are valid (where the
        arm grazes an obstacle within the allowed penetration). With a ``step`` [rad],
        configurations every ``step`` of the joint that changes most are checked instead
        (coarse to fine, the ends included).
        """
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        if step is not None:
            n = max(1, math.ceil(float(np.max(np.abs(b - a))) / step))
            return all(self.is_valid(a + (k / n) * (b - a)) for k in _bisection_order(n))
        near_a = self.clearances(a)
        near_b = self.clearances(b) if near_a is not None else None
        if near_a is None or near_b is None:
            return False
        queue = deque([(a, near_a, b, near_b)])
        while queue:
            qa, na, qb, nb = queue.popleft()
            dq = qb - qa
            if self._safe(na, nb, dq) or float(np.max(np.abs(dq))) <= min_step:
                continue
            mid = qa + 0.5 * dq
            nm = self.clearances(mid)
            if nm is None:
                return False
            queue.append((qa, na, mid, nm))
            queue.append((mid, nm, qb, nb))
        return True

    def contacts(self, q: Sequence[float] | np.ndarray) -> list[str]:
        """The penetrating contacts at ``q``, deepest first, one per geom pair, as
        ``"geom1 ~ geom2 (depth mm)"``."""
        d = self._pose(q)
        found = []
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom[0]), int(c.geom[1])
            if c.dist >= -self.penetration:
                continue
            if self._filter and not self.focused.relevant(np.array([g1]), np.array([g2]))[0]:
                continue
            found.append((float(c.dist), min(g1, g2), max(g1, g2)))
        found.sort()
        deepest: dict[tuple[int, int], float] = {}
        for dist, g1, g2 in found:  # deepest first: keep the first of each pair
            deepest.setdefault((g1, g2), dist)
        found = [(dist, g1, g2) for (g1, g2), dist in deepest.items()]
        return [
            f"{geom_label(self.model, g1)} ~ {geom_label(self.model, g2)} ({-dist * 1e3:.1f} mm)"
            for dist, g1, g2 in found
        ]

    def in_limits(self, q: Sequence[float] | np.ndarray, tol: float = 1e-9) -> bool:
        qa = np.asarray(q, dtype=float)
        return bool(np.all(qa >= self.lower - tol) and np.all(qa <= self.upper + tol))

    def random_valid(self, rng: np.random.Generator, tries: int = 1000) -> np.ndarray | None:
        """A collision-free configuration drawn uniformly within the limits, or ``None``."""
        for _ in range(tries):
            q = rng.uniform(self.lower, self.upper)
            if self.is_valid(q):
                return q
        return None


def _bisection_order(n: int) -> list[int]:
    """``0 .. n`` ordered ends first, then midpoints coarse to fine (a collision in the middle
    of a segment is found early)."""
    order = [n, 0]
    seen = {0, n}
    queue = [(0, n)]
    while queue:
        nxt = []
        for lo, hi in queue:
            if hi - lo < 2:
                continue
            mid = (lo + hi) // 2
            if mid not in seen:
                seen.add(mid)
                order.append(mid)
            nxt += [(lo, mid), (mid, hi)]
        queue = nxt
    return order


# --------------------------------------------------------------------------------------------
# OMPL plumbing


@contextmanager
def _ompl_quiet() -> Iterator[None]:
    """OMPL at warning level (no information lines) for the duration."""
    previous = ou.getLogLevel()
    if previous.value < ou.LogLevel.LOG_WARN.value:
        ou.setLogLevel(ou.LogLevel.LOG_WARN)
    try:
        yield
    finally:
        ou.setLogLevel(previous)


def _seed_ompl(seed: int) -> None:
    """Seed OMPL's generator of random seeds: the samplers and simplifiers made afterwards
    draw the same numbers. OMPL logs an error when numbers were drawn before (they were, by
    an earlier query: harmless here, as every query makes its own), and refuses 0."""
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    try:
        ou.RNG.setSeed(int(seed) % (2**31 - 1) + 1)
    finally:
        ou.setLogLevel(level)


def _real_vector_space(lower: np.ndarray, upper: np.ndarray) -> ob.RealVectorStateSpace:
    space = ob.RealVectorStateSpace(len(lower))
    bounds = ob.RealVectorBounds(len(lower))
    for i, (lo, hi) in enumerate(zip(lower, upper, strict=True)):
        bounds.setLow(i, float(lo))
        bounds.setHigh(i, float(hi))
    space.setBounds(bounds)
    return space


def _solve(
    space: ob.StateSpace,
    valid: Callable[[ob.State], bool],
    start: ob.State,
    goal: ob.State,
    *,
    planner: str,
    timeout: float,
    resolution: float,
    simplify: str,
) -> og.PathGeometric | None:
    """Plan with OMPL and simplify with OMPL's simplifier; the path, or ``None`` without an
    exact solution. ``simplify``: ``"reduce"`` (``PathSimplifier.reduceVertices`` and
    ``collapseCloseVertices``: cheap) or ``"full"`` (``SimpleSetup.simplifySolution``: also
    shortcuts and B-spline smoothing until nothing improves)."""
    ss = og.SimpleSetup(space)
    ss.setStateValidityChecker(valid)
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(resolution)
    ss.setStartAndGoalStates(start, goal)
    ss.setPlanner(og.RRTstar(si) if planner == "rrtstar" else og.RRTConnect(si))
    status = ss.solve(timeout)
    if status.getStatus() != ob.PlannerStatus.EXACT_SOLUTION:
        return None
    if simplify == "full":
        ss.simplifySolution()
        return ss.getSolutionPath()
    path = ss.getSolutionPath()
    simplifier = og.PathSimplifier(si)
    simplifier.reduceVertices(path)
    simplifier.collapseCloseVertices(path)
    return path


def _shortcut(
    points: list[np.ndarray],
    segment_ok: Callable[[np.ndarray, np.ndarray], bool],
    quick_ok: Callable[[np.ndarray, np.ndarray], bool] | None = None,
) -> list[np.ndarray] | None:
    """Greedy shortcutting: from each kept waypoint, jump to the farthest later one that is
    reachable by a free straight segment (``quick_ok``, a cheap test that may accept a
    colliding segment, rules out most candidates before ``segment_ok`` decides). ``None`` when
    two consecutive waypoints are not joined by a free segment."""
    out = [points[0]]
    i = 0
    last = len(points) - 1
    while i < last:
        j = last
        while j > i + 1 and not (
            (quick_ok is None or quick_ok(points[i], points[j]))
            and segment_ok(points[i], points[j])
        ):
            j -= 1
        if j == i + 1 and not segment_ok(points[i], points[j]):
            return None
        out.append(points[j])
        i = j
    return out


# --------------------------------------------------------------------------------------------
# arm planning


def plan_arm(
    scene: Scene | mujoco.MjModel,
    data: mujoco.MjData,
    ee: str,
    q_goal: Sequence[float] | np.ndarray,
    *,
    q_start: Sequence[float] | np.ndarray | None = None,
    planner: Planner = "rrtconnect",
    timeout: float = 1.0,
    seed: int = 0,
    held_object: str | None = None,
    take_object: str | None = None,
    ignore_objects: Sequence[str] = (),
    resolution: float = 0.01,
    validity: ArmValidity | None = None,
    verify_step: float | None = None,
    simplify: Literal["reduce", "full"] = "reduce",
) -> JointPath:
    """A collision-free path of arm ``ee`` from ``q_start`` to ``q_goal`` (joint angles [rad]).

    The straight segment is tried first. Otherwise OMPL plans over the seven joints (a
    :class:`ompl.base.RealVectorStateSpace` bounded by the joint limits, the Python validity
    checker :meth:`ArmValidity.is_valid`, motions checked at ``resolution``) with RRT-Connect,
    or RRT* (which always spends its whole ``timeout``); OMPL's simplifier shortens the path,
    and a greedy shortcutting pass removes the waypoints a straight segment can skip. Every
    segment of the result is checked as a whole (:meth:`ArmValidity.segment_valid`): OMPL's
    motion check only samples configurations, and a path can cross a thin obstacle (a table
    top, a tray's rim, a finger's pad) between two samples. Such a path is planned again once,
    with the resolution divided by 4 (and again ``timeout``); when that path crosses an
    obstacle too, or none is found, the query fails.

    Args:
        scene: The scene (or its model).
        data: Where everything else stands; also the start when ``q_start`` is ``None``.
        ee: The arm's end-effector name.
        q_goal: Goal joint angles [rad], 7 values.
        q_start: Start joint angles [rad]; the arm's angles in ``data`` when ``None``.
        planner: ``"rrtconnect"`` or ``"rrtstar"``.
        timeout: Time given to the OMPL planner [s] (simplification and checks come on top,
            usually a few milliseconds).
        seed: Seed of OMPL's random numbers (the same query gives the same path with
            RRT-Connect; RRT*'s result depends on how many iterations its time allows).
        held_object: An object the gripper holds (see :class:`ArmValidity`).
        take_object: The object the arm goes to grasp: no obstacle to its gripper, an
            obstacle to its links (see :class:`ArmValidity`).
        ignore_objects: Objects that are no obstacle to any geom of the arm.
        resolution: OMPL's state validity checking resolution, as a fraction of the joint
            space's largest extent (0.01: about 0.14 rad for the LWR's limits).
        validity: A checker built before (for many queries in the same situation); it must be
            for ``ee``; ``held_object``, ``take_object`` and ``ignore_objects`` are then not
            used.
        verify_step: ``None`` to check the returned segments by conservative advancement, or
            a joint step [rad] to check configurations along them every ``verify_step``.
        simplify: OMPL's simplification: ``"reduce"`` (``PathSimplifier.reduceVertices`` and
            ``collapseCloseVertices``, cheap; the greedy pass does the rest) or ``"full"``
            (``SimpleSetup.simplifySolution``: shorter paths, about ten times the checks).

    Returns:
        The path; its first row is ``q_start``, its last ``q_goal``.

    Raises:
        MotionError: Start or goal outside the limits or in collision (with the contacts), an
            unknown planner, or no path within ``timeout``.
    """
    started = time.perf_counter()
    if planner not in PLANNERS:
        raise MotionError(ee, f"unknown planner {planner!r} (known: {', '.join(PLANNERS)})")
    if validity is None:
        validity = ArmValidity(
            scene,
            data,
            ee,
            held_object=held_object,
            take_object=take_object,
            ignore_objects=ignore_objects,
        )
    elif validity.ee != ee:
        raise MotionError(ee, f"the validity checker given is for {validity.ee}")
    calls0 = validity.calls
    n = len(validity.joints)
    start = validity.q0.copy() if q_start is None else np.array(q_start, dtype=float)
    goal = np.array(q_goal, dtype=float)
    for what, q in (("start", start), ("goal", goal)):
        if q.shape != (n,):
            raise MotionError(ee, f"the {what} has shape {q.shape}, expected ({n},)")
        _require_in_limits(ee, what, q, validity)
        if not validity.is_valid(q):
            raise MotionError(ee, f"the {what} configuration is in collision", validity.contacts(q))

    def finish(points: Sequence[np.ndarray], how: str) -> JointPath:
        return JointPath(
            validity.joints,
            np.array(points),
            how,
            time.perf_counter() - started,
            validity.calls - calls0,
        )

    def segment_ok(a: np.ndarray, b: np.ndarray) -> bool:
        return validity.segment_valid(a, b, verify_step)

    def quick_ok(a: np.ndarray, b: np.ndarray) -> bool:  # rules out most colliding segments
        return validity.segment_valid(a, b, QUICK_STEP)

    if quick_ok(start, goal) and segment_ok(start, goal):
        return finish([start, goal], "direct")

    space = _real_vector_space(validity.lower, validity.upper)
    is_valid = validity.is_valid

    def valid(state: ob.State) -> bool:
        return is_valid([state[i] for i in range(n)])

    for attempt in range(_RETRIES + 1):
        with _ompl_quiet():
            _seed_ompl(seed + attempt)
            s, g = space.allocState(), space.allocState()
            for i in range(n):
                s[i] = float(start[i])
                g[i] = float(goal[i])
            path = _solve(
                space,
                valid,
                s,
                g,
                planner=planner,
                timeout=timeout,
                resolution=resolution / 4**attempt,
                simplify=simplify,
            )
        if path is None:
            why = f"no path found within {timeout:g} s ({planner}"
            if attempt:
                why += ", after a path that crossed obstacles between OMPL's checks"
            raise MotionError(ee, f"{why}, {validity.calls - calls0} checks)")
        points = [
            np.array([path.getState(k)[i] for i in range(n)]) for k in range(path.getStateCount())
        ]
        points[0], points[-1] = start, goal
        kept = _shortcut(points, segment_ok, quick_ok)
        if kept is not None:
            return finish(kept, planner)
    raise MotionError(
        ee,
        f"every path found crossed obstacles between OMPL's checks ({planner}, "
        f"{_RETRIES + 1} attempts, the last at resolution {resolution / 4**_RETRIES:g})",
    )


def _require_in_limits(ee: str, what: str, q: np.ndarray, validity: ArmValidity) -> None:
    if validity.in_limits(q):
        return
    bad = [
        f"{j} = {v:.3f} rad not in [{lo:.3f}, {hi:.3f}]"
        for j, v, lo, hi in zip(validity.joints, q, validity.lower, validity.upper, strict=True)
        if not lo - 1e-9 <= v <= hi + 1e-9
    ]
    raise MotionError(ee, f"the {what} is outside the joint limits", bad)


# --------------------------------------------------------------------------------------------
# occupancy grid and mobile bases


def _geom_corners(model: mujoco.MjModel, data: mujoco.MjData, geom: int) -> np.ndarray:
    """The 8 corners [m] of a geom's bounding box (in its own frame), in the world frame."""
    centre, half = model.geom_aabb[geom, :3], model.geom_aabb[geom, 3:]
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    local = centre + signs * half
    rot = data.geom_xmat[geom].reshape(3, 3)
    return np.asarray(data.geom_xpos[geom] + local @ rot.T)


def _convex_hull(points: np.ndarray) -> np.ndarray:
    """Vertices of the convex hull of 2D points, counter-clockwise (monotone chain)."""
    pts = sorted({(round(float(x), 12), round(float(y), 12)) for x, y in points})
    if len(pts) <= 2:
        return np.array(pts)

    def cross(o: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, float]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[tuple[float, float]] = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def _inside_convex(hull: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Whether each point (x, y) lies in the counter-clockwise convex polygon ``hull``
    (boundary included)."""
    inside = np.ones(x.shape, dtype=bool)
    for k in range(len(hull)):
        ax, ay = hull[k]
        bx, by = hull[(k + 1) % len(hull)]
        inside &= (bx - ax) * (y - ay) - (by - ay) * (x - ax) >= -1e-12
    return inside


def _cap_radius(radius: float, z: float, z_band: tuple[float, float]) -> float:
    """Horizontal radius [m] of the part of a sphere (centre height ``z``) within the band."""
    below, above = z_band[0] - z, z - z_band[1]
    off = max(below, above, 0.0)
    return math.sqrt(radius * radius - off * off) if off < radius else 0.0


def _slab_polygon(corners: np.ndarray, z_band: tuple[float, float]) -> np.ndarray | None:
    """The floor projection (convex hull, 2D) of the part of a box (its 8 corners, ordered
    by the bits of (x, y, z) sign) between the band's heights, or ``None`` when it lies
    outside the band."""
    lo, hi = z_band
    z = corners[:, 2]
    pts = [corners[(z >= lo) & (z <= hi), :2]]
    for i in range(8):
        for bit in (1, 2, 4):
            j = i ^ bit
            if j < i:
                continue
            zi, zj = z[i], z[j]
            for level in (lo, hi):
                if (zi - level) * (zj - level) < 0:
                    t = (level - zi) / (zj - zi)
                    pts.append((corners[i, :2] + t * (corners[j, :2] - corners[i, :2]))[None])
    flat = np.vstack(pts)
    return flat if len(flat) else None


#: a geom's floor projection: ("polygon", points whose hull it is) or ("disks", centres
#: (k, 2), radii (k,))
FloorShape = tuple[str, np.ndarray, np.ndarray | None]


def _floor_shape(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    geom: int,
    z_band: tuple[float, float],
    spacing: float,
) -> FloorShape | None:
    """The projection on the floor of the part of ``geom`` within ``z_band``: exact for
    boxes and spheres, for capsules a union of disks covering it (sampled along the axis every
    ``spacing`` at most, radii grown by half of it), for vertical cylinders a disk, for other
    shapes the projection of the geom's bounding box. ``None`` outside the band."""
    gtype = int(model.geom_type[geom])
    size = model.geom_size[geom]
    centre = np.array(data.geom_xpos[geom])
    rot = data.geom_xmat[geom].reshape(3, 3)
    if gtype == mujoco.mjtGeom.mjGEOM_SPHERE:
        cap = _cap_radius(float(size[0]), float(centre[2]), z_band)
        return ("disks", centre[None, :2], np.array([cap])) if cap > 0 else None
    if gtype == mujoco.mjtGeom.mjGEOM_CAPSULE:
        r, half = float(size[0]), float(size[1])
        axis = rot[:, 2]
        n = max(2, math.ceil(2 * half / spacing) + 1)
        ts = np.linspace(-half, half, n)
        pts = centre + ts[:, None] * axis
        rho = np.array([_cap_radius(r, float(p[2]), z_band) for p in pts])
        padded = np.maximum(rho, np.maximum(np.roll(rho, 1), np.roll(rho, -1)))
        padded[0], padded[-1] = max(rho[0], rho[1]), max(rho[-1], rho[-2])
        keep = padded > 0
        if not keep.any():
            return None
        step = 2 * half / (n - 1)
        return ("disks", pts[keep, :2], padded[keep] + 0.5 * step)
    if gtype == mujoco.mjtGeom.mjGEOM_CYLINDER and abs(rot[2, 2]) > 0.999:
        r, half = float(size[0]), float(size[1])
        if centre[2] + half < z_band[0] or centre[2] - half > z_band[1]:
            return None
        return ("disks", centre[None, :2], np.array([r]))
    corners = _geom_corners(model, data, geom)
    poly = _slab_polygon(corners, z_band)
    return None if poly is None else ("polygon", poly, None)


def _floor_shapes(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    skip: np.ndarray,
    z_band: tuple[float, float],
    spacing: float,
) -> Iterator[tuple[int, FloorShape]]:
    """(geom, its floor shape) for every collision geom that is not a plane, not skipped, and
    reaches into the z band."""
    collides = (model.geom_contype | model.geom_conaffinity) != 0
    for g in range(model.ngeom):
        if not collides[g] or skip[g] or model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE:
            continue
        shape = _floor_shape(model, data, g, z_band, spacing)
        if shape is not None:
            yield g, shape


def _shape_extent(shape: FloorShape) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper (x, y) corners [m] of a floor shape's bounding box."""
    kind, pts, radii = shape
    if kind == "disks" and radii is not None:
        return (pts - radii[:, None]).min(axis=0), (pts + radii[:, None]).max(axis=0)
    return pts.min(axis=0), pts.max(axis=0)


def _rasterise(shape: FloorShape, gx: np.ndarray, gy: np.ndarray, half: float) -> np.ndarray:
    """Which cells (centres ``gx``, ``gy``, half side ``half``) a floor shape touches."""
    kind, pts, radii = shape
    if kind == "polygon":
        # a cell meets the polygon when its centre lies in the polygon grown by the cell
        offsets = np.array([[-half, -half], [-half, half], [half, -half], [half, half]])
        hull = _convex_hull((pts[:, None, :] + offsets[None, :, :]).reshape(-1, 2))
        if len(hull) < 3:
            return np.zeros(gx.shape, dtype=bool)
        return _inside_convex(hull, gx, gy)
    assert radii is not None
    hit = np.zeros(gx.shape, dtype=bool)
    for (px, py), rho in zip(pts, radii, strict=True):
        # distance from the disk's centre to each cell square
        dx = np.maximum(np.abs(gx - px) - half, 0.0)
        dy = np.maximum(np.abs(gy - py) - half, 0.0)
        hit |= dx * dx + dy * dy <= rho * rho
    return hit


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """A 2D grid of the factory floor: which cells the standing geometry covers.

    Cell ``(i, j)`` covers ``x`` in ``[x0 + i r, x0 + (i + 1) r)`` and ``y`` likewise, with
    ``(x0, y0) = origin`` and ``r = resolution``. A cell is occupied when the projection on the
    floor of a geom's bounding box touches it (conservative).

    Attributes:
        origin: World ``(x, y)`` of the corner of cell ``(0, 0)`` [m].
        resolution: Side of a cell [m].
        occupied: Boolean array, shape ``(nx, ny)``.
        owner: Which entity occupies each cell: 0 for none, ``k`` for ``entities[k - 1]``
            (the first one rasterised), shape ``(nx, ny)``.
        entities: Names of the scenario entities (or bodies) that occupy cells.
        z_band: The heights [m] taken into account.
    """

    origin: tuple[float, float]
    resolution: float
    occupied: np.ndarray
    owner: np.ndarray
    entities: tuple[str, ...]
    z_band: tuple[float, float] = BASE_Z_BAND

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self.occupied.shape[0]), int(self.occupied.shape[1]))

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(x_min, y_min, x_max, y_max)`` of the grid [m]."""
        x0, y0 = self.origin
        nx, ny = self.shape
        return (x0, y0, x0 + nx * self.resolution, y0 + ny * self.resolution)

    @classmethod
    def from_scene(
        cls,
        scene: Scene,
        data: mujoco.MjData,
        *,
        resolution: float = 0.05,
        exclude: Sequence[str] = (),
        inflate: float = 0.0,
        z_band: tuple[float, float] = BASE_Z_BAND,
        margin: float = GRID_MARGIN,
    ) -> OccupancyGrid:
        """The grid of ``scene`` with everything where ``data`` puts it.

        Args:
            scene: The scene.
            data: Where the robots and objects stand (its kinematics are recomputed on a copy).
            resolution: Cell side [m].
            exclude: Scenario entities (end-effectors, objects) left out: the robot that will
                move, objects it carries, robots that will have left.
            inflate: Grow the occupied cells by this distance [m].
            z_band: Heights [m] a geom must reach into to count (the band the robot occupies).
            margin: Free floor [m] around the geometry on every side.
        """
        if resolution <= 0:
            raise ValueError("resolution must be positive")
        model = scene.model
        probe = _kinematics_copy(model, data)
        excluded = set(exclude)
        entity = [geom_entity(model, g) for g in range(model.ngeom)]
        skip = np.array([e in excluded for e in entity], dtype=bool)
        shapes = list(_floor_shapes(model, probe, skip, z_band, 0.25 * resolution))

        # extent: the geometry, every mobile robot and workspace, plus the margin
        pts = [np.vstack(_shape_extent(shape)) for _, shape in shapes]
        for info in scene.end_effectors.values():
            if info.model in names.BASE_MODELS:
                pts.append(probe.body(info.root_body).xpos[None, :2])
        pts += [probe.site_xpos[s][None, :2] for s in range(model.nsite)]
        allpts = np.vstack(pts) if pts else np.zeros((1, 2))
        lo = np.floor((allpts.min(axis=0) - margin) / resolution) * resolution
        hi = np.ceil((allpts.max(axis=0) + margin) / resolution) * resolution
        nx, ny = (round(float(v)) for v in (hi - lo) / resolution)
        occupied = np.zeros((nx, ny), dtype=bool)
        owner = np.zeros((nx, ny), dtype=np.int32)
        entities: list[str] = []
        half = 0.5 * resolution
        for g, shape in shapes:
            low, high = _shape_extent(shape)
            i0, j0 = np.floor((low - half - lo) / resolution).astype(int)
            i1, j1 = np.ceil((high + half - lo) / resolution).astype(int)
            i0, j0 = max(i0, 0), max(j0, 0)
            i1, j1 = min(i1, nx), min(j1, ny)
            if i0 >= i1 or j0 >= j1:
                continue
            xs = lo[0] + (np.arange(i0, i1) + 0.5) * resolution
            ys = lo[1] + (np.arange(j0, j1) + 0.5) * resolution
            gx, gy = np.meshgrid(xs, ys, indexing="ij")
            hit = _rasterise(shape, gx, gy, half)
            if not hit.any():
                continue
            name = entity[g]
            if name not in entities:
                entities.append(name)
            k = entities.index(name) + 1
            own = owner[i0:i1, j0:j1]
            own[hit & (own == 0)] = k
            occupied[i0:i1, j0:j1] |= hit
        if inflate > 0:
            occupied, owner = _dilate(occupied, owner, inflate / resolution)
        return cls((float(lo[0]), float(lo[1])), float(resolution), occupied, owner,
                   tuple(entities), (float(z_band[0]), float(z_band[1])))  # fmt: skip

    def cells(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cell indices ``(i, j)`` of points ``xy`` (shape ``(m, 2)``) [m] and whether each
        lies inside the grid."""
        ij = np.floor((xy - np.asarray(self.origin)) / self.resolution).astype(int)
        i, j = ij[:, 0], ij[:, 1]
        nx, ny = self.shape
        inside = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
        return np.clip(i, 0, nx - 1), np.clip(j, 0, ny - 1), inside

    def free(self, xy: np.ndarray) -> bool:
        """Whether all points ``xy`` [m] lie in free cells inside the grid."""
        i, j, inside = self.cells(np.atleast_2d(xy))
        return bool(inside.all() and not self.occupied[i, j].any())

    def obstacles(self, xy: np.ndarray) -> list[str]:
        """The entities occupying the cells of points ``xy`` [m] (``"outside the grid"`` for
        points beyond it)."""
        i, j, inside = self.cells(np.atleast_2d(xy))
        found = sorted({self.entities[k - 1] for k in self.owner[i[inside], j[inside]] if k})
        if not inside.all():
            found.append("outside the grid")
        if not found and self.occupied[i[inside], j[inside]].any():
            found.append("occupied cells")
        return found


def _dilate(
    occupied: np.ndarray, owner: np.ndarray, radius: float
) -> tuple[np.ndarray, np.ndarray]:
    """Grow the occupied cells by a disk of ``radius`` cells (owners spread with them)."""
    r = math.ceil(radius)
    occ, own = occupied.copy(), owner.copy()
    nx, ny = occupied.shape
    for di in range(-r, r + 1):
        for dj in range(-r, r + 1):
            if (di == 0 and dj == 0) or di * di + dj * dj > radius * radius:
                continue
            src_i = slice(max(0, -di), min(nx, nx - di))
            dst_i = slice(max(0, di), min(nx, nx + di))
            src_j = slice(max(0, -dj), min(ny, ny - dj))
            dst_j = slice(max(0, dj), min(ny, ny + dj))
            moved = occupied[src_i, src_j]
            target_own = own[dst_i, dst_j]
            fresh = moved & (target_own == 0)
            target_own[fresh] = owner[src_i, src_j][fresh]
            occ[dst_i, dst_j] |= moved
    return occ, own


@dataclass(frozen=True, eq=False)
class Footprint:
    """A mobile robot's rectangle in the plane, in its base frame.

    Attributes:
        lo: ``(x, y)`` of the rectangle's lower corner [m].
        hi: ``(x, y)`` of its upper corner [m].
        points: Test points covering the rectangle (boundary included), spaced so that no cell
            of the grid fits between them, shape ``(m, 2)`` [m].
        height: Top of the robot's collision geometry above the floor [m].
    """

    lo: tuple[float, float]
    hi: tuple[float, float]
    points: np.ndarray
    height: float = 0.0

    @property
    def radius(self) -> float:
        """Largest distance of a point of the rectangle from the base origin [m]."""
        return float(np.max(np.linalg.norm(self.points, axis=1)))

    def at(self, x: float, y: float, yaw: float) -> np.ndarray:
        """The test points in the world with the base at ``(x, y, yaw)`` [m, rad]."""
        c, s = math.cos(yaw), math.sin(yaw)
        p = self.points
        return np.column_stack((x + c * p[:, 0] - s * p[:, 1], y + s * p[:, 0] + c * p[:, 1]))


def base_footprint(scene: Scene, data: mujoco.MjData, ee: str, *, spacing: float) -> Footprint:
    """The rectangle that holds the collision geoms of mobile robot ``ee`` (their bounding
    boxes) in its base frame, with test points every ``spacing`` [m] at most, and the robot's
    height."""
    model = scene.model
    info = scene.end_effectors[ee]
    probe = _kinematics_copy(model, data)
    root = _body_id(model, info.root_body)
    own = subtree_mask(model, root)[model.geom_bodyid]
    collides = (model.geom_contype | model.geom_conaffinity) != 0
    geoms = [
        g
        for g in np.flatnonzero(own & collides)
        if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_PLANE
    ]
    if not geoms:
        raise MotionError(ee, "the robot has no collision geometry")
    world = np.vstack([_geom_corners(model, probe, int(g)) for g in geoms])
    rot = probe.xmat[root].reshape(3, 3)
    local = (world - probe.xpos[root]) @ rot
    lo, hi = local[:, :2].min(axis=0), local[:, :2].max(axis=0)
    nx = max(1, math.ceil((hi[0] - lo[0]) / spacing))
    ny = max(1, math.ceil((hi[1] - lo[1]) / spacing))
    gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], nx + 1), np.linspace(lo[1], hi[1], ny + 1))
    points = np.column_stack((gx.ravel(), gy.ravel()))
    return Footprint(
        (float(lo[0]), float(lo[1])),
        (float(hi[0]), float(hi[1])),
        points,
        float(world[:, 2].max()),
    )


def _wrap(angle: float) -> float:
    """``angle`` [rad] brought into ``[-pi, pi)``."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def plan_base(
    scene: Scene,
    data: mujoco.MjData,
    ee: str,
    goal_xyyaw: Sequence[float] | np.ndarray,
    *,
    timeout: float = 1.0,
    seed: int = 0,
    resolution: float = 0.05,
    exclude: Sequence[str] = (),
    inflate: float = 0.0,
    z_band: tuple[float, float] | None = None,
    grid: OccupancyGrid | None = None,
) -> JointPath:
    """A collision-free path of mobile robot ``ee`` to ``goal_xyyaw`` = (x [m], y [m], yaw
    [rad]) over its joints ``E/base_x``, ``E/base_y``, ``E/base_yaw``.

    The robot's footprint (:func:`base_footprint`) is tested against an
    :class:`OccupancyGrid` of everything else; the straight motion is tried first, then OMPL's
    RRT-Connect in :class:`ompl.base.SE2StateSpace` bounded by the grid, OMPL's simplifier and
    a greedy shortcutting pass, every segment re-checked at half a cell of travel. Headings
    turn the short way on each segment; the yaw values of the path are unwrapped from the
    start's, so the last one equals the goal's up to a multiple of 2π.

    Args:
        scene: The scene.
        data: Where everything stands; the robot's start is its joint values there.
        ee: A mobile robot of the scene.
        goal_xyyaw: Goal pose of the base (the joint values).
        timeout: Time given to the OMPL planner [s].
        seed: Seed of OMPL's random numbers.
        resolution: Cell side of the grid [m] (when ``grid`` is not given).
        exclude: More entities to leave out of the grid (objects the robot carries, robots
            that will have moved away).
        inflate: Safety distance added around the obstacles [m].
        z_band: Heights [m] of the geometry that counts; by default from the floor to the
            robot's height plus :data:`BASE_HEADROOM`, so that an arm holding its gripper
            above the tray is no obstacle. Give a taller band for a robot carrying a tall load
            (``(0.0, 1.0)`` covers a tray at 0.75 m with a 0.25 m object).
        grid: A grid made before (the robot itself must be left out of it; ``resolution``,
            ``exclude``, ``inflate`` and ``z_band`` are then not used).

    Raises:
        MotionError: Not a mobile robot, start or goal overlapping obstacles (named) or
            outside the grid, or no path within ``timeout``.
    """
    started = time.perf_counter()
    if ee not in scene.end_effectors:
        raise MotionError(ee, "no such end-effector in the scene")
    model = scene.model
    joints = tuple(names.base_joints(ee))
    ids = [int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j)) for j in joints]
    if any(i < 0 for i in ids):
        raise MotionError(ee, f"not a mobile robot (no joints {', '.join(joints)})")
    adr = [int(model.jnt_qposadr[i]) for i in ids]
    if grid is None:
        spacing = resolution / math.sqrt(2)
        height = base_footprint(scene, data, ee, spacing=spacing).height
        grid = OccupancyGrid.from_scene(
            scene,
            data,
            resolution=resolution,
            exclude=(ee, *exclude),
            inflate=inflate,
            z_band=z_band if z_band is not None else (0.0, height + BASE_HEADROOM),
        )
    footprint = base_footprint(scene, data, ee, spacing=grid.resolution / math.sqrt(2))
    start = np.array([data.qpos[a] for a in adr], dtype=float)
    goal = np.array(goal_xyyaw, dtype=float)
    if goal.shape != (3,):
        raise MotionError(ee, f"the goal must be (x, y, yaw), not shape {goal.shape}")
    calls = [0]

    def pose_ok(x: float, y: float, yaw: float) -> bool:
        calls[0] += 1
        return grid.free(footprint.at(x, y, yaw))

    for what, q in (("start", start), ("goal", goal)):
        if not pose_ok(*q):
            raise MotionError(
                ee,
                f"the {what} pose ({q[0]:.2f} m, {q[1]:.2f} m, {math.degrees(q[2]):.0f}°) "
                "overlaps obstacles",
                grid.obstacles(footprint.at(*q)),
            )

    step_xy = 0.5 * grid.resolution
    step_yaw = step_xy / max(footprint.radius, 1e-3)

    def segment_ok(a: np.ndarray, b: np.ndarray) -> bool:
        dyaw = _wrap(float(b[2] - a[2]))
        n = max(
            1, math.ceil(max(float(np.hypot(*(b[:2] - a[:2]))) / step_xy, abs(dyaw) / step_yaw))
        )
        for k in _bisection_order(n):
            s = k / n
            if not pose_ok(a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]), a[2] + s * dyaw):
                return False
        return True

    def finish(points: Sequence[np.ndarray], how: str) -> JointPath:
        w = np.array(points, dtype=float)
        w[0] = start
        for k in range(1, len(w)):  # unwrap: each segment turns the short way
            w[k, 2] = w[k - 1, 2] + _wrap(float(w[k, 2] - w[k - 1, 2]))
        return JointPath(joints, w, how, time.perf_counter() - started, calls[0])

    if segment_ok(start, goal):
        return finish([start, goal], "direct")

    space = ob.SE2StateSpace()
    bounds = ob.RealVectorBounds(2)
    x_min, y_min, x_max, y_max = grid.bounds
    bounds.setLow(0, x_min)
    bounds.setHigh(0, x_max)
    bounds.setLow(1, y_min)
    bounds.setHigh(1, y_max)
    space.setBounds(bounds)
    fraction = step_xy / space.getMaximumExtent()

    def valid(state: ob.State) -> bool:
        return pose_ok(state.getX(), state.getY(), state.getYaw())

    for attempt in range(_RETRIES + 1):
        with _ompl_quiet():
            _seed_ompl(seed + attempt)
            s, g = space.allocState(), space.allocState()
            s.setXY(float(start[0]), float(start[1]))
            s.setYaw(_wrap(float(start[2])))
            g.setXY(float(goal[0]), float(goal[1]))
            g.setYaw(_wrap(float(goal[2])))
            path = _solve(
                space,
                valid,
                s,
                g,
                planner="rrtconnect",
                timeout=timeout,
                resolution=fraction / 4**attempt,
                simplify="full",
            )
        if path is None:
            raise MotionError(ee, f"no path found within {timeout:g} s ({calls[0]} checks)")
        points = []
        for k in range(path.getStateCount()):
            st = path.getState(k)
            points.append(np.array([st.getX(), st.getY(), st.getYaw()]))
        points[0], points[-1] = start, goal
        kept = _shortcut(points, segment_ok)
        if kept is not None:
            return finish(kept, "rrtconnect")
    raise MotionError(
        ee, f"every path found crossed obstacles between OMPL's checks ({_RETRIES + 1} attempts)"
    )


# --------------------------------------------------------------------------------------------
# time parameterisation


def default_limits(joints: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """Speed and acceleration limits of joints by their names: arm joints ``*/jointN`` get
    :data:`ARM_VMAX` / :data:`ARM_AMAX`, mobile base joints :data:`BASE_VMAX` /
    :data:`BASE_AMAX`; other joints (a conveyor's pallet, fingers) 0.5 m/s and 0.5 m/s²."""
    v, a = [], []
    base = {"base_x": 0, "base_y": 1, "base_yaw": 2}
    for name in joints:
        last = name.rsplit(names.SEP, 1)[-1]
        if last in base:
            v.append(BASE_VMAX[base[last]])
            a.append(BASE_AMAX[base[last]])
        elif last.startswith("joint") and last[5:].isdigit() and 1 <= int(last[5:]) <= 7:
            v.append(ARM_VMAX[int(last[5:]) - 1])
            a.append(ARM_AMAX[int(last[5:]) - 1])
        else:
            v.append(0.5)
            a.append(0.5)
    return np.array(v), np.array(a)


def _planar_groups(joints: Sequence[str]) -> list[list[int]]:
    """Index pairs of ``E/base_x`` and ``E/base_y`` of the same robot."""
    index = {j: i for i, j in enumerate(joints)}
    groups = []
    for j, i in index.items():
        if j.endswith(f"{names.SEP}base_x") or j == "base_x":
            other = j[: -len("base_x")] + "base_y"
            if other in index:
                groups.append([i, index[other]])
    return groups


def time_parameterize(
    path: JointPath,
    vmax: np.ndarray | Sequence[float] | float | None = None,
    amax: np.ndarray | Sequence[float] | float | None = None,
    *,
    groups: Sequence[Sequence[int]] | None = None,
) -> Trajectory:
    """Time the path: on each segment all joints follow one trapezoidal speed profile (a
    triangular one when the segment is too short to reach the cruise speed), stopping at every
    waypoint.

    The profile's cruise speed and acceleration along the segment are the largest that keep
    every joint within its limits, so the joint with the least margin (the slowest) sets the
    segment's duration. Joints in one group (by default the ``base_x``, ``base_y`` pair of a
    mobile robot) are limited together: the Euclidean norm of their velocity and of their
    acceleration stays within the first member's limits, which bounds a robot's speed in the
    plane rather than along each axis.

    Args:
        path: The path.
        vmax: Speed limits [rad/s or m/s], one per joint or one for all;
            :func:`default_limits` when ``None``.
        amax: Acceleration limits [rad/s² or m/s²], likewise.
        groups: Joint index groups limited together; ``None`` for the planar base pairs.

    Returns:
        The trajectory, with a knot at every waypoint.
    """
    n = len(path.joints)
    dv, da = default_limits(path.joints)
    v = dv if vmax is None else np.broadcast_to(np.asarray(vmax, dtype=float), (n,)).copy()
    a = da if amax is None else np.broadcast_to(np.asarray(amax, dtype=float), (n,)).copy()
    if np.any(v <= 0) or np.any(a <= 0):
        raise ValueError("speed and acceleration limits must be positive")
    grouped = [list(g) for g in (_planar_groups(path.joints) if groups is None else groups)]
    in_group = {i for g in grouped for i in g}
    units = [[i] for i in range(n) if i not in in_group] + grouped

    w = path.waypoints
    times = [0.0]
    profile = []
    for q0, q1 in itertools.pairwise(w):
        d = q1 - q0
        speed = math.inf  # of the path parameter s [1/s]
        accel = math.inf  # [1/s²]
        for unit in units:
            dist = float(np.linalg.norm(d[unit]))
            if dist > 1e-12:
                speed = min(speed, float(v[unit[0]]) / dist)
                accel = min(accel, float(a[unit[0]]) / dist)
        if math.isinf(speed):  # a repeated waypoint
            times.append(times[-1])
            profile.append((0.0, 0.0))
            continue
        if speed * speed / accel >= 1.0:  # triangular: never reaches the cruise speed
            ramp = math.sqrt(1.0 / accel)
            duration = 2.0 * ramp
        else:
            ramp = speed / accel
            duration = 1.0 / speed + ramp
        times.append(times[-1] + duration)
        profile.append((ramp, accel))
    t = np.array(times)
    prof = np.array(profile, dtype=float).reshape(-1, 2)
    return Trajectory(path.joints, t, np.array(w), float(t[-1]), prof)


# --------------------------------------------------------------------------------------------
# benchmark


@dataclass(frozen=True)
class MotionBench:
    """Planning figures of one arm of one scene (wall-clock, one core).

    Attributes:
        scene: Scene name.
        ee: The arm.
        queries: Queries tried (:func:`arm_queries`); ``solved`` of them found a path,
            ``direct`` by the straight segment.
        median_ms, p90_ms, max_ms: :func:`plan_arm` time of the solved queries [ms].
        blocked: Queries among them whose straight segment collides, so that RRT-Connect
            plans; ``blocked_solved`` of them found a path.
        blocked_median_ms, blocked_p90_ms: Planning time of the solved blocked queries [ms].
        waypoints: Mean number of waypoints of the paths found.
        checks: Mean configurations checked per solved query.
        bare_us: One ``mj_kinematics`` + ``mj_collision`` on the filtered copy [µs] (median).
        check_us: One :meth:`ArmValidity.is_valid` from Python [µs] (median).
        ompl_us: One check through OMPL (``SpaceInformation.isValid`` calling back into
            Python) [µs] (median).
        per_check_us: Planning time of the blocked queries divided by their checks [µs]: the
            check with the planner's, the simplifier's and the segment test's own work.
    """

    scene: str
    ee: str
    queries: int
    solved: int
    direct: int
    median_ms: float
    p90_ms: float
    max_ms: float
    blocked: int
    blocked_solved: int
    blocked_median_ms: float
    blocked_p90_ms: float
    waypoints: float
    checks: float
    bare_us: float
    check_us: float
    ompl_us: float
    per_check_us: float


def bundled_scenes() -> dict[str, Scene]:
    """Every bundled scenario's scene, by name."""
    from mhandling.io.resources import bundled_scenarios
    from mhandling.io.scenario import load_scenario
    from mhandling.sim.scene.builder import build_scene

    return {n: build_scene(load_scenario(p)) for n, p in bundled_scenarios().items()}


def arm_queries(
    scene: Scene,
    ee: str,
    validity: ArmValidity,
    *,
    count: int,
    blocked: int = 0,
    seed: int = 0,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """(start, goal) pairs for arm ``ee``: the home pose to each inverse-kinematics solution
    at the centres of the workspaces it reaches (:func:`~mhandling.sim.kinematics.reachability.
    check_workspaces`) and back, pairs of those solutions, then random collision-free
    configurations, ``count`` in all; then ``blocked`` pairs of random collision-free
    configurations whose straight segment collides."""
    from mhandling.sim.kinematics.reachability import check_workspaces

    home = validity.q0
    solutions = []
    for check in check_workspaces(scene):
        if check.ee == ee and check.ok and check.q is not None:
            q = np.asarray(check.q)[validity._index]
            if validity.in_limits(q) and validity.is_valid(q):
                solutions.append(np.array(q, dtype=float))
    pairs: list[tuple[np.ndarray, np.ndarray]] = []
    for q in solutions:
        pairs += [(home, q), (q, home)]
    pairs += [(a, b) for i, a in enumerate(solutions) for b in solutions[i + 1 :]]
    pairs = pairs[:count]
    rng = np.random.default_rng(seed)
    wanted = count + blocked
    tries = 0
    while len(pairs) < wanted and tries < 50 * wanted:
        tries += 1
        a, b = validity.random_valid(rng), validity.random_valid(rng)
        if a is None or b is None:
            break
        if len(pairs) < count or not validity.segment_valid(a, b, QUICK_STEP):
            pairs.append((a, b))
    return pairs


def _median_us(call: Callable[[], object], n: int) -> float:
    times = np.empty(n)
    clock = time.perf_counter_ns
    for i in range(n):
        t0 = clock()
        call()
        times[i] = clock() - t0
    return float(np.median(times)) / 1e3


def check_costs(
    validity: ArmValidity, *, n: int = 2000, seed: int = 0
) -> tuple[float, float, float]:
    """Median cost [µs] of one check: bare MuJoCo on the filtered copy, :meth:`is_valid`, and
    through OMPL's ``SpaceInformation.isValid``; random configurations within the limits."""
    rng = np.random.default_rng(seed)
    qs = [rng.uniform(validity.lower, validity.upper) for _ in range(n)]
    model, data, index = validity.model, validity.data, validity._index
    it = iter(qs * 3)

    def bare() -> None:
        data.qpos[index] = next(it)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)

    bare_us = _median_us(bare, n)
    check_us = _median_us(lambda: validity.is_valid(next(it)), n)
    space = _real_vector_space(validity.lower, validity.upper)
    nj = len(validity.joints)
    with _ompl_quiet():
        # (SimpleSetup.setup() without start and goal crashes: a bare SpaceInformation)
        si = ob.SpaceInformation(space)
        si.setStateValidityChecker(lambda st: validity.is_valid([st[i] for i in range(nj)]))
        si.setup()
        states = []
        for q in qs:
            st = space.allocState()
            for i in range(nj):
                st[i] = float(q[i])
            states.append(st)
        sit = iter(states)
        ompl_us = _median_us(lambda: si.isValid(next(sit)), n)
    return bare_us, check_us, ompl_us


def _stats(times: Sequence[float]) -> tuple[float, float, float]:
    if not times:
        return math.nan, math.nan, math.nan
    t = np.asarray(times)
    return float(np.median(t)), float(np.percentile(t, 90)), float(t.max())


def bench_motion(
    scenes: Mapping[str, Scene] | None = None,
    *,
    queries: int = 20,
    blocked: int = 10,
    seed: int = 0,
    timeout: float = 1.0,
    checks: int = 2000,
    console: Console | None = None,
) -> list[MotionBench]:
    """RRT-Connect planning times and validity-check costs for every arm of the scenes.

    Objects are not obstacles in these queries (they are where arms go to grasp them). The
    figures are printed as two rich tables (:func:`motion_table`, :func:`check_cost_table`);
    the target (reported, not enforced) is a median under :data:`TARGET_PLAN_MS`.

    Args:
        scenes: Scene name -> scene; every bundled scenario when ``None``.
        queries: Workspace and random queries per arm (:func:`arm_queries`).
        blocked: More random queries per arm whose straight segment collides.
        seed: Seed of the random configurations and of the planner.
        timeout: Planner budget per query [s].
        checks: Configurations timed for the check costs.
        console: Where the tables go; standard output when ``None``.
    """
    scenes = bundled_scenes() if scenes is None else scenes
    rows = []
    for name, scene in scenes.items():
        data = scene.data_at_home()
        for ee, info in scene.end_effectors.items():
            if info.model not in names.ARM_MODELS:
                continue
            validity = ArmValidity(scene, data, ee, ignore_objects=tuple(scene.objects))
            pairs = arm_queries(scene, ee, validity, count=queries, blocked=blocked, seed=seed)
            times, hard_times = [], []
            n_hard, direct, hard_time, hard_checks = 0, 0, 0.0, 0
            wps, nchecks = [], []
            for k, (a, b) in enumerate(pairs):
                is_hard = not validity.segment_valid(a, b)
                n_hard += is_hard
                try:
                    path = plan_arm(
                        scene, data, ee, b, q_start=a, timeout=timeout, seed=seed + k,
                        validity=validity,
                    )  # fmt: skip
                except MotionError:
                    continue
                times.append(path.planning_time * 1e3)
                wps.append(len(path.waypoints))
                nchecks.append(path.validity_checks)
                direct += path.planner == "direct"
                if is_hard:
                    hard_times.append(path.planning_time * 1e3)
                    hard_time += path.planning_time
                    hard_checks += path.validity_checks
            bare_us, check_us, ompl_us = check_costs(validity, n=checks, seed=seed)
            median, p90, worst = _stats(times)
            hard_median, hard_p90, _ = _stats(hard_times)
            rows.append(
                MotionBench(
                    name,
                    ee,
                    len(pairs),
                    len(times),
                    direct,
                    median,
                    p90,
                    worst,
                    n_hard,
                    len(hard_times),
                    hard_median,
                    hard_p90,
                    float(np.mean(wps)) if wps else math.nan,
                    float(np.mean(nchecks)) if nchecks else math.nan,
                    bare_us,
                    check_us,
                    ompl_us,
                    hard_time * 1e6 / hard_checks if hard_checks else math.nan,
                )
            )
    console = console if console is not None else Console()
    console.print(motion_table(rows))
    console.print(check_cost_table(rows))
    return rows


def _table(title: str, caption: str) -> Table:
    table = Table(
        title=title, box=box.SIMPLE_HEAD, pad_edge=False, collapse_padding=True, caption=caption
    )
    table.add_column("scene", overflow="fold", max_width=14)
    table.add_column("arm", overflow="fold", max_width=9)
    return table


def motion_table(rows: Sequence[MotionBench]) -> Table:
    """Planning figures of :func:`bench_motion` as a rich table (fits 80 columns); medians
    above :data:`TARGET_PLAN_MS` in red."""
    table = _table(
        "arm motion planning (plan_arm, RRT-Connect)",
        "times per solved query; blocked: solved/queries whose straight segment collides "
        f"(RRT-Connect plans); target: median < {TARGET_PLAN_MS:.0f} ms",
    )
    for title in (
        "solved",
        "median\n\\[ms]",
        "p90\n\\[ms]",
        "blocked",
        "median\n\\[ms]",
        "p90\n\\[ms]",
        "max\n\\[ms]",
    ):
        table.add_column(title, justify="right", no_wrap=True)

    def ms(x: float, target: bool = False) -> str:
        text = f"{x:.1f}" if x < 100 else f"{x:.0f}"
        return f"[red]{text}[/red]" if target and x > TARGET_PLAN_MS else text

    for r in rows:
        table.add_row(
            r.scene,
            r.ee,
            f"{r.solved}/{r.queries}",
            ms(r.median_ms, True),
            ms(r.p90_ms),
            f"{r.blocked_solved}/{r.blocked}",
            ms(r.blocked_median_ms, True),
            ms(r.blocked_p90_ms),
            ms(r.max_ms),
        )
    return table


def check_cost_table(rows: Sequence[MotionBench]) -> Table:
    """Validity-check figures of :func:`bench_motion` as a rich table (fits 80 columns)."""
    table = _table(
        "arm validity checks (medians, random configurations)",
        "bare: mj_kinematics + mj_collision on the filtered copy; is_valid: from Python; "
        "OMPL: through SpaceInformation.isValid; in plan: time of the blocked queries per "
        "configuration checked; checks: per query; direct: queries solved by the straight "
        "segment",
    )
    for title in (
        "bare\n\\[µs]",
        "is_valid\n\\[µs]",
        "OMPL\n\\[µs]",
        "in plan\n\\[µs]",
        "checks",
        "direct",
        "way-\npoints",
    ):
        table.add_column(title, justify="right", no_wrap=True)
    for r in rows:
        table.add_row(
            r.scene,
            r.ee,
            f"{r.bare_us:.1f}",
            f"{r.check_us:.1f}",
            f"{r.ompl_us:.1f}",
            f"{r.per_check_us:.1f}",
            f"{r.checks:.0f}",
            str(r.direct),
            f"{r.waypoints:.1f}",
        )
    return table


def _kinematics_copy(model: mujoco.MjModel, data: mujoco.MjData) -> mujoco.MjData:
    """A fresh ``MjData`` with the configuration (and mocap poses) of ``data``, kinematics done."""
    copy = mujoco.MjData(model)
    copy.qpos[:] = data.qpos
    if model.nmocap:
        copy.mocap_pos[:] = data.mocap_pos
        copy.mocap_quat[:] = data.mocap_quat
    mujoco.mj_kinematics(model, copy)
    return copy
