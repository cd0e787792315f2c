"""The collision check of one arm of a scene (:class:`ArmValidity`) and the models it runs on.

:func:`collision_model` (a scene's model without its visual geoms, cached per scene) and
:class:`ArmValidity`: one configuration (:meth:`~ArmValidity.is_valid`) or a whole straight
segment by conservative advancement (:meth:`~ArmValidity.segment_valid`), on a bitmask-filtered
copy of the model (:func:`mhandling.sim.collision.focus_model`), whose gripper may touch what
it takes (:func:`mhandling.sim.collision.handling_geoms`). See docs/conversion.md.
"""

from __future__ import annotations

import copy
import math
import weakref
from collections import deque
from collections.abc import Sequence

import mujoco
import numpy as np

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
from mhandling.sim.motion.errors import MotionError
from mhandling.sim.motion.sampling import bisection_order
from mhandling.sim.scene import names
from mhandling.sim.scene.builder import Scene

#: distance [m] up to which arm clearances are measured for the segment test
SEGMENT_MARGIN = 0.05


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


def body_id(model: mujoco.MjModel, name: str) -> int:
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
    """Collision check of one arm of a scene at joint angles ``q`` (see docs/conversion.md).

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
        own = kinematics_copy(model, data)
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
            return all(self.is_valid(a + (k / n) * (b - a)) for k in bisection_order(n))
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


def kinematics_copy(model: mujoco.MjModel, data: mujoco.MjData) -> mujoco.MjData:
    """A fresh ``MjData`` with the configuration (and mocap poses) of ``data``, kinematics done."""
    copy = mujoco.MjData(model)
    copy.qpos[:] = data.qpos
    if model.nmocap:
        copy.mocap_pos[:] = data.mocap_pos
        copy.mocap_quat[:] = data.mocap_quat
    mujoco.mj_kinematics(model, copy)
    return copy
