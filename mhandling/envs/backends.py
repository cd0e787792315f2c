"""Execution backends of the handling environments: who says when a started arc ends.

* :class:`AbstractBackend` (mode ``abstract``, *timed*): each arc lasts its domain duration;
  no MuJoCo.
* :class:`KinematicBackend` (``kinematic``): each arc is one step of
  :class:`mhandling.sim.execution.executor.Executor`; its end is known when the simulation
  reaches it, a failed motion ends it at once; failure rules are seeded per episode.
* :class:`PhysicsBackend` (``physics``): the same in MuJoCo's dynamics.

A backend is given what it needs (scenario, tables, failure rules), not the environment.
See docs/environments.md#modes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Protocol

from mhandling.envs.decision import Bound, Tables
from mhandling.errors import EnvConfigError, ModeUnavailableError
from mhandling.options import TIME_TOL

if TYPE_CHECKING:
    from mhandling.io.scenario import Scenario


#: a mobile robot that could not move in (:meth:`KinematicBackend._move_in`) tries again
#: this long [s] after
MOVE_IN_RETRY = 0.5

#: ``(object index, action, end [s], ok, why not)`` of an arc that ended
Ended = tuple[int, int, float, bool, str]


class Backend(Protocol):
    """Runs the arcs that an environment starts."""

    mode: str
    timed: bool  #: whether :meth:`start` knows the end time

    def reset(self, bound: Bound, seed: int) -> None:
        """A new episode on factory ``bound``; ``seed`` seeds every random draw of the run."""

    def start(self, action: int, now: float) -> float:
        """Start arc action ``action`` at ``now`` [s]; return the time [s] it ends (``inf``
        when not known before it ends). Untimed backends also start an arc queued after its
        object's running one (:meth:`DecisionCore.queue_mask
        <mhandling.envs.decision.DecisionCore.queue_mask>`): its taker moves in now."""

    def drop(self, action: int) -> None:
        """Drop queued arc ``action`` (its object's running arc failed; untimed backends)."""

    def blocked(self) -> set[int]:
        """End-effector indices busy in the backend beyond the decision rules."""

    def advance(self, until: float) -> tuple[float, list[Ended]]:
        """Run until a started arc ends or ``until`` [s]; the time reached and what ended
        (untimed backends only)."""

    def checker(self) -> Any:
        """An arc checker for the planner (:func:`mhandling.planning.planner.plan_domain`), or
        None."""

    def close(self) -> None:
        """Release what the backend holds (simulations, viewers)."""


class AbstractBackend:
    """Durations are the arcs' estimates: the fast mode for learning."""

    mode = "abstract"
    timed = True

    def __init__(self) -> None:
        self._duration: list[float] = []

    def reset(self, bound: Bound, seed: int) -> None:
        self._duration = bound.duration.tolist()

    def start(self, action: int, now: float) -> float:
        return now + self._duration[action]

    def blocked(self) -> set[int]:
        return set()

    def drop(self, action: int) -> None:
        raise NotImplementedError("a timed backend queues no arcs")

    def advance(self, until: float) -> tuple[float, list[Ended]]:
        raise NotImplementedError("a timed backend knows its ends at start")

    def checker(self) -> Any:
        return None

    def close(self) -> None:
        pass


class KinematicBackend:
    """Arcs executed one by one in MuJoCo by :class:`mhandling.sim.execution.executor.Executor`.

    Args:
        scenario: The environment's scenario (its scene is built once); ``None`` (a domain
            file, a random factory) raises :class:`ModeUnavailableError`.
        tables: The environment's numbering of objects, end-effectors and arcs.
        failures: Failure rules (:mod:`mhandling.sim.execution.failures`) as strings.
        source: What the environment was made of, for messages.
        dt: Control step of the executor [s].
        durations: ``"motion"`` (default): :attr:`domain` has the motion durations of the
            scene (:mod:`mhandling.sim.durations`, cached); ``"nominal"``: the scenario's.
    """

    mode = "kinematic"
    timed = False

    def __init__(
        self,
        scenario: Scenario | None,
        tables: Tables,
        *,
        failures: Sequence[str] = (),
        source: str = "",
        dt: float = 0.02,
        durations: str = "motion",
    ) -> None:
        from mhandling.sim.scene.builder import build_scene

        if scenario is None:
            raise ModeUnavailableError(
                f"mode {self.mode!r} needs a scenario with a scene; {source} has none"
            )
        from mhandling.io.inputs import domain_of
        from mhandling.sim.execution.failures import FailureSpecError, check_rules, parse_rule

        self.tables = tables
        self.dt = dt
        #: the scenario's domain, compiled once (the executor of every episode gets it), with
        #: the ``durations`` asked for
        self.domain = domain_of(scenario)
        try:
            self.rules = tuple(parse_rule(text) for text in failures)
            check_rules(self.rules, self.domain)
        except FailureSpecError as exc:
            raise EnvConfigError(f"failures: {exc}") from exc
        self.scene = build_scene(scenario)
        self.executor: Any = None
        self._bound: Bound | None = None
        self._checker: Any = None
        #: the motion durations (None: nominal durations)
        self.motion: Any = None
        if durations == "motion":
            from mhandling.sim.durations import motion_durations

            self.motion = motion_durations(self.scene, self.domain, checker=self.checker())
            self.domain = self.motion.apply(self.domain)
        tb = tables
        self._ees = [{int(tb.act_src_ee[k]), int(tb.act_tgt_ee[k])} for k in range(tb.en.n_arcs)]
        ees = self.scene.end_effectors
        #: per mobile robot, the grasp transitions it takes an object in
        self._takes = {
            e: [k for k in range(tb.en.n_arcs) if tb.act_transition[k] and tb.act_tgt_ee[k] == i]
            for i, e in enumerate(tb.en.end_effectors)
            if e in ees and ees[e].kind == "mobile"
        }

    def reset(self, bound: Bound, seed: int) -> None:
        from mhandling.planning.graph import SearchGraph
        from mhandling.sim.execution.executor import Executor

        self._bound = bound
        self._refused: list[Ended] = []
        self._move_in_at: dict[str, float] = {}  #: a mobile robot's next try to move in [s]
        tb = self.tables
        graphs = [SearchGraph(o) for o in bound.domain.objects]
        #: per action, whether its arc lies on a shortest path of its object to its goal
        self._onward = [
            bool(bound.present[k])
            and float(bound.duration[k]) + graphs[i].static_cost(t)
            <= graphs[i].static_cost(s) + 1e-6
            for k, (i, s, t) in enumerate(tb.en.arcs)
        ]
        self.executor = Executor(
            self.scene,
            dt=self.dt,
            seed=seed,
            replan=False,
            failures=self.rules,
            world=self.world(),
            domain=self.domain,
        )

    def world(self) -> Any:
        """The executor's world (None: the kinematic one)."""
        return None

    def start(self, action: int, now: float) -> float:
        from mhandling.plans.plan import Step

        tb = self.tables
        assert self._bound is not None, "reset() first"
        i, source, target = tb.en.arcs[action]
        duration = float(self._bound.duration[action])
        from mhandling.sim.execution.tasks import ExecutionError

        obj = tb.en.objects[i]
        try:
            self.executor.start_step(obj, Step(source, target, now, now + duration))
        except ExecutionError as exc:
            if self.executor.state.get(obj) == source:
                raise
            # queued after a running step that has already failed (reported next): refused
            self._refused.append((i, action, now, False, str(exc)))
        self._move_in()
        return math.inf

    def _move_in(self) -> None:
        """Each idle, empty mobile robot with one workspace left where it takes objects on
        their way to their goals drives there at once (its empty travel right after it let
        go, as the decision process counts it, rule V3), by :meth:`Executor.move_in
        <mhandling.sim.execution.executor.Executor.move_in>`, planned as its approach for the
        first object left in the queue. An arc is on an object's way when it lies on a
        shortest path from its source state to the goal (:attr:`_onward`)."""
        from mhandling.plans.plan import Step

        ex, tb, b = self.executor, self.tables, self._bound
        assert b is not None
        left = [ex.state[name] != b.domain.objects[i].goal for i, name in enumerate(tb.en.objects)]
        for ee, takes in self._takes.items():
            if self._move_in_at.get(ee, -1.0) > ex.t + TIME_TOL or not ex.traffic.idle(ee):
                continue
            ks = [k for k in takes if self._onward[k] and left[tb.act_obj[k]]]
            if len({int(tb.act_ws[k]) for k in ks}) != 1:
                continue
            i, source, target = tb.en.arcs[ks[0]]
            if not ex.move_in(ee, tb.en.objects[i], Step(source, target, ex.t, ex.t)):
                self._move_in_at[ee] = ex.t + MOVE_IN_RETRY  # planned in vain: not at once

    def drop(self, action: int) -> None:
        i, source, target = self.tables.en.arcs[action]
        self.executor.drop_step(self.tables.en.objects[i], source, target)

    def blocked(self) -> set[int]:
        index = self.tables.ee_index
        return {index[ee] for ee in self.executor.busy() if ee in index}

    def action_blocked(self, action: int, busy: set[int]) -> bool:
        return bool(self._ees[action] & busy)

    def advance(self, until: float) -> tuple[float, list[Ended]]:
        ex = self.executor
        index = {name: i for i, name in enumerate(self.tables.en.objects)}
        # an end-effector busy outside the arcs (a releasing arm drawing back, a robot giving
        # way) frees at the end of its action: the clock stops there, for the masks change
        frees = [ex.busy_until(e) for e in ex.busy()]
        until = min([until, *(f for f in frees if f > ex.t)])
        done = ex.run_until_step_done(until)  # nothing running: the clock goes to ``until``
        self._move_in()
        arc = self.tables.arc_index
        refused, self._refused = self._refused, []
        return ex.t, [  # the refused after: dropped with the failed step they follow
            (
                index[d.object],
                arc[(index[d.object], d.step.source, d.step.target)],
                float(d.step.end),
                d.ok,
                d.failure,
            )
            for d in done
        ] + refused

    def checker(self) -> Any:
        if self._checker is None:
            from mhandling.sim.grasp.checker import make_checker

            self._checker = make_checker(self.scene)
        return self._checker

    def close(self) -> None:
        self.executor = None


class PhysicsBackend(KinematicBackend):
    """Arcs executed one by one by the executor in MuJoCo's dynamics."""

    mode = "physics"

    def world(self) -> Any:
        from mhandling.sim.worlds.physics import PhysicsWorld

        return PhysicsWorld(self.scene)


def make_backend(
    mode: str,
    scenario: Scenario | None,
    tables: Tables,
    *,
    failures: Sequence[str] = (),
    source: str = "",
    durations: str = "motion",
) -> Backend:
    """The backend of ``mode`` (arguments as for :class:`KinematicBackend`); raise
    :class:`ModeUnavailableError` for one not available."""
    if mode == "abstract":
        return AbstractBackend()
    if mode == "kinematic":
        return KinematicBackend(
            scenario, tables, failures=failures, source=source, durations=durations
        )
    if mode == "physics":
        return PhysicsBackend(
            scenario, tables, failures=failures, source=source, durations=durations
        )
    raise ModeUnavailableError(f"mode {mode!r} is not available")
