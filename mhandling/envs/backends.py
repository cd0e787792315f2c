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

if TYPE_CHECKING:
    from mhandling.io.scenario import Scenario


#: ``(object index, end [s], ok, why not)`` of an arc that ended
Ended = tuple[int, float, bool, str]


class Backend(Protocol):
    """Runs the arcs that an environment starts."""

    mode: str
    timed: bool  #: whether :meth:`start` knows the end time

    def reset(self, bound: Bound, seed: int) -> None:
        """A new episode on factory ``bound``; ``seed`` seeds every random draw of the run."""

    def start(self, action: int, now: float) -> float:
        """Start arc action ``action`` at ``now`` [s]; return the time [s] it ends (``inf``
        when not known before it ends)."""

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

    def reset(self, bound: Bound, seed: int) -> None:
        from mhandling.sim.execution.executor import Executor

        self._bound = bound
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
        self.executor.start_step(tb.en.objects[i], Step(source, target, now, now + duration))
        return math.inf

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
        return ex.t, [(index[d.object], float(d.step.end), d.ok, d.failure) for d in done]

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
