"""Traffic: who gives way to whom, and mobile robots coordinated in time (see
docs/execution.md, Traffic).

:class:`Traffic` keeps moves from meeting: an idle arm in the way of another arm's move goes
home first; a mobile robot standing on another one's goal drives to a parking pose of its own
(:class:`~mhandling.sim.execution.report.ParkingMove`) when it is idle, or when it waits itself
for a spot (a swap: the one standing in the way parks aside first). Floor space is shared in
time: a mobile robot's drive is planned against where the others stand or where their running
drives end, and its timed trajectory is checked against their timed trajectories (footprint
rectangles kept :data:`BASE_CLEARANCE` apart at every control step); a drive that would meet
one waits. An arm moving in to a hand-over with a conveyor's pallet on its way there starts so
as to arrive with it (:meth:`Traffic.meet_pallet`). It owns the parking record and the
footprints; the rest it reads from its executor.

Times in seconds, lengths in metres, angles in radians.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from mhandling.options import TIME_TOL, Dispatch
from mhandling.plans.plan import Action, ActionType
from mhandling.sim.execution.report import ParkingMove
from mhandling.sim.execution.tasks import Task
from mhandling.sim.kinematics.ik import PENETRATION as MOTION_PENETRATION
from mhandling.sim.motion.arm import plan_arm
from mhandling.sim.motion.base import (
    BASE_HEADROOM,
    BaseValidity,
    Footprint,
    base_footprint,
    plan_base,
    rectangles_overlap,
)
from mhandling.sim.motion.errors import MotionError
from mhandling.sim.motion.grid import OccupancyGrid
from mhandling.sim.motion.paths import JointPath, Trajectory, time_parameterize
from mhandling.sim.motion.timing import time_optimal
from mhandling.sim.scene import names
from mhandling.sim.scene.builder import geom_entity
from mhandling.sim.worlds.kinematic import KinematicWorld, snapshot

if TYPE_CHECKING:
    from mhandling.sim.execution.executor import Executor

#: an idle arm whose tcp is this close [m] to the workspace another arm moves to goes home
ARM_CLEARANCE = 0.15
#: distance [m] a parked mobile robot keeps from the goal footprint of the robot it gives way to
#: and from the workspaces other end-effectors are heading to
PARK_CLEARANCE = 0.3
#: cell side [m] of the grid a parking pose is searched on
PARK_RESOLUTION = 0.05
#: radial step [m] of the search for a parking pose
PARK_STEP = 0.1
#: how far [m] from where it stands a parking pose is searched
PARK_RANGE = 3.0
#: directions tried on each ring of the search
PARK_DIRECTIONS = 16
#: how much farther [m] than the nearest parking pose found the search goes on for a better one
PARK_SPREAD = 0.6
#: the parking poses compared at most (the one that costs least is taken)
PARK_CHOICES = 8
#: candidate poses tried before the search gives up, when none is found
PARK_TRIES = 20
#: distance [m] the footprint rectangles of two mobile robots keep while one of them drives
BASE_CLEARANCE = 0.03
#: an arm moving in while its mobile partner still drives keeps clear of the partner also where
#: it would be this late [s] (tracking in dynamics lags the trajectory)
ARM_DRIVE_LAG = 0.2
#: base moves shorter than this [m or rad] are no drive: they go straight, unplanned (a robot
#: that drifted off its pose in dynamics may overlap what stands beside it at the start)
NUDGE = 0.01
#: distance [m] a drive is first planned to keep from the other mobile robots where they stand
#: (one cell of the 5 cm grid; without it when the floor leaves no such path)
ROBOT_CLEARANCE = 0.05


@dataclass(frozen=True)
class _Parking:
    """A parking pose ``q`` = (x [m], y [m], yaw [rad]) that was tried: the parking motion ``traj``,
    the scene with the robot parked there, and its ``cost``: first the time [s, to 0.1 s] of
    the drive of the robot it gives way to (whose action the plan waits for), then the
    parking motion's plus the robot's own way on, straight, to where it waits to go [s]."""

    cost: tuple[float, float]
    traj: Trajectory
    parked: mujoco.MjData
    q: np.ndarray


def base_joints(ee: str) -> list[str]:
    """The base joints ``x, y, yaw`` of mobile robot ``ee``."""
    return names.base_joints(ee)


@dataclass
class Traffic:
    """Give-way, crossings and parking for the moves of ``ex`` (see the module docstring).

    Attributes:
        ex: The executor whose moves it orders.
        parking: The parking moves so far, in time order.
        footprints: Footprints of mobile robots.
        staged: The timeline uids of the moves whose robots were sent near their goal
            (:meth:`stage`; once each).
    """

    ex: Executor
    parking: list[ParkingMove] = field(default_factory=list)
    footprints: dict[str, Footprint] = field(default_factory=dict)
    staged: set[int] = field(default_factory=set)

    def arm_in_the_way(self, a: Action, k: int) -> bool:
        """Whether the goal of arm move ``a`` (step ``k``'s configuration) collides with another
        arm where that one stands (at the motion planner's penetration), or, for an arm moving
        along a trajectory (:meth:`arm_movers`), where its motion ends. A busy one is waited
        for; an idle one is first sent to its home configuration (the scene's ``home``
        keyframe), a move out of the way like a mobile robot's parking, and waited for. An
        arm leaving the way is no blocker: the move is planned against where it goes and
        checked in time against its motion (:meth:`check_arm_timed`)."""
        conv = self.ex._conv(a.object, k)
        if not conv.ok:
            return False
        try:
            cfg = conv.config(a.ee)
        except KeyError:
            return False
        model, data = self.ex.scene.model, self.ex.world.data
        view = mujoco.MjData(model)
        view.qpos[:] = data.qpos
        for _, task in self.arm_movers(a.ee):
            assert task.traj is not None
            for i, v in zip(task.qadr, task.traj.sample(task.traj.duration), strict=True):
                view.qpos[i] = v
        for i, v in zip(self.ex.motions.qadr(cfg.joints), cfg.q, strict=True):
            view.qpos[i] = v
        mujoco.mj_kinematics(model, view)
        mujoco.mj_collision(model, view)
        arms = {e for e, info in self.ex.scene.end_effectors.items() if info.active}
        blockers = set()
        for i in range(view.ncon):
            c = view.contact[i]
            if c.dist >= -MOTION_PENETRATION:
                continue
            ea, eb = geom_entity(model, c.geom1), geom_entity(model, c.geom2)
            for e, other in ((ea, eb), (eb, ea)):
                if e == a.ee and other in arms and other != a.ee:
                    blockers.add(other)
        # an arm standing with its gripper in the workspace (grown by ARM_CLEARANCE) is in the
        # way too, though the goal may just miss it: the path there would not
        box = self.ex.scene.scenario.workspace(a.workspace).box.grown(ARM_CLEARANCE)
        step = self.ex.steps[a.object][k]
        partners = {step.source.ee, step.target.ee} if step.is_transition else {a.ee}
        blockers -= partners  # the two arms of a hand-over are solved together
        for other in arms - partners:
            p = view.site(names.tcp_site(other)).xpos
            if all(box.lo[i] <= p[i] <= box.hi[i] for i in range(3)):
                blockers.add(other)
        for other in sorted(blockers):
            if other in self.ex.running or self.ex.queues.get(other):
                continue  # busy: wait for it
            joints = tuple(self.ex.scene.end_effectors[other].joints)
            qadr = self.ex.motions.qadr(joints)
            q0 = self.ex.world.joint_positions(qadr)
            q1 = np.array([self.ex.scene.home[i] for i in qadr])
            try:
                path = plan_arm(self.ex.scene, data, other, q1, q_start=q0, seed=self.ex.seed)
            except MotionError:
                return False  # the move itself fails and says why
            traj = time_parameterize(JointPath(joints, path.waypoints))
            self.ex.running[other] = Task(a, -1, self.ex.t, traj.duration, traj, qadr, parking=True)
            self.ex._say(f"home {other} gives way to {a.ee}")
            # it leaves from now on: the move may go in with it, checked in time
            blockers.discard(other)
        return bool(blockers)

    def arm_movers(self, ee: str) -> list[tuple[str, Task]]:
        """The other arms moving along a trajectory now (a move, or a move out of the way;
        not a releasing arm's retreat), by name: an arm move of ``ee`` is planned against
        where they go and checked in time against their motions."""
        out = []
        for e, task in self.ex.running.items():
            if e == ee or task.traj is None or not self.ex.scene.end_effectors[e].active:
                continue
            if task.parking or task.action.type is ActionType.MOVE:
                out.append((e, task))
        return sorted(out, key=lambda item: item[0])

    def base_view(
        self, ee: str, arms_moving: bool = False
    ) -> tuple[mujoco.MjData, tuple[str, ...]]:
        """Where the scene stands for planning a base motion of ``ee``, and what to leave
        out: another mobile robot stands where it is, or, driving, where its drive ends (the
        timed check, :meth:`check_timed`, sees it on its way); with ``arms_moving``, an arm
        moving along a trajectory (:meth:`arm_movers`) stands where its motion ends, with what
        it carries (the caller checks the drive in time against its motion,
        :meth:`check_arm_timed`), else where it is now; the objects on the trays of driving
        robots and of ``ee`` are left out."""
        exclude = [o for o, h in self.ex.world.holders.items() if h.ee == ee]
        probe = self._probe()
        for e, task in self.ex.running.items():
            if e == ee or self.drive(e) is None or task.traj is None:
                continue
            exclude += [o for o, h in self.ex.world.holders.items() if h.ee == e]
            at = task.traj.sample(task.traj.duration)
            probe.set_joints(task.qadr, at, np.zeros(len(at)))
        for _, task in self.arm_movers(ee) if arms_moving else ():
            assert task.traj is not None
            at = task.traj.sample(task.traj.duration)
            probe.set_joints(task.qadr, at, np.zeros(len(at)))
        probe.forward()
        return probe.data, tuple(exclude)

    def keep_clear(self, ee: str) -> dict[str, float]:
        """Per other mobile robot, the distance [m] a drive of ``ee`` is first planned to keep
        from where it stands (:data:`ROBOT_CLEARANCE`; tracking errors in dynamics)."""
        return {
            e: ROBOT_CLEARANCE
            for e, info in self.ex.scene.end_effectors.items()
            if e != ee and info.kind == "mobile"
        }

    def footprint(self, ee: str) -> Footprint:
        """The footprint of mobile robot ``ee`` (computed once)."""
        if ee not in self.footprints:
            self.footprints[ee] = base_footprint(
                self.ex.scene, self.ex.world.data, ee, spacing=0.05
            )
        return self.footprints[ee]

    def radius(self, ee: str) -> float:
        """The radius [m] of mobile robot ``ee``'s footprint."""
        return self.footprint(ee).radius

    def drive(self, ee: str) -> Task | None:
        """The running task of mobile robot ``ee`` when it moves its base along a
        trajectory (a drive or a parking move), else None."""
        task = self.ex.running.get(ee)
        info = self.ex.scene.end_effectors.get(ee)
        if task is None or task.traj is None or info is None or info.kind != "mobile":
            return None
        return task if set(base_joints(ee)) <= set(task.traj.joints) else None

    def check_timed(self, ee: str, traj: Trajectory, start: float) -> None:
        """Refuse a drive of mobile robot ``ee`` along ``traj`` from ``start`` [s] that comes
        nearer than :data:`BASE_CLEARANCE` to another mobile robot on its running drive (a
        parking move included), or that ends where such a drive passes later: both footprint
        rectangles are sampled every control step from ``start`` until that drive ends. A
        robot standing still is an obstacle of the planning grid instead
        (:meth:`base_view`), and so is where a drive ends.

        Raises:
            MotionError: "the goal pose is reached only across ..." naming that robot (so the
                move waits for it).
        """
        mine = [list(traj.joints).index(j) for j in base_joints(ee)]
        for e in list(self.ex.running):
            task = self.drive(e)
            if e == ee or task is None or task.traj is None or task.end <= start + TIME_TOL:
                continue
            theirs = [list(task.traj.joints).index(j) for j in base_joints(e)]
            ts = np.arange(start, task.end + self.ex.dt, self.ex.dt)
            p = traj.sample_many(ts - start)[:, mine]
            q = task.traj.sample_many(ts - task.start - task.delay)[:, theirs]
            hit = rectangles_overlap(
                self.footprint(ee).corners(p, 0.5 * BASE_CLEARANCE),
                self.footprint(e).corners(q, 0.5 * BASE_CLEARANCE),
            )
            if hit.any():
                at = float(ts[int(np.argmax(hit))] - self.ex.t)
                raise MotionError(
                    ee,
                    f"the goal pose is reached only across {e}'s drive "
                    f"(they would meet in {at:.2f} s)",
                    (e,),
                )

    def pallet_move(self, ee: str) -> Task | None:
        """The running task of conveyor ``ee`` when its pallet moves along a trajectory,
        else None."""
        task = self.ex.running.get(ee)
        info = self.ex.scene.end_effectors.get(ee)
        if task is None or task.traj is None or info is None or info.model != "conveyor":
            return None
        return task

    def partner_drive(self, a: Action, k: int) -> Task | None:
        """The running drive of the mobile robot, or the running move of the conveyor's
        pallet, that arm move ``a`` (step ``k``) meets in its workspace: the transfer partner
        bringing ``a``'s object there, or coming there to take it; None when there is none
        (the arm waits for no drive)."""
        step = self.ex.steps[a.object][k]
        if not step.is_transition:
            return None
        partner = step.target.ee if step.source.ee == a.ee else step.source.ee
        task = self.drive(partner) or self.pallet_move(partner)
        if task is None or task.parking:
            return None
        if task.action.object != a.object or task.action.workspace != a.workspace:
            return None
        return task

    def _probe(self) -> KinematicWorld:
        """A kinematic copy of the scene as it stands, carried objects following their
        holders (to place robots where they will be)."""
        return KinematicWorld(
            self.ex.scene, snapshot(self.ex.scene, self.ex.world.data), dict(self.ex.world.holders)
        )

    def arrival_view(self, movers: Sequence[tuple[str, Task]]) -> mujoco.MjData:
        """The scene with the robots of ``movers`` (a mobile partner's drive, arms on their
        way) where their motions end, their loads on them (an arm moving in plans its path
        there)."""
        probe = self._probe()
        for _, task in movers:
            assert task.traj is not None
            end = task.traj.sample(task.traj.duration)
            probe.set_joints(task.qadr, end, np.zeros(len(end)))
        probe.forward()
        return probe.data

    def check_arm_timed(
        self,
        a: Action,
        traj: Trajectory,
        qadr: tuple[int, ...],
        mover: tuple[str, Task],
        start: float,
    ) -> None:
        """Refuse arm move ``a`` along ``traj`` (joints at ``qadr``) from ``start`` [s] when,
        before robot ``mover`` (its name and running task: a mobile partner's drive, another
        arm's motion) has arrived, the arm or what it holds touches that robot or its load,
        sampled every control step with the robot on time and :data:`ARM_DRIVE_LAG` late
        (where the motion ends, the path is planned: see :meth:`arrival_view`).

        Raises:
            MotionError: "the goal pose is reached only across ..." naming the robot (so the
                move waits for it).
        """
        other, task = mover
        assert task.traj is not None
        probe = self._probe()
        model, data = self.ex.scene.model, probe.data
        holders = self.ex.world.holders
        mine = {a.ee} | {o for o, h in holders.items() if h.ee == a.ee}
        theirs = {other} | {o for o, h in holders.items() if h.ee == other}
        what = "drive" if self.drive(other) is not None else "motion"
        zero = np.zeros(len(qadr))
        for ts in np.arange(start, task.end + 0.5 * self.ex.dt, self.ex.dt):
            probe.set_joints(qadr, traj.sample(ts - start), zero)
            for lag in (0.0, ARM_DRIVE_LAG):
                s = ts - lag - task.start - task.delay
                probe.set_joints(task.qadr, task.traj.sample(s), task.traj.velocity(s))
                probe.forward()
                for i in range(data.ncon):
                    c = data.contact[i]
                    if c.dist >= 0.0:
                        continue
                    ea, eb = geom_entity(model, c.geom1), geom_entity(model, c.geom2)
                    if (ea in mine and eb in theirs) or (eb in mine and ea in theirs):
                        raise MotionError(
                            a.ee,
                            f"the goal pose is reached only across {other}'s {what} "
                            f"(they would meet in {ts - self.ex.t:.2f} s)",
                            (other,),
                        )

    def meet_pallet(
        self, a: Action, traj: Trajectory, qadr: tuple[int, ...], move: Task, now: float
    ) -> float:
        """When [s] arm move ``a`` along ``traj`` (joints at ``qadr``) starts, to meet the
        pallet on its running ``move`` as a plan has them meet: the arm arrives when the
        pallet does (now when it is too late for that), or later by as many control steps as
        it takes for the arm and what it holds not to touch the pallet or its load on the way
        in (:meth:`check_arm_timed`; at the latest :data:`ARM_DRIVE_LAG` after the pallet
        has arrived)."""
        dt = self.ex.dt
        late = move.end + ARM_DRIVE_LAG
        start = now + dt * max(0, math.ceil((move.end - traj.duration - now) / dt - 1e-6))
        while start < late:
            try:
                self.check_arm_timed(a, traj, qadr, (move.action.ee, move), start)
            except MotionError:
                start += dt
                continue
            return start
        return late

    def idle(self, ee: str) -> bool:
        """Whether mobile robot ``ee`` has no running and no queued action."""
        info = self.ex.scene.end_effectors.get(ee)
        return (
            info is not None
            and info.kind == "mobile"
            and ee not in self.ex.running
            and ee not in self.ex.moving
            and not self.ex.queues.get(ee)
        )

    def waits(self, ee: str) -> bool:
        """Whether mobile robot ``ee`` stands waiting for its own next drive (its goal or its
        way taken for now)."""
        info = self.ex.scene.end_effectors.get(ee)
        queued = self.ex.queues.get(ee)
        return (
            info is not None
            and info.kind == "mobile"
            and ee not in self.ex.running
            and ee in self.ex.wait_since
            and queued is not None
            and bool(queued)
            and queued[0].action.type is ActionType.MOVE
        )

    def idle_blockers(self, ee: str, error: MotionError) -> list[str]:
        """The mobile robots that stand on the goal of ``ee``'s base motion (the cause of
        ``error``) and give way: the idle ones, and those that wait themselves for a spot
        (two robots swapping places: the one in the way parks aside first)."""
        if not error.cause.startswith("the goal pose"):
            return []
        return [
            c
            for c in error.contacts
            if c != ee and (self.idle(c) or self.waits(c)) and not self.awaited(c)
        ]

    def awaited(self, ee: str) -> bool:
        """Whether another end-effector has an action running, queued or still to dispatch
        on an object that ``ee`` holds (an arm about to take it from its tray): then ``ee``
        stays where it is."""
        held = {o for o, h in self.ex.world.holders.items() if h.ee == ee}
        if not held:
            return False
        actions = [t.action for t in self.ex.running.values()]
        actions += [x.action for q in self.ex.queues.values() for x in q]
        actions += [x.action for s in self.ex.dispatcher.streams for c in s for x in c]
        return any(a.ee != ee and a.object in held for a in actions)

    def give_way(
        self,
        ee: str,
        a: Action,
        goal: np.ndarray,
        view: mujoco.MjData,
        exclude: tuple[str, ...],
        t: float,
    ) -> float:
        """Start the move of mobile robot ``ee`` (idle, or waiting for a spot itself) to a
        parking pose out of the way of ``a.ee``'s base motion to ``goal`` (see the module
        docstring), put it there in ``view``, and return when it is parked [s].

        The poses are searched nearest first; of those found within :data:`PARK_SPREAD` of the
        nearest (:data:`PARK_CHOICES` at most) the one is taken that lets ``a.ee`` drive
        fastest, then that costs ``ee`` least (see :class:`_Parking`): a pose beside the way
        rather than on it, so that the other drives straight past.

        Raises:
            MotionError: No parking pose found.
        """
        scene, model = self.ex.scene, self.ex.scene.model
        qadr = self.ex.motions.qadr(tuple(base_joints(ee)))
        q0 = np.array([view.qpos[i] for i in qadr])
        carried = tuple(o for o, h in self.ex.world.holders.items() if h.ee == ee)
        # keep out of the waiting robot's goal footprint
        spacing = PARK_RESOLUTION / math.sqrt(2)
        pts = base_footprint(scene, view, a.ee, spacing=spacing).at(*goal)
        grid, fp, clear = self._parking_area(ee, view, exclude, pts, {a.workspace})
        tried, best = 0, None
        found: list[float] = []
        for r, x, y, yaw in self._free_poses(q0, fp, grid, clear, found):
            tried += 1
            parking = self._park_at(ee, a, goal, view, exclude, carried, grid, x, y, yaw, t)
            if parking is None:
                if best is None and tried >= PARK_TRIES:
                    raise MotionError(ee, f"no parking pose out of {a.ee}'s way ({tried} tried)")
                continue
            found.append(r)
            if best is None or parking.cost < best.cost:
                best = parking
        if best is None:
            raise MotionError(ee, f"no parking pose out of {a.ee}'s way within {PARK_RANGE:g} m")
        own = Action(ActionType.MOVE, ee, "", "", t, t)  # in no plan
        task = Task(own, -1, t, best.traj.duration, best.traj, qadr, parking=True)
        self.ex.running[ee] = task
        view.qpos[:] = best.parked.qpos
        mujoco.mj_forward(model, view)
        move = ParkingMove(
            ee,
            a.ee,
            t,
            task.end,
            (float(q0[0]), float(q0[1]), float(q0[2])),
            (float(best.q[0]), float(best.q[1]), float(best.traj.sample(best.traj.duration)[2])),
        )
        self.parking.append(move)
        self.ex._say(f"park {move}")
        return task.end

    def stage(self, ee: str) -> bool:
        """Send mobile robot ``ee``, idle, towards the goal of its next move (of a timeline
        dispatch, still waiting for what it depends on) when another mobile robot stands on
        that goal and has more to do (one that has not gives way when asked): to a pose near
        the goal, off its workspace and out of the other robots' way (a parking move for the
        robot on the goal, in the report). Of the poses within
        :data:`PARK_SPREAD` of the nearest one, the one is taken that lets the robot on the
        goal drive off fastest to its own next goal (when it has one), then that brings ``ee``
        to its goal soonest. It waits there; once the move may go, the drive in is short.
        Whether it was sent (each move once)."""
        if not self.idle(ee) or self.ex.dispatch != Dispatch.TIMELINE:
            return False
        line = self.ex.dispatcher.lines.get(ee)
        if not line or line[0].item.uid in self.staged:
            return False
        self.staged.add(line[0].item.uid)
        a = line[0].item.action
        goal = self.next_goal(ee, first=True)
        if goal is None:
            return False
        view, exclude = self.base_view(ee)
        qadr = self.ex.motions.qadr(tuple(base_joints(ee)))
        q0 = np.array([view.qpos[i] for i in qadr])
        goal[2] = q0[2] + math.remainder(goal[2] - q0[2], 2 * math.pi)
        here = BaseValidity(self.ex.scene, view, ee, exclude=exclude)
        ees = self.ex.scene.end_effectors
        on_goal = [
            e
            for e in here.grid.obstacles(here.footprint.at(*goal))
            if e in ees and e != ee and ees[e].kind == "mobile"
        ]
        if not on_goal:
            return False
        other = on_goal[0]
        if not (self.ex.queues.get(other) or self.ex.dispatcher.lines.get(other)):
            return False  # nothing left to do there: it gives way when asked
        keep = here.footprint.at(*goal)
        grid, fp, clear = self._parking_area(ee, view, exclude, keep, {a.workspace})
        away = self.next_goal(other)  # where the robot on the goal drives next, if known
        best: tuple[tuple[float, float], Trajectory, np.ndarray] | None = None
        found: list[float] = []
        for r, x, y, yaw in self._free_poses(goal, fp, grid, clear, found):
            q = np.array([x, y, yaw])
            q[2] = q0[2] + math.remainder(q[2] - q0[2], 2 * math.pi)
            try:
                path = plan_base(self.ex.scene, view, ee, q, seed=self.ex.seed, grid=grid)
                traj = time_optimal(path)
                self.check_timed(ee, traj, self.ex.t)
                leaves = 0.0  # the robot on the goal drives off past it
                if away is not None:
                    staged = self._placed(view, qadr, q)
                    held = tuple(o for o, h in self.ex.world.holders.items() if h.ee == other)
                    off = plan_base(
                        self.ex.scene, staged, other, away, seed=self.ex.seed,
                        exclude=(*exclude, *held),
                    )  # fmt: skip
                    leaves = round(time_optimal(off).duration, 1)
            except MotionError:
                continue
            found.append(r)
            last = np.vstack([path.goal, goal])
            cost = (leaves, traj.duration + time_optimal(JointPath(path.joints, last)).duration)
            if best is None or cost < best[0]:
                best = (cost, traj, q)
        if best is None:
            return False
        _, traj, q = best
        t = self.ex.t
        own = Action(ActionType.MOVE, ee, "", "", t, t)  # in no plan
        task = Task(own, -1, t, traj.duration, traj, qadr, parking=True)
        self.ex.running[ee] = task
        end = traj.sample(traj.duration)
        move = ParkingMove(
            ee,
            other,
            t,
            task.end,
            (float(q0[0]), float(q0[1]), float(q0[2])),
            (float(end[0]), float(end[1]), float(end[2])),
            staging=True,
        )
        self.parking.append(move)
        self.ex._say(f"stage {move}")
        return True

    def _parking_area(
        self,
        ee: str,
        view: mujoco.MjData,
        exclude: tuple[str, ...],
        keep: np.ndarray,
        heading: set[str],
    ) -> tuple[OccupancyGrid, Footprint, Callable[[np.ndarray], bool]]:
        """Where mobile robot ``ee`` may park in ``view``: the floor's grid (``ee``, what it
        carries and ``exclude`` left out), its footprint, and a test of footprint points
        against the keep-out boxes: around the points ``keep`` and the workspaces of
        ``heading`` and of the actions other end-effectors run or have queued, each grown by
        :data:`PARK_CLEARANCE`."""
        scene = self.ex.scene
        carried = tuple(o for o, h in self.ex.world.holders.items() if h.ee == ee)
        fp = base_footprint(scene, view, ee, spacing=PARK_RESOLUTION / math.sqrt(2))
        grid = OccupancyGrid.from_scene(
            scene,
            view,
            resolution=PARK_RESOLUTION,
            exclude=(ee, *carried, *exclude),
            z_band=(0.0, fp.height + BASE_HEADROOM),
        )
        c = PARK_CLEARANCE
        boxes = [(*(keep.min(axis=0) - c), *(keep.max(axis=0) + c))]
        heading = set(heading)
        for e, task in self.ex.running.items():
            if e != ee and not task.parking and not task.skipped:
                heading.add(task.action.workspace)
        for e, queued in self.ex.queues.items():
            if e != ee:
                heading |= {x.action.workspace for x in queued}
        for w in sorted(heading):
            box = scene.scenario.workspace(w).box
            boxes.append((box.lo[0] - c, box.lo[1] - c, box.hi[0] + c, box.hi[1] + c))
        keep_out = np.array(boxes)

        def clear(p: np.ndarray) -> bool:
            inside = (
                (p[:, None, 0] >= keep_out[None, :, 0])
                & (p[:, None, 1] >= keep_out[None, :, 1])
                & (p[:, None, 0] <= keep_out[None, :, 2])
                & (p[:, None, 1] <= keep_out[None, :, 3])
            )
            return not bool(inside.any())

        return grid, fp, clear

    @staticmethod
    def _free_poses(
        q0: np.ndarray,
        fp: Footprint,
        grid: OccupancyGrid,
        clear: Callable[[np.ndarray], bool],
        found: list[float],
    ) -> Iterator[tuple[float, float, float, float]]:
        """Candidate parking poses ``(r, x, y, yaw)`` around ``q0``, nearest first: rings
        :data:`PARK_STEP` apart, :data:`PARK_DIRECTIONS` on each, three headings each, where
        footprint ``fp`` is on free cells of ``grid`` and ``clear`` of the keep-out boxes.
        The caller adds to ``found`` the distance ``r`` of each pose it takes as feasible; the
        search ends :data:`PARK_SPREAD` beyond the nearest of them, or after
        :data:`PARK_CHOICES` of them."""
        for r in np.arange(PARK_STEP, PARK_RANGE + 1e-9, PARK_STEP):
            for d in range(PARK_DIRECTIONS):
                ang = 2 * math.pi * d / PARK_DIRECTIONS
                x, y = q0[0] + r * math.cos(ang), q0[1] + r * math.sin(ang)
                for yaw in (q0[2], q0[2] + 0.5 * math.pi, q0[2] - 0.5 * math.pi):
                    if found and (r > min(found) + PARK_SPREAD or len(found) >= PARK_CHOICES):
                        return
                    p = fp.at(x, y, yaw)
                    if grid.free(p) and clear(p):
                        yield float(r), float(x), float(y), float(yaw)

    def _park_at(
        self,
        ee: str,
        a: Action,
        goal: np.ndarray,
        view: mujoco.MjData,
        exclude: tuple[str, ...],
        carried: tuple[str, ...],
        grid: OccupancyGrid,
        x: float,
        y: float,
        yaw: float,
        t: float,
    ) -> _Parking | None:
        """Mobile robot ``ee`` parked at ``(x, y, yaw)`` out of the way of ``a.ee``'s drive to
        ``goal`` (see :meth:`give_way`): its parking motion and what the pose costs, or None
        when it cannot drive there, ``a.ee`` cannot drive past it, or the parking motion would
        meet a running drive."""
        scene = self.ex.scene
        qadr = self.ex.motions.qadr(tuple(base_joints(ee)))
        q = np.array([x, y, yaw])
        try:
            path = plan_base(scene, view, ee, q, seed=self.ex.seed, grid=grid)
            parked = self._placed(view, qadr, q)
            # what it carries stays behind in the view: no obstacle
            passing = plan_base(
                scene, parked, a.ee, goal, seed=self.ex.seed, exclude=(*exclude, *carried)
            )
        except MotionError:
            return None
        traj = time_parameterize(path)
        try:
            self.check_timed(ee, traj, t)
        except MotionError:
            return None
        drive = round(time_optimal(passing).duration, 1)
        cost = (drive, traj.duration + self._onward(ee, path.goal))
        return _Parking(cost, traj, parked, q)

    def _placed(self, view: mujoco.MjData, qadr: tuple[int, ...], q: np.ndarray) -> mujoco.MjData:
        """A copy of ``view`` with the joints at ``qadr`` at ``q`` (a robot put where it
        would park), positions computed."""
        out = mujoco.MjData(self.ex.scene.model)
        out.qpos[:] = view.qpos
        for i, v in zip(qadr, q, strict=True):
            out.qpos[i] = v
        mujoco.mj_forward(self.ex.scene.model, out)
        return out

    def _onward(self, ee: str, parked: np.ndarray) -> float:
        """Time [s] that mobile robot ``ee``, waiting for a drive of its own, needs from its
        parking pose ``parked`` straight to that drive's goal (0 when it waits for none)."""
        to = self.next_goal(ee, dispatched=True) if self.waits(ee) else None
        if to is None:
            return 0.0
        to[2] = parked[2] + math.remainder(to[2] - parked[2], 2 * math.pi)
        return time_optimal(JointPath(tuple(base_joints(ee)), np.vstack([parked, to]))).duration

    def next_goal(
        self, ee: str, *, dispatched: bool = False, first: bool = False
    ) -> np.ndarray | None:
        """The base pose ``(x, y, yaw)`` that mobile robot ``ee``'s next drive goes to: of the
        first of its moves queued, then, unless ``dispatched``, still to dispatch in a
        timeline, that goes away from where it stands (after the handling before it; with
        ``first``, only its very next action); None when there is none."""
        items = list(self.ex.queues.get(ee, ()))
        if not dispatched:
            items += [n.item for n in self.ex.dispatcher.lines.get(ee, ())]
        qadr = self.ex.motions.qadr(tuple(base_joints(ee)))
        here = self.ex.world.joint_positions(qadr)
        for item in items[:1] if first else items:
            a = item.action
            if a.type is not ActionType.MOVE:
                continue  # handling first: the drive after it
            conv = self.ex._conv(a.object, item.k)
            if a.object in self.ex.failed or not conv.ok:
                return None
            try:
                cfg = conv.config(ee)
            except KeyError:
                continue  # nothing to move for it
            if set(cfg.joints) != set(base_joints(ee)):
                return None
            goal = np.array([cfg.q[list(cfg.joints).index(j)] for j in base_joints(ee)])
            turn = math.remainder(float(goal[2] - here[2]), 2 * math.pi)
            if max(float(np.max(np.abs(goal[:2] - here[:2]))), abs(turn)) >= NUDGE:
                return goal.astype(float)
        return None
