"""What an execution reports: :class:`RunReport` and its parts (per object, per action, the
parking moves, the failed motions by kind and the replans).

Times in seconds, lengths in metres, angles in radians.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from mhandling.planning.domain import Domain, State
from mhandling.plans.plan import Action, Plan, Step, holds_of
from mhandling.sim.grasp.poses import Pose, goal_pose

if TYPE_CHECKING:
    from mhandling.sim.scene.builder import Scene
    from mhandling.sim.worlds.protocol import World

#: a delivered object is within this distance [m] of its goal pose
POS_TOLERANCE = 0.02
#: and within this angle [rad] of its goal orientation
ROT_TOLERANCE = math.radians(5.0)

#: ``(object, start, end)`` [s]; ``end`` is ``inf`` for an object's goal holder
Interval = tuple[str, float, float]


def intervals(holds: list) -> dict[str, list[Interval]]:
    """Per end-effector, the intervals of ``holds`` (:class:`~mhandling.planning.timeline.Hold`)."""
    out: dict[str, list[Interval]] = {}
    for h in holds:
        out.setdefault(h.ee, []).append((h.object, float(h.start), float(h.end)))
    return out


@dataclass(frozen=True)
class ObjectResult:
    """What became of one object.

    Attributes:
        name: The object.
        delivered: Its handling finished and it is at its goal within the tolerances.
        pose: Its final pose.
        position_error: Distance to its goal pose [m].
        orientation_error: Angle to its goal orientation [rad].
        delivered_at: When its last action ended [s], or None when it failed.
        failure: Why its handling ended early ("" when it did not).
    """

    name: str
    delivered: bool
    pose: Pose
    position_error: float
    orientation_error: float
    delivered_at: float | None
    failure: str = ""


@dataclass(frozen=True)
class ParkingMove:
    """An idle mobile robot's move out of another one's way, or towards its own next goal
    while another one stands on it (:mod:`~mhandling.sim.execution.traffic`); in no plan.

    Attributes:
        ee: The idle mobile robot.
        for_ee: The mobile robot whose goal it stood on (``staging``: that stands on its
            goal).
        start: When it started driving [s].
        end: When it was parked [s].
        start_pose: Its base ``(x [m], y [m], yaw [rad])`` before.
        pose: Its parking pose.
        staging: Whether it drove near its own next goal to wait there.
    """

    ee: str
    for_ee: str
    start: float
    end: float
    start_pose: tuple[float, float, float]
    pose: tuple[float, float, float]
    staging: bool = False

    def __str__(self) -> str:
        x, y, yaw = self.pose
        what = (
            f"waits near its goal, where {self.for_ee} stands"
            if self.staging
            else (f"gives way to {self.for_ee}")
        )
        return (
            f"{self.ee} {what}: {self.start:.2f}-{self.end:.2f} s to "
            f"({x:.2f} m, {y:.2f} m, {math.degrees(yaw):.0f}°)"
        )


@dataclass(frozen=True)
class MotionFailure:
    """A motion that failed at least once (:mod:`~mhandling.sim.execution.retries`).

    Attributes:
        t: When it first failed [s].
        ee: The end-effector that was to move.
        object: The object of its action.
        arc: Its step, written as a failure rule names it (``"ee/grasp@ws -> ee/grasp@ws"``).
        kind: ``"transient"`` (a retry planned it), ``"persistent"`` (every attempt failed:
            replanned without the arc) or ``"out_of_order"`` (its end-effector is out of
            order: replanned without it).
        causes: Why each failed attempt failed, in order.
    """

    t: float
    ee: str
    object: str
    arc: str
    kind: str
    causes: tuple[str, ...]

    @property
    def attempts(self) -> int:
        """Attempts made: the failed ones, and the one that worked for a transient failure."""
        return len(self.causes) + (self.kind == "transient")

    def __str__(self) -> str:
        return (
            f"{self.kind} failure of {self.ee} for {self.object} at {self.t:.2f} s "
            f"({self.attempts} attempt(s)): {self.causes[-1]}"
        )


@dataclass(frozen=True)
class Replan:
    """One replanning after a failed motion (Algorithm 2).

    Attributes:
        t: When it was done [s] (after the running actions ended).
        kind: ``"local"`` or ``"global"``.
        object: The object whose motion failed.
        cause: The failure.
        ok: Whether it found a path for the failed object.
        objects: The objects it planned.
        makespan: The new plan's makespan from ``t`` [s].
        reason: Why it found no path ("" when it did).
        failure_kind: The kind of the failure (``"persistent"`` or ``"out_of_order"``, see
            :class:`MotionFailure`).
    """

    t: float
    kind: str
    object: str
    cause: str
    ok: bool
    objects: tuple[str, ...]
    makespan: float
    reason: str = ""
    failure_kind: str = "persistent"

    def __str__(self) -> str:
        what = "found a path" if self.ok else f"found no path: {self.reason}"
        return f"{self.kind} replan for {self.object} at {self.t:.2f} s {what} ({self.cause})"


@dataclass(frozen=True)
class ExecutedAction:
    """An action as executed: when it started and ended [s], whether it was skipped."""

    action: Action
    start: float
    end: float
    skipped: bool = False


@dataclass(frozen=True)
class StepDone:
    """A step started with :meth:`Executor.start_step` that has ended.

    Attributes:
        object: The object.
        step: The step with its executed start and end [s].
        ok: Whether it was carried out (False: a motion failed; the object stays where it is).
        failure: Why not.
    """

    object: str
    step: Step
    ok: bool
    failure: str = ""


@dataclass(frozen=True)
class RunReport:
    """The outcome of an execution.

    Attributes:
        executed_makespan: From the start of the first command to the last delivery [s].
        objects: Per object of the plan (planned ones), its result.
        planned_occupation: Per end-effector, the holds the plan puts on it (rule V2).
        executed_occupation: Per end-effector, the holds as executed.
        collisions: One line per colliding geom pair: first time, geoms, depth.
        delivered: Names of the delivered objects, in plan order.
        undelivered: The others.
        pos_tolerance: Position tolerance of delivery [m].
        rot_tolerance: Orientation tolerance of delivery [rad].
        steps: Control steps simulated.
        parking: The moves of idle mobile robots out of the way, in time order.
        replans: The replannings, in time order.
        actions: Every action started or skipped, in the order it started.
        mode: The world's mode (``kinematic`` or ``physics``).
        arcs: Per object, the arcs of its paths as executed, in the order they ended: a
            transfer from its first action's start until the object changed holder, a
            displacement as the move that carried it.
        failures: The motions that failed at least once, by kind, in time order.
    """

    executed_makespan: float
    objects: dict[str, ObjectResult]
    planned_occupation: dict[str, tuple[Interval, ...]]
    executed_occupation: dict[str, tuple[Interval, ...]]
    collisions: tuple[str, ...]
    delivered: tuple[str, ...]
    undelivered: tuple[str, ...]
    pos_tolerance: float = POS_TOLERANCE
    rot_tolerance: float = ROT_TOLERANCE
    steps: int = 0
    parking: tuple[ParkingMove, ...] = ()
    replans: tuple[Replan, ...] = ()
    actions: tuple[ExecutedAction, ...] = ()
    mode: str = "kinematic"
    arcs: dict[str, tuple[Step, ...]] = field(default_factory=dict)
    failures: tuple[MotionFailure, ...] = ()


@dataclass
class Record:
    """What a run has done so far, for its report.

    Attributes:
        actions: Every action started or skipped, in the order it started.
        collisions: Per colliding geom pair, its line (first time, geoms, depth).
        executed: Per object, its steps as executed.
        last_end: Per object, when its last action ended [s].
        arcs: Per object, its arcs as executed, transfers and displacements, in the order
            they ended (:attr:`RunReport.arcs`).
        failures: The motions that failed at least once, by kind.
    """

    actions: list[ExecutedAction] = field(default_factory=list)
    collisions: dict[tuple[str, str], str] = field(default_factory=dict)
    executed: dict[str, list[Step]] = field(default_factory=dict)
    last_end: dict[str, float] = field(default_factory=dict)
    arcs: dict[str, list[Step]] = field(default_factory=dict)
    failures: list[MotionFailure] = field(default_factory=list)

    def arc(self, obj: str, step: Step) -> None:
        """Arc ``step`` of ``obj`` was executed (its executed start and end [s])."""
        self.arcs.setdefault(obj, []).append(step)

    def report(
        self,
        scene: Scene,
        domain: Domain,
        world: World,
        plan: Plan | None,
        names: Sequence[str],
        state: Mapping[str, State],
        failed: Mapping[str, str],
        *,
        steps: int,
        parking: Sequence[ParkingMove],
        replans: Sequence[Replan],
    ) -> RunReport:
        """The report of objects ``names`` (in ``state``; ``failed``: why their handling
        ended early) as the run stands in ``world``, of ``plan`` (None: single steps)."""
        results: dict[str, ObjectResult] = {}
        planned: list = []
        executed: list = []
        for name in names:
            initial = domain.object(name).initial.ee
            if plan is not None:
                planned += holds_of(initial, name, plan.object(name).steps)
            executed += holds_of(initial, name, self.executed.get(name, []))
            pose = world.object_pose(name)
            goal = goal_pose(scene, name)
            dp, da = pose.distance_to(goal), pose.angle_to(goal)
            complete = name not in failed and state[name] == domain.object(name).goal
            ok = complete and dp <= POS_TOLERANCE and da <= ROT_TOLERANCE
            failure = failed.get(name, "")
            if complete and not ok:
                failure = f"off its goal by {dp * 1000:.1f} mm, {math.degrees(da):.1f} deg"
            elif not complete and not failure:
                failure = f"not at its goal (in {state[name]})"
            results[name] = ObjectResult(
                name, ok, pose, dp, da, self.last_end.get(name) if complete else None, failure
            )
        delivered = tuple(n for n, r in results.items() if r.delivered)
        undelivered = tuple(n for n, r in results.items() if not r.delivered)
        times = [r.delivered_at for r in results.values() if r.delivered_at is not None]
        pl, ex = intervals(planned), intervals(executed)
        return RunReport(
            executed_makespan=max(times, default=0.0),
            objects=results,
            planned_occupation={ee: tuple(pl.get(ee, ())) for ee in scene.end_effectors},
            executed_occupation={ee: tuple(ex.get(ee, ())) for ee in scene.end_effectors},
            collisions=tuple(self.collisions.values()),
            delivered=delivered,
            undelivered=undelivered,
            steps=steps,
            parking=tuple(parking),
            replans=tuple(replans),
            actions=tuple(self.actions),
            mode=world.mode,
            arcs={n: tuple(self.arcs.get(n, ())) for n in names},
            failures=tuple(self.failures),
        )
