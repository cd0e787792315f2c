"""The physics world of the executor: MuJoCo dynamics instead of set joint positions.

:class:`PhysicsWorld` keeps one ``MjData`` of a scene and advances it with ``mj_step``. The
executor drives it through a few calls, the same as its kinematic world:

* :meth:`PhysicsWorld.set_joint_targets` per running trajectory and control step: the joints'
  position actuators get the trajectory's position plus velocity feedforward as their target,
  ``ctrl = q + (kv / kp) q̇`` (a MuJoCo ``position`` actuator's force is
  ``kp (ctrl - q) - kv q̇``, so this is a PD law on the position and velocity errors), and
  ``qfrc_applied`` gets the inertial feedforward ``M(q) q̈`` of the tracked joints, ``q̈``
  taken from the change of the commanded velocity. Gravity is compensated by the arm models
  (``actuatorgravcomp``, ``gravcomp`` bodies). Joints without a running trajectory keep their
  last target.
* :meth:`PhysicsWorld.step` advances one control step in substeps of the model's timestep
  (0.002 s in generated scenes); within it the position targets move linearly from the
  previous to the new one. Positions and contacts are computed afterwards (``mj_forward``),
  for the executor's collision check.
* :meth:`PhysicsWorld.attach` grasps: the object's weld equality to the arm's
  ``gripper_base`` (one per object and active end-effector, see :mod:`mhandling.sim.scene`)
  gets the relative pose that the two bodies have now, so the object does not jump, and is
  switched on; the gripper closes to :data:`GRIP_SQUEEZE` inside the object's width between
  the pads (measured with ``mj_geomDistance``). An object farther than :data:`GRASP_REACH`
  from the tool centre point cannot be grasped (:class:`GraspError`). A previous arm holder
  lets go (an exchange between two hands).
* :meth:`PhysicsWorld.release` puts an object down on a passive holder (a table, a tray, a
  pallet): the weld is switched off and the gripper opens. The orientation on release is the
  kinematic executor's choice (see :mod:`mhandling.sim.execute`): the object is set to the
  pose its new state requires, lifted by :data:`RELEASE_LIFT`, at rest, when that pose is
  within :data:`RELEASE_SNAP` of where the hand holds it (the turn about the vertical that the
  inverse kinematics leaves free for round objects is not carried onto the holder); otherwise
  it is let go where it is. Each such jump is recorded (:attr:`PhysicsWorld.release_jumps`).
  Then gravity and contacts keep it on its holder: nothing ties a resting object to a table,
  a tray or a pallet but friction.
* Resting objects stay put on moving holders by friction (0.8 against the trays, pallets and
  the objects' own 0.8) and, for the ball, by rolling friction: tray and pallet surfaces have a
  rolling friction of :data:`ROLLING_FRICTION` m (a rubber mat), which keeps a ball of 4 cm
  radius from rolling below an acceleration of ``0.01 g / 0.04 = 2.5 m/s²``, five times the
  mobile robots' planned 0.5 m/s² (``condim`` 6 of the ball's geom turns it on). The rims of
  trays and pallets stay as they were, a last stop.
* :meth:`PhysicsWorld.settle` steps with the targets held until every object is at rest
  (speeds below :data:`REST_SPEED` and :data:`REST_SPIN` for :data:`REST_TIME`), at most
  :data:`SETTLE_TIME`; the executor calls it before its delivery check, which keeps the
  kinematic executor's tolerances (2 cm, 5°).

:class:`TrackingError` bounds the tracking: the largest distance of every tracked joint from
its target at the end of a control step, per kind of joint (arm joints [rad], base position
[m], base yaw [rad], pallet [m]), and ``tracking_error`` on the world gives it.

Times in seconds, lengths in metres, angles in radians.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from mhandling.errors import MhandlingError
from mhandling.sim import names
from mhandling.sim.cartesian import Pose
from mhandling.sim.scene import GRIPPER_OPEN, Scene

#: finger travel past the surfaces of a grasped object [m] (the fingers press on it)
GRIP_SQUEEZE = 0.002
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


class GraspError(MhandlingError):
    """An object cannot be grasped where it is (too far from the gripper)."""

    def __init__(self, ee: str, obj: str, distance: float) -> None:
        self.ee = ee
        self.obj = obj
        self.distance = distance
        super().__init__(
            f"{ee} cannot grasp {obj}: its grasp centre is {distance * 1000:.0f} mm from the "
            f"gripper (at most {GRASP_REACH * 1000:.0f} mm)"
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
    kind: str  #: "arm", "base", "yaw" or "other"


def _kind(joint: str) -> str:
    last = joint.rsplit(names.SEP, 1)[-1]
    if last in ("base_x", "base_y"):
        return "base"
    if last == "base_yaw":
        return "yaw"
    if last.startswith("joint") and last[5:].isdigit():
        return "arm"
    return "other"


class PhysicsWorld:
    """One scene advanced by MuJoCo's dynamics (see the module docstring).

    Args:
        scene: The scene. Its model's ``eq_data`` of the grasp welds is written on grasps.
        data: The state to start from; by default ``scene.data_at_home()``.
    """

    def __init__(self, scene: Scene, data: mujoco.MjData | None = None) -> None:
        self.scene = scene
        self.model = scene.model
        self.data = scene.data_at_home() if data is None else data
        model = self.model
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
        self.holders: dict[str, str] = {}  #: object -> arm whose weld holds it
        self.release_jumps: list[tuple[str, float]] = []  #: (object, distance [m]) per release
        self.time = 0.0  #: simulated time since the start [s]
        for qadr, drive in self._drives.items():
            self._target[qadr] = float(self.data.ctrl[drive.actuator])
        entries = {o.name: o for o in scene.scenario.objects}
        mujoco.mj_forward(model, self.data)
        for obj in scene.objects:
            ee = entries[obj].initial.ee
            if scene.end_effectors[ee].active:
                self.attach(obj, ee)

    # ---------------------------------------------------------------- control

    def set_joint_targets(
        self,
        qadr: Sequence[int],
        q: Sequence[float] | np.ndarray,
        qdot: Sequence[float] | np.ndarray | None = None,
    ) -> None:
        """Targets for the end of the next control step: positions ``q`` [rad or m] and
        velocities ``qdot`` of the joints at qpos addresses ``qadr``.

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

    def step(self, dt: float) -> None:
        """Advance ``dt`` [s] (a whole number of model timesteps, at least one), then compute
        positions and contacts."""
        model, data = self.model, self.data
        n = max(1, round(dt / model.opt.timestep))
        h = n * model.opt.timestep
        starts = {i: self._prev.get(i, float(data.qpos[i])) for i in self._tracked}
        data.qfrc_applied[:] = 0.0
        acc = np.zeros(model.nv)
        for i in self._tracked:
            d = self._drives[i]
            acc[d.dof] = (self._vel[i] - self._prev_vel.get(i, 0.0)) / h
        ff = np.zeros(model.nv)
        if self._tracked:
            mujoco.mj_mulM(model, data, ff, acc)
            for i in self._tracked:
                d = self._drives[i]
                data.qfrc_applied[d.dof] = ff[d.dof]
        for k in range(1, n + 1):
            s = k / n
            for i, drive in self._drives.items():
                if i in self._tracked:
                    q = starts[i] + s * (self._target[i] - starts[i])
                    data.ctrl[drive.actuator] = q + drive.ratio * self._vel[i]
                else:
                    data.ctrl[drive.actuator] = self._target[i]
            mujoco.mj_step(model, data)
        mujoco.mj_forward(model, data)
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

    @property
    def tracking_error(self) -> TrackingError:
        """The largest tracking errors so far."""
        return TrackingError(**self._err)

    # ---------------------------------------------------------------- objects

    def object_pose(self, obj: str) -> Pose:
        """The pose of ``obj``'s body now."""
        b = self.model.body(self.scene.objects[obj].body).id
        return Pose.of(self.data.xpos[b], self.data.xquat[b])

    def attach(self, obj: str, ee: str, pose: Pose | None = None) -> None:
        """Grasp ``obj`` with arm ``ee`` where it is now (``pose``, the kinematic world's
        argument, is not needed: the weld keeps the relative pose of the moment).

        Raises:
            GraspError: The object is farther than :data:`GRASP_REACH` from the gripper.
            KeyError: ``ee`` has no weld for ``obj`` (not an arm, or the object type is not
                among its grasps).
        """
        del pose
        model, data = self.model, self.data
        info = self.scene.objects[obj]
        weld = model.equality(info.welds[ee]).id
        tcp = data.site(names.tcp_site(ee)).xpos
        centre = data.site(f"{obj}{names.SEP}grasp_centre").xpos
        gap = float(np.linalg.norm(centre - tcp))
        if gap > GRASP_REACH:
            raise GraspError(ee, obj, gap)
        previous = self.holders.get(obj)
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
        self.holders[obj] = ee
        self._set_gripper_target(ee, self._grip(obj, ee))

    def release(self, obj: str, ee: str, pose: Pose) -> None:
        """Put ``obj`` down on passive holder ``ee`` at ``pose`` (see the module docstring):
        its arm lets go, and it is set to ``pose`` when that is within :data:`RELEASE_SNAP`."""
        del ee  # the holder is whatever the object rests on
        holder = self.holders.get(obj)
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
        """Step with the targets held until every object rests (see the module docstring) or
        ``max_time`` [s] passed; returns the simulated time taken [s]."""
        model, data = self.model, self.data
        dofs = []
        for info in self.scene.objects.values():
            dofs.append(int(model.jnt_dofadr[model.joint(info.joint).id]))
        need = max(1, math.ceil(REST_TIME / dt - 1e-9))
        quiet = steps = 0
        while steps * dt < max_time - 1e-9:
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
        return spent

    # ---------------------------------------------------------------- internals

    def _set_gripper_target(self, ee: str, travel: float) -> None:
        a = self.model.actuator(f"{names.gripper_prefix(ee)}gripper").id
        qadr = int(self.model.jnt_qposadr[self.model.actuator_trnid[a, 0]])
        self._target[qadr] = travel

    def _let_go(self, obj: str, ee: str) -> None:
        weld = self.model.equality(self.scene.objects[obj].welds[ee]).id
        self.data.eq_active[weld] = 0
        del self.holders[obj]
        self._set_gripper_target(ee, GRIPPER_OPEN)

    def _grip(self, obj: str, ee: str) -> float:
        """Finger travel [m] that closes ``ee``'s gripper :data:`GRIP_SQUEEZE` past ``obj``'s
        surfaces: the fingers move by the smaller pad-object distance now."""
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
        return float(np.clip(q - gap - GRIP_SQUEEZE, 0.0, GRIPPER_OPEN))
