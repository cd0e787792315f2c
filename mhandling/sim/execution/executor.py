"""The executor's loop: plans (the paper's section V) or single steps run in a world.

:class:`Executor` runs a plan's merged commands χ (:meth:`Executor.execute`,
:func:`execute_kinematic`) or single steps (:meth:`Executor.start_step`) in a
:class:`~mhandling.sim.worlds.protocol.World`. Its parts: :mod:`~mhandling.sim.execution.dispatch`,
:mod:`~mhandling.sim.execution.traffic`, :mod:`~mhandling.sim.execution.replan`,
:mod:`~mhandling.sim.execution.report` and :class:`~mhandling.sim.collision.ContactRule`.
Times in seconds, lengths in metres, angles in radians. See docs/execution.md.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import replace
from functools import partial

import mujoco

from mhandling.io.inputs import domain_of
from mhandling.options import TIME_TOL
from mhandling.planning.domain import Domain, State
from mhandling.plans.commands import step_actions, with_steps
from mhandling.plans.plan import ActionType, Plan, Step
from mhandling.sim.collision import PENETRATION, ContactRule
from mhandling.sim.execution.dispatch import Dispatcher
from mhandling.sim.execution.failures import (
    FailureInjector,
    FailureRule,
    arc_text,
    check_rules,
)
from mhandling.sim.execution.motions import Motions
from mhandling.sim.execution.progress import Progress
from mhandling.sim.execution.replan import DomainReplanner, Failure, Replanner, Replanning
from mhandling.sim.execution.report import (
    POS_TOLERANCE,
    ROT_TOLERANCE,
    ExecutedAction,
    Interval,
    MotionFailure,
    ObjectResult,
    ParkingMove,
    Record,
    Replan,
    RunReport,
    StepDone,
)
from mhandling.sim.execution.retries import (
    MOTION_RETRIES,
    OUT_OF_ORDER,
    PERSISTENT,
    TRANSIENT,
    attempts,
)
from mhandling.sim.execution.tasks import ExecutionError, Queued, Task
from mhandling.sim.execution.traffic import Traffic
from mhandling.sim.grasp.checker import KinematicChecker
from mhandling.sim.grasp.conversion import StepConversion, convert_step
from mhandling.sim.grasp.poses import grasp_point
from mhandling.sim.motion.errors import MotionError
from mhandling.sim.scene.builder import Scene, geom_entity
from mhandling.sim.worlds.kinematic import KinematicWorld
from mhandling.sim.worlds.protocol import World

#: the executor's names, with those of its parts that the old path ``mhandling.sim.execute``
#: offered
__all__ = [
    "PENETRATION",
    "POS_TOLERANCE",
    "ROT_TOLERANCE",
    "WAIT_LIMIT",
    "ExecutedAction",
    "ExecutionError",
    "Executor",
    "Interval",
    "MotionFailure",
    "ObjectResult",
    "ParkingMove",
    "Replan",
    "RunReport",
    "StepDone",
    "execute_kinematic",
]

#: handling time [s] of a grasp or ungrasp between end-effectors that have none (the
#: scenario's handling times; not the arc's duration, which may include the giver's retreat)
DEFAULT_HANDLING = 1.0
#: a move whose goal is taken by a robot or an object that will move away waits, trying again
#: every WAIT_STEP [s] ...
WAIT_STEP = 0.5
#: ... for at most this long [s] before it fails
WAIT_LIMIT = 120.0


class Executor:
    """Executes commands or single steps in a scene (see docs/execution.md).

    Args:
        scene: The scene.
        dt: Control step [s].
        seed: Seed of the motion planners and of injected failures.
        world: How the scene's state changes (default: a :class:`KinematicWorld` at home).
        failures: Failure rules to inject.
        replan: Replan after a failed motion (plans executed with :meth:`execute` only).
        planner: The time-varying planner used to replan.
        dispatch: ``"timeline"`` (each action starts once its plan predecessors are done:
            its end-effector's previous action, its object's previous ones, its transfer
            partner in place), ``"commands"`` (the paper's rule: a command starts once every
            earlier one has started) or ``"dependencies"`` (each command is split into its
            independent parts, hand-overs that share no end-effector and no object, and a part
            waits only for the earlier parts that share one with it); see
            :mod:`~mhandling.sim.execution.dispatch`.
        checker: The kinematic checker of the scene, used to replan and to convert steps (its
            cache holds the conversions of planning; default: a new one to replan, steps
            converted without a cache).
        progress: Called as ``progress(t, text)`` when an action starts, is skipped or fails,
            a robot gives way, a collision is seen, a replan is made.
        on_step: Called as ``on_step(t, data)`` at ``t = 0`` and after every control step with
            positions computed (to record a video); it must not change ``data``.
        domain: The planning domain of the scene's scenario (default: built from it).
        replanner: How Algorithm 2 plans again (default: a
            :class:`~mhandling.sim.execution.replan.DomainReplanner` with ``planner`` and
            ``checker``).
    """

    def __init__(
        self,
        scene: Scene,
        *,
        dt: float = 0.02,
        seed: int = 0,
        world: World | None = None,
        failures: Iterable[FailureRule] = (),
        replan: bool = True,
        planner: str = "sipp",
        dispatch: str = "timeline",
        checker: KinematicChecker | None = None,
        progress: Callable[[float, str], None] | None = None,
        on_step: Callable[[float, mujoco.MjData], None] | None = None,
        domain: Domain | None = None,
        replanner: Replanner | None = None,
    ) -> None:
        self.scene = scene
        self.dt = dt
        self.seed = seed
        self.world: World = (
            world if world is not None else KinematicWorld(scene, scene.data_at_home())
        )
        self.planner = planner
        arms = {e for e, info in scene.end_effectors.items() if info.active}
        self.dispatcher = Dispatcher(dispatch, scene.end_effectors, arms)
        self.progress = progress
        self.on_step = on_step
        self.domain = domain if domain is not None else domain_of(scene.scenario)
        # the conversion of a step: the given checker's (its cache holds those of planning)
        convert: Callable[[str, Step], StepConversion] = (
            checker.convert if checker is not None else partial(convert_step, scene)
        )
        if replanner is None:
            replanner = DomainReplanner(scene, planner, checker)
        self.replanner: Replanner = replanner
        self.replanning = Replanning(self.domain, replanner, enabled=replan)
        rules = tuple(failures)
        check_rules(rules, self.domain)
        self.injector = FailureInjector(rules, seed)
        self.t = 0.0
        self.nsteps = 0
        #: where things are, in the planner's terms
        self.where = Progress.start(self.domain, convert)
        # what runs and what waits
        self.running: dict[str, Task] = {}
        self.retry_at: dict[str, float] = {}  #: a blocked move tries again then [s]
        self.wait_since: dict[str, float] = {}  #: since when a blocked move waits [s]
        self.retrying: dict[str, list[str]] = {}  #: a move's failed attempts so far
        self.finished: list[StepDone] = []
        # the record
        self.record = Record()
        self.traffic = Traffic(self)
        self.motions = Motions(self)
        self.contact_rule = ContactRule(scene)
        self.plan: Plan | None = None
        entries = {o.name: o for o in scene.scenario.objects}
        for obj in scene.objects:
            self.world.attach(obj, entries[obj].initial.ee, self.world.object_pose(obj))
        self.world.forward()
        if on_step is not None:
            on_step(0.0, self.world.data)

    # ---- public

    @property
    def data(self) -> mujoco.MjData:
        return self.world.data

    @property
    def dispatch(self) -> str:
        """How commands are dispatched (:class:`~mhandling.options.Dispatch`)."""
        return self.dispatcher.rule

    @property
    def queues(self) -> dict[str, deque[Queued]]:
        """Per end-effector, its dispatched actions in order."""
        return self.dispatcher.queues

    @property
    def moving(self) -> set[str]:
        """The end-effectors moving at the last dispatch."""
        return self.dispatcher.moving

    def execute(self, plan: Plan) -> RunReport:
        """Run ``plan``'s commands to the end and report (the object of ``plan.commands``)."""
        plan = with_steps(self.domain, plan)
        self.plan = plan
        for op in plan.planned:
            self.where.adopt(op.name, list(op.steps))
        self.dispatcher.add_plan(plan.commands, None)
        horizon = 10.0 * max(plan.makespan, 1.0) + 600.0
        while self._settle():
            if self.t > horizon:
                for task in self.running.values():
                    if not task.parking:
                        self.failed.setdefault(task.action.object, f"{task.action} did not end")
                break
            self._advance()
        self.world.settle(self.dt)  # physics: objects come to rest first
        return self.report()

    def start_step(self, obj: str, step: Step) -> None:
        """Start ``step`` of ``obj`` now: its approach moves, then its transfer (or its loaded
        move). Its end is reported by :meth:`run_until_step_done`.

        Raises:
            ExecutionError: The step does not leave the object's current state, or an
                end-effector it needs is busy.
        """
        if self.state.get(obj) != step.source:
            raise ExecutionError(
                f"{obj} is in state {self.state.get(obj)}, not {step.source}: cannot start "
                f"{step.source} -> {step.target}"
            )
        steps = self.steps.setdefault(obj, [])
        k = len(steps)
        timed = replace(step, start=self.t, end=self.t + (step.end - step.start))
        cmds = [c for c in step_actions(self.domain, obj, [*steps, timed], k, alone=True) if c]
        busy = sorted({a.ee for c in cmds for a in c} & self._busy())
        if busy:
            raise ExecutionError(f"{obj}: {', '.join(busy)} busy at {self.t:.2f} s")
        steps.append(timed)
        self.progress_k[obj] = k
        self.dispatcher.add_step(cmds)
        self._settle_instant()

    def run_until_step_done(self, until: float = math.inf) -> list[StepDone]:
        """Simulate until at least one started step has ended (or nothing runs, or ``until``
        [s]); return the steps that ended, in the order they did."""
        while not self.finished and (self.running or self._waiting()) and self.t < until:
            self._advance()
            self._settle_instant()
        idle = not (self.finished or self.running or self._waiting())
        if idle and self.t < until < math.inf:
            self.t = until  # nothing runs: the clock goes on to ``until``
        out, self.finished = self.finished, []
        return out

    def busy(self) -> set[str]:
        """The end-effectors with an action running, queued or dispatched."""
        return self._busy()

    def report(self) -> RunReport:
        """The run's report as it stands."""
        self.world.forward()  # poses as the last releases left them (a release only sets qpos)
        names = [o.name for o in self.plan.planned] if self.plan is not None else list(self.steps)
        return self.record.report(
            self.scene,
            self.domain,
            self.world,
            self.plan,
            names,
            self.state,
            self.failed,
            steps=self.nsteps,
            parking=self.traffic.parking,
            replans=self.replans,
        )

    @property
    def state(self) -> dict[str, State]:
        """Per object, its state."""
        return self.where.state

    @property
    def ee_ws(self) -> dict[str, str | None]:
        """Per end-effector, the workspace it last went to."""
        return self.where.ee_ws

    @property
    def steps(self) -> dict[str, list[Step]]:
        """Per object, the steps being executed."""
        return self.where.steps

    @property
    def progress_k(self) -> dict[str, int]:
        """Per object, the index of its first step not done."""
        return self.where.progress_k

    @property
    def failed(self) -> dict[str, str]:
        """Per object whose handling ended early, why."""
        return self.where.failed

    @property
    def actions(self) -> list[ExecutedAction]:
        """Every action started or skipped so far."""
        return self.record.actions

    @property
    def collisions(self) -> dict[tuple[str, str], str]:
        """Per colliding geom pair, its line."""
        return self.record.collisions

    @property
    def executed(self) -> dict[str, list[Step]]:
        """Per object, its steps as executed."""
        return self.record.executed

    @property
    def last_end(self) -> dict[str, float]:
        """Per object, when its last action ended [s]."""
        return self.record.last_end

    def busy_until(self, ee: str) -> float:
        """When ``ee``'s running action ends [s] (now when it is free; queued ones not
        counted)."""
        task = self.running.get(ee)
        return self.t if task is None else task.end

    # ---- the loop

    def _say(self, text: str) -> None:
        if self.progress is not None:
            self.progress(self.t, text)

    def _busy(self) -> set[str]:
        return set(self.running) | self.dispatcher.busy()

    def _handled(self) -> set[str]:
        """The objects with an action running, queued or dispatched."""
        return {task.action.object for task in self.running.values()} | self.dispatcher.objects()

    def _waiting(self) -> bool:
        return self.dispatcher.waiting() or self.replanning.pending is not None

    def _settle(self) -> bool:
        """Settle this instant; whether anything is left to do."""
        self._settle_instant()
        return bool(self.running) or self._waiting()

    def _settle_instant(self) -> None:
        """Finish what is done, replan, dispatch and start what may start, until nothing
        changes at this instant."""
        changed = True
        blocked: set[str] = set()  # moves that found their goal taken at this instant
        while changed:
            changed = False
            for ee, task in list(self.running.items()):
                if task.end <= self.t + TIME_TOL:
                    del self.running[ee]
                    self._finish(task)
                    changed = True
            if self.replanning.pending is not None and not self.running:
                self._replan()
                changed = True
            if self.replanning.pending is None:
                changed |= self.dispatcher.dispatch(self.running)
            order = sorted(self.queues, key=lambda e: self.scene.end_effectors[e].active)
            for ee in order:  # mobile robots and pallets first, arms after
                q = self.queues[ee]
                if ee in self.running or not q or self._waits(q[0]):
                    continue
                if self.replanning.pending is not None and not self._completes_transfer(q[0]):
                    continue
                if self.retry_at.get(ee, -1.0) > self.t + TIME_TOL:
                    continue
                item = q.popleft()
                started = self._start(item)
                if started is None:  # its goal is taken for now: try again later
                    q.appendleft(item)
                    self.retry_at[ee] = self.t + WAIT_STEP
                    blocked.add(ee)
                    continue
                task = started
                self.running[ee] = task
                self._say(f"{'skip' if task.skipped else 'start'} {item.action}")
                changed = True
                # what just started may free the goals found taken (an arm lifting an object
                # off a tray): those moves try again at once
                for other in blocked - {ee}:
                    self.retry_at.pop(other, None)
                blocked.clear()
            for ee in order:  # an idle mobile robot drives near its next goal, if taken
                if not self.scene.end_effectors[ee].active and self.traffic.stage(ee):
                    changed = True

    def _completes_transfer(self, item: Queued) -> bool:
        """Whether ``item`` is the other half of a transfer already started (it must start
        even while a failure waits for the line to stop)."""
        a = item.action
        if a.type is ActionType.MOVE:
            return False
        return (a.object, item.k) in self.where.transfer_times

    def _advance(self) -> None:
        """One control step: joints along their trajectories, the world steps, contacts."""
        self.t += self.dt
        self.nsteps += 1
        for task in list(self.running.values()):
            retreats = task.delay > 0 and task.action.type is ActionType.UNGRASP
            if retreats and self.t >= task.start + task.delay - TIME_TOL:  # the arm draws back
                self._transfer(task, task.start + task.delay)
        for task in self.running.values():
            if task.traj is not None:
                s = self.t - task.start - task.delay
                self.world.set_joints(task.qadr, task.traj.sample(s), task.traj.velocity(s))
        self.world.step(self.dt)
        if self.on_step is not None:
            self.on_step(self.t, self.world.data)
        self._check_contacts()

    def _check_contacts(self) -> None:
        model = self.scene.model
        busy = {ee: task.action.object for ee, task in self.running.items()}
        holder_of = self.world.holder_of
        for g1, g2, dist in self.world.step_contacts():
            ea, eb = geom_entity(model, g1), geom_entity(model, g2)
            if ea == eb or not self.contact_rule.counts(ea, eb, (g1, g2), holder_of, busy):
                continue
            ga = model.geom(g1).name or f"geom{g1}"
            gb = model.geom(g2).name or f"geom{g2}"
            pair = (min(ga, gb), max(ga, gb))
            if pair not in self.collisions:
                self.collisions[pair] = (
                    f"t={self.t:.2f} s: {pair[0]} - {pair[1]} ({-dist * 1000:.1f} mm)"
                )
                self._say(f"collision {self.collisions[pair]}")

    # ---- steps and actions

    def _conv(self, obj: str, k: int) -> StepConversion:
        return self.where.conversion(obj, k)

    def _waits(self, item: Queued) -> bool:
        """Whether ``item`` must wait: for the end of its object's previous transfer (the
        giver's retreat included), or, an arm's move, for its transfer partner (a pallet or a
        mobile robot whose move cannot be checked in time against it:
        :meth:`Traffic.partner_drive <mhandling.sim.execution.traffic.Traffic.partner_drive>`)
        to finish its move into place, or to start it when it is next in the partner's
        queue (once a pallet's move runs, the arm starts to arrive with it:
        :meth:`Traffic.meet_pallet <mhandling.sim.execution.traffic.Traffic.meet_pallet>`)."""
        a = item.action
        if a.object in self.failed:
            return False
        k = item.k
        for task in self.running.values():
            b = task.action
            if b.object == a.object and b.type is not ActionType.MOVE and task.step_index != k:
                return True
        if a.type is not ActionType.MOVE:
            return False
        if not self.scene.end_effectors[a.ee].active:
            return False
        if self.traffic.arm_in_the_way(a, k):
            return True
        step = self.steps[a.object][k]
        if not step.is_transition:
            return False
        partner = step.target.ee if step.source.ee == a.ee else step.source.ee
        other = self.running.get(partner)
        if other is not None and other.action.type is ActionType.MOVE and other.traj is not None:
            # a mobile robot driving in to this hand-over: the arm moves in on time, checked
            return self.traffic.partner_drive(a, k) is None
        # the partner has yet to bring the object in (its move waits): so does the arm
        if self.scene.end_effectors[partner].active:
            return False
        queued = self.queues.get(partner)
        head = queued[0].action if queued else None
        if head is not None and head.type is ActionType.MOVE and head.object == a.object:
            return True
        return self.dispatcher.brings(partner, a.object, k)  # timeline: not dispatched yet

    def _start(self, item: Queued) -> Task | None:
        """Start ``item`` now; None when it is a move whose goal is taken by something that
        will move away (it waits, see
        :meth:`Motions.blocked <mhandling.sim.execution.motions.Motions.blocked>`)."""
        a, t = item.action, self.t
        if a.object in self.failed:
            return self._skipped(item)
        k = -1
        try:
            k = item.k
            step = self.steps[a.object][k]
            if a.type is not ActionType.MOVE:
                arm = self.scene.end_effectors[a.ee].active
                if a.type is ActionType.GRASP and arm:  # the physics world's reach
                    point = grasp_point(self.scene, a.object, step.target.grasp)
                    self.world.check_grasp(a.object, a.ee, point)
                dur = self.scene.scenario.handling_time(step.source.ee, step.target.ee)
                dur = dur if dur > 0 else DEFAULT_HANDLING
                self.where.transfer_times.setdefault((a.object, k), []).append(t)
                task = Task(a, k, t, dur, direct=item.direct)
                if a.type is ActionType.UNGRASP and self.scene.end_effectors[a.ee].active:
                    self.motions.add_retreat(task)
                return task
            return self._start_move(item, k, step)
        except MotionError as e:  # not a motion: a grasp out of reach, persistent at once
            self.wait_since.pop(a.ee, None)
            if k < 0:
                self._fail(item, k, str(e), None)
            else:
                self.retrying.setdefault(a.ee, []).append(str(e))
                self._failure(item, k, PERSISTENT, None)
            return self._skipped(item)

    def _start_move(self, item: Queued, k: int, step: Step) -> Task | None:
        """Start move ``item`` (of step ``k``, ``step``) now, retrying a failed motion
        (:mod:`~mhandling.sim.execution.retries`); None when its goal is taken for now (it
        waits). Every failed attempt is recorded: a transient failure when a retry worked,
        else the move fails (persistent, or out of order) and is replanned."""
        a, t = item.action, self.t
        causes = self.retrying.setdefault(a.ee, [])
        rule: FailureRule | None = None
        for attempt in attempts(self.seed):
            fired = None if a.ee in self.wait_since else self.injector.check(a, step, t)
            if fired is not None:
                rule = fired
                causes.append(f"injected failure ({fired})")
                if fired.breaks_ee:
                    self._failure(item, k, OUT_OF_ORDER, rule)
                    return self._skipped(item)
                continue
            try:
                task = self.motions.start_move(a, k, step, t, attempt)
            except MotionError as e:
                since = self.wait_since.setdefault(a.ee, t)
                if self.motions.blocked(e, a) and t - since < WAIT_LIMIT:
                    if since == t:
                        self._say(f"wait {a}: {e}")
                    return None
                self.wait_since.pop(a.ee, None)
                causes.append(str(e))
                if attempt.index < MOTION_RETRIES:
                    self._say(f"retry {a}: {e}")
                continue
            self.wait_since.pop(a.ee, None)
            if causes:
                self._failure(item, k, TRANSIENT, None)
            self.retrying.pop(a.ee, None)
            task.direct = item.direct
            return task
        self._failure(item, k, PERSISTENT, rule)
        return self._skipped(item)

    def _failure(self, item: Queued, k: int, kind: str, rule: FailureRule | None) -> None:
        """Record the failed attempts of ``item``'s motion as a failure of ``kind``; a
        persistent or out-of-order one fails the move (:meth:`_fail`)."""
        a = item.action
        causes = tuple(self.retrying.pop(a.ee, []))
        step = self.steps[a.object][k]
        failure = MotionFailure(self.t, a.ee, a.object, arc_text(step), kind, causes)
        self.record.failures.append(failure)
        self._say(str(failure))
        if kind != TRANSIENT:
            self._fail(item, k, causes[-1], rule, kind)

    def _skipped(self, item: Queued) -> Task:
        self.actions.append(ExecutedAction(item.action, self.t, self.t, skipped=True))
        return Task(item.action, -1, self.t, 0.0, skipped=True)

    def _fail(
        self,
        item: Queued,
        k: int,
        reason: str,
        rule: FailureRule | None,
        kind: str = PERSISTENT,
    ) -> None:
        """A motion of ``item`` failed (``kind``: persistent or out of order): replan (plans),
        report the step (single steps), or end the object's handling."""
        a = item.action
        text = f"{a} at {self.t:.2f} s: {reason}"
        self._say(f"fail {text}")
        if item.direct:  # a single step: its other actions are dropped
            self.dispatcher.drop_step(a.object, item.k)
            step = self.steps[a.object][item.k]
            self.finished.append(StepDone(a.object, replace(step, end=self.t), False, text))
            return
        if k < 0 or not self.replanning.note(
            Failure(a.object, self.steps[a.object][k], text, rule, kind)
        ):
            self.failed[a.object] = text

    # ---- ends of actions

    def _finish(self, task: Task) -> None:
        if task.parking or task.skipped:
            return
        a, k = task.action, task.step_index
        self.actions.append(ExecutedAction(a, task.start, task.end))
        self.last_end[a.object] = task.end
        steps = self.steps[a.object]
        if a.type is ActionType.MOVE:
            self.ee_ws[a.ee] = a.workspace
            if not a.loaded or self.state[a.object].ee != a.ee:
                return
            step = steps[k]
            if not step.is_transition:  # a displacement of its own
                self.record.arc(a.object, replace(step, start=task.start, end=task.end))
                self._complete(a.object, k, task.end, task.direct)
            elif k > 0:  # the approach with the object: the displacement before it is done
                before = steps[k - 1]
                if not before.is_transition and before.target.workspace == a.workspace:
                    self.record.arc(a.object, replace(before, start=task.start, end=task.end))
                    self.state[a.object] = before.target
                    self.progress_k[a.object] = max(self.progress_k[a.object], k)
            return
        self.where.transfer_times[(a.object, k)].append(task.end)
        self._transfer(task, task.end)

    def _transfer(self, task: Task, end: float) -> None:
        """The object of transfer action ``task`` changes holder at ``end`` [s] (once per
        transfer): when its first action ends, or when a releasing arm's handling time is
        over and its retreat begins (the object stays behind)."""
        a, k = task.action, task.step_index
        key = (a.object, k)
        if key in self.where.done_transfer:
            return
        self.where.done_transfer.add(key)
        step = self.steps[a.object][k]
        taker = step.target.ee
        if self.scene.end_effectors[taker].active:
            self.world.attach(a.object, taker, self.world.object_pose(a.object))
        else:
            conv = self._conv(a.object, k)
            pose = conv.object_pose if conv.object_pose is not None else None
            self.world.attach(a.object, taker, pose or self.world.object_pose(a.object))
        start = min(self.where.transfer_times[key])
        self.executed.setdefault(a.object, []).append(replace(step, start=start, end=end))
        self.record.arc(a.object, replace(step, start=start, end=end))
        self._complete(a.object, k, end, task.direct)

    def _complete(self, obj: str, k: int, end: float, direct: bool) -> None:
        """Step ``k`` of ``obj`` has ended at ``end`` [s]; a single step is reported."""
        step = self.where.complete(obj, k)
        if direct:
            self.finished.append(StepDone(obj, replace(step, end=end), True))

    # ---- replanning

    @property
    def checker(self) -> KinematicChecker:
        """The kinematic checker of the default replanner."""
        if not isinstance(self.replanner, DomainReplanner):
            raise ExecutionError("the executor's replanner has no kinematic checker")
        return self.replanner.kinematic_checker()

    @property
    def replans(self) -> list[Replan]:
        return self.replanning.records

    def _replan(self) -> None:
        """Algorithm 2 (:mod:`mhandling.sim.execution.replan`); the new plan's commands
        replace the remaining ones."""
        rest = self.where.remaining(self.domain)
        outcome = self.replanning.replan(self.t, rest, self.state, self.ee_ws, self._say)
        plan = outcome.plan
        self.dispatcher.clear()
        self.where.restart()
        planned = {o.name: o for o in plan.planned} if plan is not None else {}
        for n in outcome.names:
            if n in planned:
                self.where.adopt(n, list(planned[n].steps))
            else:
                self.failed[n] = outcome.failed[n]
        if plan is not None:
            self.dispatcher.add_plan(plan.commands, set(planned))


# --------------------------------------------------------------------------- public


def execute_kinematic(
    scene: Scene,
    plan: Plan,
    *,
    dt: float = 0.02,
    seed: int = 0,
    failures: Iterable[FailureRule] = (),
    replan: bool = True,
    progress: Callable[[float, str], None] | None = None,
    on_step: Callable[[float, mujoco.MjData], None] | None = None,
    dispatch: str = "timeline",
) -> RunReport:
    """Execute ``plan``'s commands kinematically in ``scene`` (see docs/execution.md).

    Args:
        scene: The scene of the plan's scenario.
        plan: The plan (its ``commands`` are executed).
        dt: Control step [s].
        seed: Seed of the motion planners and of the injected failures.
        failures: Failures to inject.
        replan: Replan after a failed motion (else the object's handling ends there).
        progress: Called as ``progress(t, text)`` when an action starts or fails.
        on_step: Called as ``on_step(t, data)`` at ``t = 0`` and after every control step.
        dispatch: How actions start (:class:`~mhandling.options.Dispatch`).

    Returns:
        The :class:`RunReport`; an object that could not be delivered is listed undelivered
        with its last pose and the reason.
    """
    ex = Executor(
        scene,
        dt=dt,
        seed=seed,
        failures=failures,
        replan=replan,
        progress=progress,
        on_step=on_step,
        dispatch=dispatch,
    )
    return ex.execute(plan)
