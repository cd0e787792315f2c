"""The physics world of the executor: MuJoCo dynamics instead of set joint positions.

:class:`PhysicsWorld` advances one ``MjData`` with ``mj_step`` on its own copy of the scene's
model: position actuators with velocity and inertial feedforward, welds for grasps.
:class:`TrackingError` holds its largest tracking errors; :class:`GraspError` is a grasp out
of reach. The module constants are its tolerances. Times in seconds, lengths in metres,
angles in radians. See docs/execution.md#physics-mode.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from mhandling.options import TIME_TOL
from mhandling.sim.collision import set_collision_fields
from mhandling.sim.grasp.poses import Pose
from mhandling.sim.motion.errors import MotionError
from mhandling.sim.scene import names
from mhandling.sim.scene.builder import GRIPPER_OPEN, Scene
from mhandling.sim.worlds.kinematic import Holder, KinematicWorld

#: a joint at rest (no trajectory) closer than this to its set point [m or rad], and slower
#: than :data:`HOLD_SNAP_SPEED` [m/s or rad/s], is set onto it
HOLD_SNAP = 1e-4
HOLD_SNAP_SPEED = 1e-3
#: gap left between a closed finger and the grasped object [m]: the weld holds the object, the
#: fingers only show the grasp, and an arm that has let go can leave without touching it
GRIP_CLEARANCE = 0.003
#: farthest an object's grasp centre may be from the tool centre point to be grasped [m]
GRASP_REACH = 0.03
#: farthest a released object is moved onto the pose its new state requires [m]
RELEASE_SNAP = 0.01
#: height above the required pose at which a released object is let go [m]
RELEASE_LIFT = 0.001
#: rolling friction of tray and pallet surfaces [m] (set in their models)
ROLLING_FRICTION = 0.01
#: an object at rest moves slower than this [m/s]
REST_SPEED = 0.005
#: and turns slower than this [rad/s]
REST_SPIN = 0.05
#: for at least this long [s]
REST_TIME = 0.2
#: longest settling at the end of a run [s]
SETTLE_TIME = 3.0


class GraspError(MotionError):
    """An object cannot be grasped where it is (too far from the gripper): a motion failure of
    the arm, handled as the executor handles those."""

    def __init__(self, ee: str, obj: str, distance: float) -> None:
        self.obj = obj
        self.distance = distance
        super().__init__(
            ee,
            f"cannot grasp {obj}: its grasp centre is {distance * 1000:.0f} mm from the "
            f"gripper (at most {GRASP_REACH * 1000:.0f} mm)",
        )


@dataclass(frozen=True)
class TrackingError:
    """The largest tracking errors seen, at the end of control steps.

    Attributes:
        arm: Arm joints [rad].
        base: Mobile base position in the plane [m].
        yaw: Mobile base heading [rad].
        other: Other tracked joints (a conveyor's pallet) [m].
    """

    arm: float = 0.0
    base: float = 0.0
    yaw: float = 0.0
    other: float = 0.0


@dataclass
class _Drive:
    """A position actuator on one joint."""

    actuator: int
    qadr: int
    dof: int
    ratio: float  #: kv / kp [s]
    kind: str  #: "arm", "base", "yaw", "finger" or "other"


def _kind(joint: str) -> str:
    last = joint.rsplit(names.SEP, 1)[-1]
    if last in ("base_x", "base_y"):
        return "base"
    if last == "base_yaw":
        return "yaw"
    if last.startswith("joint") and last[5:].isdigit():
        return "arm"
    if last.endswith("finger_joint"):
        return "finger"
    return "other"


class PhysicsWorld(KinematicWorld):
    """One scene advanced by MuJoCo's dynamics (docs/execution.md#physics-mode). It reads the
    state as the kinematic world does (``object_pose``, ``holder_of``, ``joint_positions``)
    and changes it its own way. The executor drives it through the calls of
    :class:`~mhandling.sim.worlds.protocol.World`, as it drives its kinematic world.

    Args:
        scene: The scene. Its model's ``eq_data`` of the grasp welds is written on grasps.
        data: The state to start from; by default ``scene.data_at_home()``.
    """

    #: the world's name in reports
    mode = "physics"
    #: contacts deeper than this [m] are collisions for the executor's check: in dynamics a
    #: contact pushes back instead of going deep, so any real one counts (the planners' own
    #: threshold; resting objects float above their surfaces' 1 mm margin)
    penetration = 1e-4

    def __init__(self, scene: Scene, data: mujoco.MjData | None = None) -> None:
        self.scene = scene
        #: a copy of the scene's model: grasps write its welds' ``eq_data`` and approaches its
        #: contact bitmasks, the scene's model stays as it was for planning
        self.model = copy.copy(scene.model)
        self.data = scene.data_at_home() if data is None else data
        model = self.model
        # contact bits: bit 0 and one bit per arm on every colliding geom (all of them collided
        # with all before: the scenes use contype = conaffinity = 1 only)
        arms = [e for e, info in scene.end_effectors.items() if info.active]
        self._arm_bit = {e: 1 << (k + 1) for k, e in enumerate(arms)}
        self._all_bits = (1 << (len(arms) + 1)) - 1
        self._colliding = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
        set_collision_fields(
            model, self._colliding, contype=self._all_bits, conaffinity=self._all_bits
        )
        self._gripper_geoms = {e: self._geoms_under(names.gripper_prefix(e)) for e in arms}
        self._object_geoms = {
            o: self._geoms_of_body(model.body(info.body).id) for o, info in scene.objects.items()
        }
        self._untouched: dict[str, str] = {}  #: object -> arm whose gripper passes through it
        self._deepest: dict[tuple[int, int], float] = {}  #: contacts of the last step
        self._drives: dict[int, _Drive] = {}
        for a in range(model.nu):
            if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:
                continue
            j = int(model.actuator_trnid[a, 0])
            kp = float(model.actuator_gainprm[a, 0])
            kv = -float(model.actuator_biasprm[a, 2])
            qadr = int(model.jnt_qposadr[j])
            self._drives[qadr] = _Drive(
                a,
                qadr,
                int(model.jnt_dofadr[j]),
                kv / kp if kp > 0 else 0.0,
                _kind(model.joint(j).name),
            )
        self._target: dict[int, float] = {}  #: qadr -> position target of the running step
        self._prev: dict[int, float] = {}  #: qadr -> position target at the previous step
        self._vel: dict[int, float] = {}  #: qadr -> commanded velocity
        self._prev_vel: dict[int, float] = {}
        self._tracked: set[int] = set()  #: joints with a target set since the last step
        self._err = {"arm": 0.0, "base": 0.0, "yaw": 0.0, "other": 0.0}
        #: per object, the end-effector it is attached to (the executor's view; for an arm its
        #: weld holds it, a passive holder only carries it by contact)
        self.holders: dict[str, Holder] = {}
        self._welded: dict[str, str] = {}  #: object -> arm whose weld holds it
        self.release_jumps: list[tuple[str, float]] = []  #: (object, distance [m]) per release
        self.time = 0.0  #: simulated time since the start [s]
        self.settling = 0.0  #: simulated time spent in :meth:`settle` [s]
        for qadr, drive in self._drives.items():
            self._target[qadr] = float(self.data.ctrl[drive.actuator])
        entries = {o.name: o for o in scene.scenario.objects}
        mujoco.mj_forward(model, self.data)
        for obj in scene.objects:
            ee = entries[obj].initial.ee
            self.attach(obj, ee, self.object_pose(obj))

    # ---------------------------------------------------------------- control

    def set_joint_targets(
        self,
        qadr: Sequence[int],
        q: Sequence[float] | np.ndarray,
        qdot: Sequence[float] | np.ndarray | None = None,
    ) -> None:
        """Targets for the end of the next control step: positions ``q`` [rad or m] and
        velocities ``qdot`` of the joints at qpos addresses ``qadr``.

        Each joint's position actuator gets ``ctrl = q + (kv / kp) q̇`` (a PD law on the
        position and velocity errors), and ``qfrc_applied`` the inertial feedforward
        ``M(q) q̈``, ``q̈`` taken from the change of the commanded velocity. Joints without a
        target keep their last one.

        Raises:
            KeyError: A joint without a position actuator.
        """
        vel = np.zeros(len(qadr)) if qdot is None else np.asarray(qdot, dtype=float)
        for i, value, v in zip(qadr, np.asarray(q, dtype=float), vel, strict=True):
            if i not in self._drives:
                raise KeyError(f"no position actuator drives the joint at qpos address {i}")
            self._target[i] = float(value)
            self._vel[i] = float(v)
            self._tracked.add(i)

    def set_joints(self, qadr: tuple[int, ...], q: np.ndarray, qdot: np.ndarray) -> None:
        """The executor's name of :meth:`set_joint_targets`."""
        self.set_joint_targets(qadr, q, qdot)

    def forward(self) -> None:
        """Compute positions and contacts of the current state (no time passes)."""
        mujoco.mj_forward(self.model, self.data)

    def step(self, dt: float) -> None:
        """Advance ``dt`` [s] (a whole number of model timesteps, at least one), then compute
        positions and contacts (``mj_forward``).

        Within the step the targets follow a constant acceleration from the previous
        commanded velocity to the new one (corrected to end at the new position); the
        inertial feedforward adds the Coriolis and centrifugal forces (``qfrc_bias`` less
        gravity, which the models compensate) and the joints' own damping at the step's mean
        commanded velocity. Afterwards a joint at rest (no trajectory) within
        :data:`HOLD_SNAP` of its set point, and slower than :data:`HOLD_SNAP_SPEED`, is set
        onto it. The contacts of every substep are kept for :meth:`step_contacts`."""
        model, data = self.model, self.data
        n = max(1, round(dt / model.opt.timestep))
        h = n * model.opt.timestep
        self._deepest = {}
        starts = {i: self._prev.get(i, float(data.qpos[i])) for i in self._tracked}
        # within the step, constant acceleration from the previous commanded velocity to the
        # new one, corrected linearly to end at the new position
        v0 = {i: self._prev_vel.get(i, 0.0) for i in self._tracked}
        a = {i: (self._vel[i] - v0[i]) / h for i in self._tracked}
        miss = {
            i: self._target[i] - (starts[i] + v0[i] * h + 0.5 * a[i] * h * h) for i in self._tracked
        }
        data.qfrc_applied[:] = 0.0
        acc = np.zeros(model.nv)
        for i in self._tracked:
            acc[self._drives[i].dof] = a[i]
        ff = np.zeros(model.nv)
        if self._tracked:
            mujoco.mj_mulM(model, data, ff, acc)
            ff += data.qfrc_bias - data.qfrc_gravcomp  # Coriolis and centrifugal forces
            for i in self._tracked:
                d = self._drives[i]
                # the joint's own damping at the step's mean commanded velocity
                damping = float(model.dof_damping[d.dof]) * (v0[i] + 0.5 * a[i] * h)
                data.qfrc_applied[d.dof] = ff[d.dof] + damping
        for k in range(1, n + 1):
            s = k / n
            tau = s * h
            for i, drive in self._drives.items():
                if i in self._tracked:
                    q = starts[i] + v0[i] * tau + 0.5 * a[i] * tau * tau + s * miss[i]
                    data.ctrl[drive.actuator] = q + drive.ratio * (v0[i] + a[i] * tau)
                else:
                    data.ctrl[drive.actuator] = self._target[i]
            mujoco.mj_step(model, data)
            self._collect_contacts()
        for i, drive in self._drives.items():  # joints at rest: onto their set points
            if i in self._tracked or drive.kind == "finger":
                continue
            if (
                abs(float(data.qpos[i]) - self._target[i]) < HOLD_SNAP
                and abs(float(data.qvel[drive.dof])) < HOLD_SNAP_SPEED
            ):
                data.qpos[i] = self._target[i]
                data.qvel[drive.dof] = 0.0
        mujoco.mj_forward(model, data)
        self._collect_contacts()
        self.time += h
        for i in self._tracked:
            d = self._drives[i]
            err = abs(float(data.qpos[i]) - self._target[i])
            self._err[d.kind] = max(self._err[d.kind], err)
        # joints of finished trajectories keep their last target at rest
        for i in self._drives:
            if i in self._tracked:
                self._prev[i] = self._target[i]
                self._prev_vel[i] = self._vel[i]
            else:
                self._prev.pop(i, None)
                self._prev_vel.pop(i, None)
                self._vel[i] = 0.0
        data.qfrc_applied[:] = 0.0
        self._tracked = set()

    def step_contacts(self) -> list[tuple[int, int, float]]:
        """The geom pairs that touched deeper than :attr:`penetration` in any substep of the
        last :meth:`step` (contacts are computed at the start of every ``mj_step``, and once
        more at its end), each with its deepest ``dist`` [m] (negative): ``(geom1, geom2,
        dist)``. A graze between two control steps is not missed."""
        return [(a, b, dist) for (a, b), dist in self._deepest.items()]

    def _collect_contacts(self) -> None:
        con, n = self.data.contact, self.data.ncon
        for i in np.flatnonzero(con.dist[:n] < -self.penetration):
            a, b = int(con.geom[i, 0]), int(con.geom[i, 1])
            key = (min(a, b), max(a, b))
            self._deepest[key] = min(self._deepest.get(key, 0.0), float(con.dist[i]))

    @property
    def tracking_error(self) -> TrackingError:
        """The largest tracking errors so far: the largest distance of a tracked joint from its
        target at the end of a control step, per kind of joint."""
        return TrackingError(**self._err)

    # ---------------------------------------------------------------- objects

    def attach(self, obj: str, ee: str, pose: Pose) -> None:
        """``obj`` is now held by ``ee``: an arm grasps it where it is (:meth:`grasp`), a
        passive holder gets it put down at ``pose`` (:meth:`release`)."""
        if self.scene.end_effectors[ee].active:
            self.grasp(obj, ee)
        elif obj in self._welded:
            self.release(obj, ee, pose)
        site = self.model.site(self.scene.end_effectors[ee].hold_site).id
        p, r = self.data.site_xpos[site], self.data.site_xmat[site].reshape(3, 3)
        now = self.object_pose(obj)
        self.holders[obj] = Holder(ee, site, r.T @ (now.pos - p), r.T @ now.matrix)

    def check_grasp(self, obj: str, ee: str, point: np.ndarray | None = None) -> None:
        """Whether arm ``ee`` can grasp ``obj`` where both are now (asked before
        :meth:`grasp`).

        Args:
            obj: The object.
            ee: The arm.
            point: Where the grasp puts the tool centre point, in the object's frame [m]
                (default: the object's grasp centre site).

        Raises:
            GraspError: That point is farther than :data:`GRASP_REACH` from the gripper's
                tool centre point.
        """
        tcp = self.data.site(names.tcp_site(ee)).xpos
        if point is None:
            centre = self.data.site(f"{obj}{names.SEP}grasp_centre").xpos
        else:
            centre = self.object_pose(obj).apply(point)
        gap = float(np.linalg.norm(centre - tcp))
        if gap > GRASP_REACH:
            raise GraspError(ee, obj, gap)

    def grasp(self, obj: str, ee: str) -> None:
        """Arm ``ee`` grasps ``obj`` where it is now; a previous arm holder lets go.

        The object's weld equality to the arm's ``gripper_base`` (one per object and active
        end-effector, see :mod:`mhandling.sim.scene.builder`) gets the relative pose that the
        two bodies have now, so the object does not jump, and is switched on. The gripper
        closes to :data:`GRIP_CLEARANCE` short of the object (the nearer pad, measured with
        ``mj_geomDistance``): the weld holds, and an arm that has let go leaves without
        touching the object before its fingers are open again.

        Raises:
            KeyError: ``ee`` has no weld for ``obj`` (not an arm, or the object type is not
                among its grasps).
        """
        model, data = self.model, self.data
        weld = model.equality(self.scene.objects[obj].welds[ee]).id
        previous = self._welded.get(obj)
        if previous is not None and previous != ee:
            self._let_go(obj, previous)
        b1, b2 = int(model.eq_obj1id[weld]), int(model.eq_obj2id[weld])
        rot1 = data.xmat[b1].reshape(3, 3)
        anchor = data.xpos[b2] + data.xmat[b2].reshape(3, 3) @ model.eq_data[weld, 0:3]
        model.eq_data[weld, 3:6] = rot1.T @ (anchor - data.xpos[b1])
        inv = np.zeros(4)
        mujoco.mju_negQuat(inv, data.xquat[b1])
        mujoco.mju_mulQuat(model.eq_data[weld, 6:10], inv, data.xquat[b2])
        data.eq_active[weld] = 1
        self._welded[obj] = ee
        if self._untouched.get(obj) != ee:
            self.approach(obj, ee)  # held: its gripper does not touch it either
        self._set_gripper_target(ee, self._grip(obj, ee))

    def approach(self, obj: str, ee: str) -> None:
        """Arm ``ee`` starts its move to grasp ``obj``: until it lets go of it again, its
        gripper passes through ``obj``; its links still collide with it.

        One contact bit per arm: every colliding geom has all bits, the object loses the
        arm's bit, the arm's gripper keeps only its own."""
        previous = self._untouched.get(obj)
        if previous is not None and previous != ee:
            self._touch(obj)
        self._untouched[obj] = ee
        bit = self._arm_bit[ee]
        others = self._all_bits & ~bit
        set_collision_fields(
            self.model, self._object_geoms[obj], contype=others, conaffinity=others
        )
        set_collision_fields(self.model, self._gripper_geoms[ee], contype=bit, conaffinity=bit)

    def release(self, obj: str, ee: str, pose: Pose) -> None:
        """Put ``obj`` down on passive holder ``ee`` at ``pose``: its arm's weld is switched off
        and the gripper opens. The object is set to ``pose``, lifted by :data:`RELEASE_LIFT`,
        at rest, when that is within :data:`RELEASE_SNAP` of where it is; otherwise it is let
        go where it is. The distance is recorded in :attr:`release_jumps`."""
        del ee  # the holder is whatever the object rests on
        holder = self._welded.get(obj)
        if holder is not None:
            self._let_go(obj, holder)
        now = self.object_pose(obj)
        jump = now.distance_to(pose)
        if jump <= RELEASE_SNAP:
            model, data = self.model, self.data
            j = model.joint(self.scene.objects[obj].joint)
            a, v = int(model.jnt_qposadr[j.id]), int(model.jnt_dofadr[j.id])
            data.qpos[a : a + 3] = pose.pos + np.array([0.0, 0.0, RELEASE_LIFT])
            data.qpos[a + 3 : a + 7] = pose.quaternion
            data.qvel[v : v + 6] = 0.0
            mujoco.mj_forward(model, data)
        self.release_jumps.append((obj, jump))

    def settle(self, dt: float = 0.02, max_time: float = SETTLE_TIME) -> float:
        """Step with the targets held until every object rests (slower than :data:`REST_SPEED`
        and :data:`REST_SPIN` for :data:`REST_TIME`) or ``max_time`` [s] passed; returns the
        simulated time taken [s]. The executor calls it before its delivery check."""
        model, data = self.model, self.data
        dofs = []
        for info in self.scene.objects.values():
            dofs.append(int(model.jnt_dofadr[model.joint(info.joint).id]))
        need = max(1, math.ceil(REST_TIME / dt - 1e-9))
        quiet = steps = 0
        while steps * dt < max_time - TIME_TOL:
            self.step(dt)
            steps += 1
            at_rest = all(
                np.linalg.norm(data.qvel[v : v + 3]) < REST_SPEED
                and np.linalg.norm(data.qvel[v + 3 : v + 6]) < REST_SPIN
                for v in dofs
            )
            quiet = quiet + 1 if at_rest else 0
            if quiet >= need:
                break
        spent = steps * dt
        self.settling += spent
        return spent

    def summary(self) -> dict[str, float]:
        """Figures of the run so far for its report: the largest tracking errors per kind of
        joint (``arm`` [rad], ``base`` [m], ``yaw`` [rad], ``other`` [m]), the largest distance
        of a released object from the pose it was set to (``release_jump`` [m]; more than
        :data:`RELEASE_SNAP`: let go where it was) and the time spent settling [s]."""
        track = self.tracking_error
        return {
            "tracking_arm": track.arm,
            "tracking_base": track.base,
            "tracking_yaw": track.yaw,
            "tracking_other": track.other,
            "release_jump": max((j for _, j in self.release_jumps), default=0.0),
            "settling": self.settling,
        }

    # ---------------------------------------------------------------- internals

    def _set_gripper_target(self, ee: str, travel: float) -> None:
        a = self.model.actuator(f"{names.gripper_prefix(ee)}gripper").id
        qadr = int(self.model.jnt_qposadr[self.model.actuator_trnid[a, 0]])
        self._target[qadr] = travel

    def _let_go(self, obj: str, ee: str) -> None:
        weld = self.model.equality(self.scene.objects[obj].welds[ee]).id
        self.data.eq_active[weld] = 0
        del self._welded[obj]
        self._set_gripper_target(ee, GRIPPER_OPEN)
        if self._untouched.get(obj) == ee:
            self._touch(obj)

    def _touch(self, obj: str) -> None:
        """End the pass-through of ``obj`` (its arm's gripper collides with everything again
        when it passes through no other object)."""
        ee = self._untouched.pop(obj)
        every = self._all_bits
        set_collision_fields(self.model, self._object_geoms[obj], contype=every, conaffinity=every)
        if ee not in self._untouched.values():
            set_collision_fields(
                self.model, self._gripper_geoms[ee], contype=every, conaffinity=every
            )

    def _geoms_of_body(self, body: int) -> np.ndarray:
        model = self.model
        return np.flatnonzero((model.geom_bodyid == body) & self._colliding)

    def _geoms_under(self, prefix: str) -> np.ndarray:
        """Colliding geoms of the bodies whose names start with ``prefix``."""
        model = self.model
        bodies = [b for b in range(model.nbody) if model.body(b).name.startswith(prefix)]
        return np.flatnonzero(np.isin(model.geom_bodyid, bodies) & self._colliding)

    def _grip(self, obj: str, ee: str) -> float:
        """Finger travel [m] that closes ``ee``'s gripper to :data:`GRIP_CLEARANCE` from
        ``obj``: the fingers move by the smaller pad-object distance now, less the clearance."""
        model, data = self.model, self.data
        prefix = names.gripper_prefix(ee)
        pads = [model.geom(f"{prefix}{p}_pad").id for p in ("left", "right")]
        body = model.body(self.scene.objects[obj].body).id
        geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body]
        geoms = [g for g in geoms if model.geom_contype[g] or model.geom_conaffinity[g]]
        fromto = np.zeros(6)
        gap = math.inf
        for pad in pads:
            near = min(
                (mujoco.mj_geomDistance(model, data, pad, g, 0.1, fromto) for g in geoms),
                default=0.1,
            )
            gap = min(gap, near)
        q = float(data.qpos[model.jnt_qposadr[model.joint(f"{prefix}left_finger_joint").id]])
        return float(np.clip(q - gap + GRIP_CLEARANCE, 0.0, GRIPPER_OPEN))
