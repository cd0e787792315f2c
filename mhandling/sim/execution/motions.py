"""Starting motions: a move's path to the configuration its step's conversion gives, planned
from where the robot is (see docs/execution.md), and the retreat of a releasing arm.

An arm plans with :func:`~mhandling.sim.motion.arm.plan_arm` (an object it holds moves
with it; the object it goes to take is no obstacle to its gripper, one to its links), a mobile
robot with :func:`~mhandling.sim.motion.base.plan_base` (giving way and crossings:
:mod:`~mhandling.sim.execution.traffic`), anything else goes straight; the path is timed with
:func:`~mhandling.sim.motion.timing.time_optimal` (checked like the path; the trapezoids of
:func:`~mhandling.sim.motion.paths.time_parameterize` when it leaves it).

Times in seconds, lengths in metres, angles in radians.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from mhandling.options import TIME_TOL, Dispatch
from mhandling.plans.plan import Action, Step
from mhandling.sim.execution.retries import Attempt
from mhandling.sim.execution.tasks import Task
from mhandling.sim.execution.traffic import NUDGE, base_joints
from mhandling.sim.motion.arm import PHYSICS_SIMPLIFY, RUN_SIMPLIFY, RUN_TRIES, plan_arm
from mhandling.sim.motion.base import BaseValidity, plan_base
from mhandling.sim.motion.errors import MotionError
from mhandling.sim.motion.paths import JointPath, Trajectory
from mhandling.sim.motion.timing import time_optimal
from mhandling.sim.motion.validity import ArmValidity

if TYPE_CHECKING:
    from mhandling.sim.execution.executor import Executor

#: joint changes below this [rad or m] need no motion
SAME_Q = 1e-4
#: seeds a drive is planned with until its heading does not wind a full turn
UNWIND_TRIES = 4
#: motion errors that a move waits out when only movers cause them (:meth:`Motions.blocked`)
BLOCKED_CAUSES = ("the goal", "the start pose")


@dataclass
class Motions:
    """Starts the motions of ``ex``'s moves (see the module docstring)."""

    ex: Executor

    def qadr(self, joints: tuple[str, ...]) -> tuple[int, ...]:
        m = self.ex.scene.model
        return tuple(int(m.jnt_qposadr[m.joint(j).id]) for j in joints)

    def blocked(self, error: MotionError, a: Action) -> bool:
        """Whether ``error`` says that the goal of ``a`` is taken only by robots or objects
        that will move away: other mobile robots or arms, objects they hold, objects with
        handling still to come (of a plan being executed; for single steps, only the objects
        whose handling is running or queued: nothing else is sure to move)."""
        if not error.cause.startswith(BLOCKED_CAUSES) or not error.contacts:
            return False
        ees, objs = self.ex.scene.end_effectors, self.ex.scene.objects
        seen = set()
        for contact in error.contacts:
            for label in contact.rsplit(" (", 1)[0].split(" ~ "):
                seen.add(label.split("/", 1)[0])
        seen -= {a.ee, a.object}
        if not seen:
            return False
        for name in seen:
            if name in ees:
                if not (ees[name].active or ees[name].kind == "mobile"):
                    return False
            elif name in objs:
                holder = self.ex.world.holder_of(name)
                carried = holder is not None and (
                    ees[holder].active or ees[holder].kind == "mobile"
                )
                goal = self.ex.domain.object(name).goal
                if not carried and (name in self.ex.failed or self.ex.state[name] == goal):
                    return False
                if not carried and self.ex.plan is None and name not in self.ex._handled():
                    return False
            else:
                return False
        return True

    def add_retreat(self, task: Task) -> None:
        """After its handling time, the releasing arm draws its gripper back along the
        conversion's retreat (backed off along the approach, then lifted, checked when
        converted: :attr:`~mhandling.sim.grasp.conversion.StepConversion.retreat`), so that the
        object can be carried away without touching the fingers. The task ends when the
        retreat does; a conversion without one gives none."""
        ee = task.action.ee
        planned = [
            r for r in self.ex._conv(task.action.object, task.step_index).retreat if r.ee == ee
        ]
        if not planned or any(r.joints != planned[0].joints for r in planned):
            return
        joints = tuple(planned[0].joints)
        qadr = self.qadr(joints)
        path_q = np.vstack(
            [self.ex.world.joint_positions(qadr), *[np.asarray(r.q) for r in planned]]
        )
        validity = ArmValidity(
            self.ex.scene, self.ex.world.data, ee, take_object=task.action.object
        )
        traj = time_optimal(JointPath(joints, path_q), valid=validity.segment_valid)
        task.traj, task.qadr, task.delay = traj, qadr, task.duration
        task.duration += traj.duration

    def plan_drive(
        self,
        view: mujoco.MjData,
        ee: str,
        goal: np.ndarray,
        seed: int,
        exclude: tuple[str, ...],
    ) -> JointPath:
        """:func:`plan_base` of ``ee`` to ``goal`` in ``view``, first keeping the other mobile
        robots at a distance (:meth:`~mhandling.sim.execution.traffic.Traffic.keep_clear`),
        else, when the floor leaves no such path, without; planned again with the next seeds
        (:data:`UNWIND_TRIES` in all) while its heading winds a full turn or more, which a
        yaw actuator's finite range clips in dynamics (the first path found when all do)."""
        scene = self.ex.scene
        grow: dict[str, float] | None = self.ex.traffic.keep_clear(ee)
        path = None
        for k in range(UNWIND_TRIES):
            try:
                found = plan_base(scene, view, ee, goal, seed=seed + k, exclude=exclude, grow=grow)
            except MotionError:
                if path is not None:
                    return path  # wound, but found
                if grow is None:
                    raise
                grow = None  # no path keeps the distance: plan without it
                found = plan_base(scene, view, ee, goal, seed=seed + k, exclude=exclude)
            path = path or found
            turn = math.remainder(float(goal[2] - found.waypoints[0, 2]), 2 * math.pi)
            if abs(found.waypoints[-1, 2] - found.waypoints[0, 2] - turn) < math.pi:
                return found  # not wound (a yaw actuator's range is finite, in dynamics)
        assert path is not None  # UNWIND_TRIES >= 1
        return path

    def start_move(self, a: Action, k: int, step: Step, t: float, attempt: Attempt) -> Task:
        """Start the move ``a`` (of step ``k``, ``step``) at ``t`` [s], planned as
        ``attempt`` says (its seed, an arm's planner).

        Raises:
            MotionError: The motion cannot be planned (or must wait, :meth:`blocked`).
        """
        conv = self.ex._conv(a.object, k)
        if not conv.ok:
            raise MotionError(a.ee, f"step not convertible: {conv.reason}")
        try:
            cfg = conv.config(a.ee)
        except KeyError:
            return Task(a, k, t, 0.0)  # nothing to move for this end-effector
        info = self.ex.scene.end_effectors[a.ee]
        joints = tuple(cfg.joints)
        qadr = self.qadr(joints)
        q0 = self.ex.world.joint_positions(qadr)
        q1 = np.array(cfg.q, dtype=float)
        if info.kind == "mobile" or joints[-1].endswith("base_yaw"):
            q1[2] = q0[2] + math.remainder(q1[2] - q0[2], 2 * math.pi)
        if float(np.max(np.abs(q1 - q0))) < SAME_Q:
            return Task(a, k, t, 0.0)
        holds = self.ex.world.holder_of(a.object) == a.ee
        if info.active and not holds:  # physics: the fingers pass through
            self.ex.world.approach(a.object, a.ee)
        valid: Callable[[np.ndarray, np.ndarray], bool] | None = None  # of the timed motion
        movers: list[tuple[str, Task]] = []
        drive: Task | None = None
        if info.active:
            # moving in while the partner drives in and other arms move: planned where they
            # will be, timed below
            drive = self.ex.traffic.partner_drive(a, k)
            if drive is not None:
                movers.append((drive.action.ee, drive))
            movers += self.ex.traffic.arm_movers(a.ee)
            where = self.ex.traffic.arrival_view(movers) if movers else self.ex.world.data
            validity = ArmValidity(
                self.ex.scene,
                where,
                a.ee,
                held_object=a.object if holds else None,
                take_object=None if holds else a.object,
            )
            path = plan_arm(
                self.ex.scene,
                where,
                a.ee,
                q1,
                q_start=q0,
                validity=validity,
                seed=attempt.seed,
                planner=attempt.arm_planner,
                simplify=PHYSICS_SIMPLIFY if self.ex.world.mode == "physics" else RUN_SIMPLIFY,
                tries=RUN_TRIES,
            )
            path = JointPath(joints, path.waypoints)
            valid = validity.segment_valid
        elif set(joints) == set(base_joints(a.ee)) and float(np.max(np.abs(q1 - q0))) < NUDGE:
            path = JointPath(joints, np.vstack([q0, q1]))  # a nudge into place, no planning
        elif set(joints) == set(base_joints(a.ee)):
            q1 = np.array([q1[joints.index(j)] for j in base_joints(a.ee)])
            # the drive is planned with the arms on their way where they go (checked in time
            # below); a robot giving way to it parks among the arms as they stand
            view, exclude = self.ex.traffic.base_view(a.ee, arms_moving=True)
            if not a.loaded:  # the object it goes to take will sit on its tray
                exclude = (*exclude, a.object)
            try:
                path = self.plan_drive(view, a.ee, q1, attempt.seed, exclude)
            except MotionError as e:
                idle = self.ex.traffic.idle_blockers(a.ee, e)
                if not idle:
                    raise
                still = self.ex.traffic.base_view(a.ee)[0]  # only when a robot gives way
                for other in idle:
                    try:
                        t = max(t, self.ex.traffic.give_way(other, a, q1, still, exclude, t))
                    except MotionError as parking:
                        if not self.ex.traffic.idle(other):
                            raise e from None  # it waits on: the other may give way instead
                        if self.ex.dispatch != Dispatch.TIMELINE:
                            raise
                        # no parking pose for now (an arm over the idle robot, say): the move
                        # waits and tries again, as for any goal taken by a robot
                        why = f"{e.cause}, and {parking}"
                        raise MotionError(a.ee, why, e.contacts) from None
                    self.ex.wait_since.pop(other, None)
                    # what it carries is parked with it, though the view leaves it behind
                    exclude += tuple(o for o, h in self.ex.world.holders.items() if h.ee == other)
                path = self.plan_drive(view, a.ee, q1, attempt.seed, exclude)
            order = [path.joints.index(j) for j in joints]
            back = [joints.index(j) for j in path.joints]
            path = JointPath(joints, path.waypoints[:, order])
            floor = BaseValidity(self.ex.scene, view, a.ee, exclude=exclude)

            def on_floor(q_a: np.ndarray, q_b: np.ndarray) -> bool:
                return floor.segment_ok(q_a[back], q_b[back])

            valid = on_floor

        else:
            path = JointPath(joints, np.vstack([q0, q1]))
        traj = time_optimal(path, valid=valid)
        pallet = drive is not None and self.ex.traffic.pallet_move(drive.action.ee) is drive
        if pallet:
            assert drive is not None
            t = self.ex.traffic.meet_pallet(a, traj, qadr, drive, t)  # arrives with the pallet
        for mover in movers:
            if not (pallet and mover[1] is drive):
                self.ex.traffic.check_arm_timed(a, traj, qadr, mover, t)
        if set(joints) == set(base_joints(a.ee)):
            # the arms on their way stand where they go in the drive's view: checked in time
            for mover in self.ex.traffic.arm_movers(a.ee):
                self.ex.traffic.check_arm_timed(a, traj, qadr, mover, t)
        if set(joints) == set(base_joints(a.ee)):
            t = self._drive_start(a.ee, traj, t)
        return Task(a, k, t, traj.duration, traj, qadr)

    def _drive_start(self, ee: str, traj: Trajectory, parked: float) -> float:
        """When [s] a drive of ``ee`` along ``traj`` starts: now, when it meets no running
        drive on the way (the robots that give way to it still parking), else once they are
        parked at ``parked`` [s] (:meth:`~mhandling.sim.execution.traffic.Traffic.check_timed`
        raises when it meets one even then)."""
        now = self.ex.t
        if parked > now + TIME_TOL:
            try:
                self.ex.traffic.check_timed(ee, traj, now)
                return now
            except MotionError:
                pass
        self.ex.traffic.check_timed(ee, traj, parked)
        return parked
