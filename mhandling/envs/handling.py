"""The handling environments: :class:`HandlingEnv` (a factory of any scenario: a bundled name, a
scenario YAML, a compiled database or a domain JSON file) and :class:`RandomFactoryEnv` (a new
generated line factory and queue at every reset), and the summaries of how episodes ended
(:data:`ENDS`, :func:`no_episode_finished`).

An environment checks its arguments, builds its spaces and steps the decision core
(:mod:`mhandling.envs.decision`) with a backend (:mod:`mhandling.envs.backends`); it renders
through :mod:`mhandling.envs.render`. Actions, observation, reward, episode end, ``info``,
modes and version history: docs/environments.md.
"""

from __future__ import annotations

import math
import os
from collections import Counter
from collections.abc import Mapping, Sequence
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle

from mhandling.envs.backends import Backend, KinematicBackend, make_backend
from mhandling.envs.decision import Bound, DecisionCore, Enumeration, Tables
from mhandling.envs.render import make_renderer
from mhandling.errors import EnvConfigError, InputError
from mhandling.options import QUEUE_PLANNERS, TIME_TOL, Durations, Mode, Planner, RenderMode
from mhandling.planning.domain import Domain

#: ``info["end"]`` of an episode's last step -> how a summary says it ("ended ...")
ENDS = {
    "delivered": "with every object delivered",
    "stuck": "stuck (no arc could start, nothing to wait for)",
    "time_limit": "at the time limit",
    "step_limit": "at the step limit",
}


def _check_number(name: str, value: object, *, low: float, integer: bool = False) -> None:
    kinds: tuple[type, ...] = (
        (int, np.integer) if integer else (int, float, np.integer, np.floating)
    )
    if isinstance(value, bool) or not isinstance(value, kinds):
        kind = "an integer" if integer else "a number"
        raise EnvConfigError(f"{name} must be {kind}, got {value!r}")
    number = float(value)  # type: ignore[arg-type]
    if not math.isfinite(number) or number < low:
        raise EnvConfigError(f"{name} must be at least {low:g}, got {value!r}")


OPTIONS = (
    "mode",
    "render_mode",
    "time_limit",
    "max_steps",
    "delivery_bonus",
    "invalid_penalty",
    "planner",
    "width",
    "height",
    "failures",
    "durations",
)


def _check_options(options: dict[str, Any]) -> None:
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise EnvConfigError(
            f"unknown argument(s) {', '.join(unknown)}; known: {', '.join(OPTIONS)}"
        )


class HandlingEnv(gym.Env[np.ndarray, np.int64], EzPickle):
    """A factory as a Gymnasium environment (its decision process: docs/environments.md).

    Args:
        scenario: Bundled scenario name or path of a scenario YAML, database or domain JSON.
        mode: ``abstract``, ``kinematic`` or ``physics``.
        render_mode: ``None``, ``rgb_array`` or ``human``.
        time_limit: Simulated time [s] after which the episode is truncated; default: ten times
            the last release plus the sum of every object's shortest path duration.
        max_steps: Decisions after which the episode is truncated; default
            ``200 * (n_objects + 1)``.
        delivery_bonus: Reward per delivered object.
        invalid_penalty: Cost of a refused action (non-negative).
        planner: Planner of the expert policy (``sipp`` or ``paper``).
        width, height: Size of ``rgb_array`` frames [pixels].
        failures: Failure rules injected into the motions (kinematic mode), written as for
            ``mhandling run --fail`` (``ee=M1,after=3``; :mod:`mhandling.sim.execution.failures`);
            their
            draws are seeded by ``reset(seed=...)``.
        durations: Where the arcs' durations come from (:class:`~mhandling.options.Durations`):
            ``"motion"`` (the timed motions of each arc in the scene, computed once per scene
            and cached; :mod:`mhandling.sim.durations`) or ``"nominal"`` (the scenario's).
            Default: ``"motion"`` in the kinematic and physics modes, ``"nominal"`` in the
            abstract mode (the committed results of the ``-v0`` ids).
    """

    #: the factory of every episode (a scenario's); None when each reset draws one
    _fixed: Bound | None = None

    metadata = {"render_modes": [str(m) for m in RenderMode], "render_fps": 4}  # noqa: RUF012 (Env API)

    def __init__(self, scenario: str = "two_arms_two_mobiles", **options: Any) -> None:
        EzPickle.__init__(self, scenario, **options)
        _check_options(options)
        if not isinstance(scenario, str | os.PathLike) or not str(scenario):
            raise EnvConfigError(f"scenario must be a scenario name or path, got {scenario!r}")
        from mhandling.io.inputs import load_input

        try:
            loaded = load_input(str(scenario))
        except InputError as exc:
            raise EnvConfigError(f"scenario: {exc}") from exc
        self.scenario = loaded.scenario
        self.source = loaded.source
        domain = loaded.domain
        self._configure(domain, Enumeration.of(domain), **options)
        if self.durations == Durations.MOTION:
            domain = self._motion_domain(domain)
        self._fixed = self.tables.bind(domain)

    # ---------------------------------------------------------------- set-up

    def _configure(
        self,
        domain: Domain,
        enumeration: Enumeration,
        *,
        mode: str = "abstract",
        render_mode: str | None = None,
        time_limit: float | None = None,
        max_steps: int | None = None,
        delivery_bonus: float = 10.0,
        invalid_penalty: float = 1.0,
        planner: str = "sipp",
        width: int = 480,
        height: int = 360,
        failures: tuple[str, ...] | list[str] = (),
        durations: str | None = None,
    ) -> None:
        """Check the arguments (those of :class:`HandlingEnv`) and build the spaces; raise
        :class:`EnvConfigError`."""
        Mode.parse(mode, EnvConfigError)
        if durations is None:
            durations = Durations.NOMINAL if mode == Mode.ABSTRACT else Durations.MOTION
        self.durations = Durations.parse(durations, EnvConfigError)
        if render_mode is not None:
            RenderMode.parse(render_mode, EnvConfigError)
        display = bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
        if render_mode == "human" and not display:
            raise EnvConfigError("render_mode 'human' needs a display (DISPLAY is not set)")
        # what this process can render (Gymnasium's checker tries every listed mode)
        self.metadata = {
            "render_modes": [str(m) for m in RenderMode] if display else ["rgb_array"],
            "render_fps": 4,
        }
        Planner.parse(planner, EnvConfigError, among=QUEUE_PLANNERS)
        if not domain.objects:
            raise EnvConfigError(f"{domain.scenario}: the scenario has no objects")
        if time_limit is None:
            time_limit = default_time_limit(domain)
        _check_number("time_limit", time_limit, low=0.0)
        if float(time_limit) <= 0.0:
            raise EnvConfigError(f"time_limit must be positive, got {time_limit!r}")
        if max_steps is None:
            max_steps = 200 * (len(domain.objects) + 1)
        _check_number("max_steps", max_steps, low=1, integer=True)
        _check_number("delivery_bonus", delivery_bonus, low=-math.inf)
        _check_number("invalid_penalty", invalid_penalty, low=0.0)
        for name, size in (("width", width), ("height", height)):
            _check_number(name, size, low=1, integer=True)
        self.mode = mode
        self.render_mode = render_mode
        self.time_limit = float(time_limit)
        self.max_steps = int(max_steps)
        self.delivery_bonus = float(delivery_bonus)
        self.invalid_penalty = float(invalid_penalty)
        self.planner = planner
        self.width, self.height = int(width), int(height)
        if isinstance(failures, str) or not all(isinstance(f, str) for f in failures):
            raise EnvConfigError(f"failures must be a list of rule strings, got {failures!r}")
        if failures and mode == "abstract":
            raise EnvConfigError("failures are injected into motions: use mode 'kinematic'")
        self.failures = tuple(failures)
        self.enumeration = enumeration
        self.tables = Tables(enumeration)
        self.core = DecisionCore(self.tables)
        tb = self.tables
        self.wait_action = enumeration.wait_action
        self.n_actions = enumeration.n_actions
        self.action_space = spaces.Discrete(self.n_actions)
        n_obj, n_ee = tb.n_obj, tb.n_ee
        self._obs_dim = tb.n_states + 4 * n_obj + n_ee + 1
        self.observation_space = spaces.Box(0.0, 1.0, (self._obs_dim,), dtype=np.float32)
        self._o_obj = tb.n_states
        self._o_ee = tb.n_states + 4 * n_obj
        self.episode = 0
        self._steps = 0
        #: why ``step`` needs a reset first (no episode yet, or how it ended); None while running
        self._ended: str | None = "no episode has started"
        #: arcs failed since the last arc ended (untimed backends), each with why
        self._failed_arcs: dict[int, str] = {}
        self._n_delivered = 0
        self._renderer: Any = None
        self.backend: Backend = make_backend(
            mode,
            self.scenario,
            self.tables,
            failures=self.failures,
            source=self.source,
            durations=self.durations,
        )

    def _motion_domain(self, domain: Domain) -> Domain:
        """``domain`` with the motion durations of the scenario's scene, without the arcs the
        robots cannot realise (as the kinematic check would find): the backend's in the
        kinematic and physics modes, else computed (or read from the cache) here."""
        if isinstance(self.backend, KinematicBackend) and self.backend.motion is not None:
            return self.backend.motion.apply(domain, feasible=True)
        if self.scenario is None:
            raise EnvConfigError(
                f"durations 'motion' need a scenario with a scene; {self.source} has none"
            )
        from mhandling.sim.durations import scenario_motion_domain

        return scenario_motion_domain(self.scenario, domain, feasible=True)

    def _draw(self) -> Bound:
        """The factory of the next episode (a fixed one here)."""
        assert self._fixed is not None
        return self._fixed

    @property
    def domain(self) -> Domain:
        """The factory and queue of the current episode (before the first reset: the fixed
        factory of a scenario; a random factory has none yet)."""
        bound = self.core.bound or self._fixed
        if bound is None:
            raise gym.error.ResetNeeded("call reset() first: the factory is drawn at reset")
        return bound.domain

    # ---------------------------------------------------------------- Gymnasium API

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        bound = self._draw()
        self.core.reset(bound)
        self.backend.reset(bound, int(self.np_random.integers(2**31)))
        self.episode += 1
        self._steps = 0
        self._ended = None
        self._failed_arcs = {}
        self._n_delivered = int(self.core.delivered.sum())
        return self._observation(), self._info(False)

    def step(self, action: Any) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        if self._ended is not None:
            raise gym.error.ResetNeeded(f"{self._ended}: call reset() before step()")
        a = self._action_index(action)
        core = self.core
        self._steps += 1
        invalid = False
        reward = 0.0
        failed: list[str] = []
        if a == self.wait_action:
            if self.backend.timed:
                event = core.next_event()
                nxt = None if event == math.inf else min(event, self.time_limit)
            else:
                nxt = self._advance_backend(failed)
            if nxt is None:
                invalid = True
            else:
                reward = core.t - nxt
                delivered = core.advance(nxt)
                if delivered:
                    self._n_delivered += delivered
                    reward += self.delivery_bonus * delivered
        elif core.can_start(a) and not self._blocked(a) and a not in self._failed_arcs:
            core.start(a, self.backend.start(a, core.t))
        else:
            invalid = True
        if invalid:
            reward = -self.invalid_penalty
        terminated = core.makespan is not None
        stuck = False
        truncated = False
        if not terminated:
            if core.t >= self.time_limit - TIME_TOL or self._steps >= self.max_steps:
                truncated = True
            elif not self._wait_possible():
                stuck = not core.arc_mask().any()
                truncated = stuck
        info = self._info(invalid)
        if failed:
            info["failed"] = failed
        if terminated or truncated:
            if terminated:
                info["makespan"] = core.makespan
            info["timeline"] = core.timeline()
            info["stuck"] = stuck
            info["end"] = self._end(terminated, stuck)
            self._ended = f"the episode ended {ENDS[info['end']]} at t = {core.t:g} s"
            if not terminated and self._failed_arcs:
                info["failure"] = self._failure()
        if self.render_mode == "human":
            self.render()
        return self._observation(), reward, terminated, truncated, info

    def action_masks(self) -> np.ndarray:
        """Allowed actions now, one boolean per action (wait is last). Never all false: when
        nothing can happen wait stays allowed (and is refused)."""
        arcs = self.core.arc_mask()
        if not self.backend.timed:
            busy = self.backend.blocked()
            if busy:
                tb = self.tables
                ids = list(busy)
                arcs &= ~(np.isin(tb.act_src_ee, ids) | np.isin(tb.act_tgt_ee, ids))
            if self._failed_arcs:
                arcs[list(self._failed_arcs)] = False
        return np.append(arcs, self._wait_possible() or not arcs.any())

    def _wait_possible(self) -> bool:
        core = self.core
        if core.next_event() < math.inf:
            return True
        return not self.backend.timed and (bool(core.moving.any()) or bool(self.backend.blocked()))

    def _blocked(self, a: int) -> bool:
        if self.backend.timed:
            return False
        busy = self.backend.blocked()
        tb = self.tables
        return bool(busy) and bool({int(tb.act_src_ee[a]), int(tb.act_tgt_ee[a])} & busy)

    def _end(self, terminated: bool, stuck: bool) -> str:
        """Why the episode ends now (a key of :data:`ENDS`)."""
        if terminated:
            return "delivered"
        if stuck:
            return "stuck"
        return "time_limit" if self.core.t >= self.time_limit - TIME_TOL else "step_limit"

    def _failure(self) -> str:
        """The latest motion failure of the arcs masked since then, and how many others."""
        *_, latest = self._failed_arcs.values()
        more = len(self._failed_arcs) - 1
        return latest + (f" (and {more} other failed arc{'s' if more > 1 else ''})" if more else "")

    def _advance_backend(self, failed: list[str]) -> float | None:
        """Run an untimed backend to the next end of an arc (or event); the time reached, or
        None when nothing can happen. Failed arcs are undone and named in ``failed``."""
        core = self.core
        if not self._wait_possible():
            return None
        until = min(core.next_event(), self.time_limit)
        t, ended = self.backend.advance(until)
        if any(ok for _, _, ok, _ in ended):
            self._failed_arcs.clear()  # the scene changed: every arc may be tried again
        for i, end, ok, why in ended:
            if ok:
                core.set_end(i, end)
            else:
                _, src, tgt = self.enumeration.arcs[core.running[i]]
                text = f"{self.enumeration.objects[i]}: {src} -> {tgt}: {why}"
                self._failed_arcs[int(core.running[i])] = text
                failed.append(text)
                core.abort(i)
        return max(t, core.t)

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode at make")
            return None
        if self._renderer is None:
            self._renderer = make_renderer(self.scenario, self.tables, self.core)
        return self._renderer.render(self.render_mode, self.width, self.height)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self.backend.close()

    # ---------------------------------------------------------------- internals

    def _action_index(self, action: Any) -> int:
        if isinstance(action, int | np.integer) and not isinstance(action, bool):
            a = int(action)
        elif (
            isinstance(action, np.ndarray)
            and action.size == 1
            and np.issubdtype(action.dtype, np.integer)
        ):
            a = int(action.reshape(-1)[0])
        else:
            raise gym.error.InvalidAction(
                f"action {action!r} is not in {self.action_space} (an integer is expected)"
            )
        if not 0 <= a < self.n_actions:
            raise gym.error.InvalidAction(
                f"action {a} is outside the action space Discrete({self.n_actions})"
            )
        return a

    def _observation(self) -> np.ndarray:
        core = self.core
        b = core.bound
        assert b is not None
        scale = 1.0 / self.time_limit
        t = core.t
        obs = np.zeros(self._obs_dim, dtype=np.float32)
        obs[core.state] = 1.0
        n = self.tables.n_obj
        o = self._o_obj
        obs[o : o + n] = core.moving
        obs[o + n : o + 2 * n] = np.where(core.moving, (core.end - t) * scale, 0.0)
        obs[o + 2 * n : o + 3 * n] = core.delivered
        obs[o + 3 * n : o + 4 * n] = np.maximum(b.release - t, 0.0) * scale
        obs[self._o_ee : -1] = core.count / np.maximum(b.capacity, 1)
        obs[-1] = t * scale
        np.clip(obs, 0.0, 1.0, out=obs)
        return obs

    def _info(self, invalid: bool) -> dict[str, Any]:
        return {"time": self.core.t, "delivered": self._n_delivered, "invalid": invalid}

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None  # MuJoCo renderers and viewers do not pickle
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """The whole episode state comes back (not only the constructor arguments, as with
        :class:`EzPickle` alone), so a restored environment continues where it was."""
        self.__dict__.update(state)


class RandomFactoryEnv(HandlingEnv):
    """A new generated line factory and queue at every reset, drawn from the episode's seed.

    Args:
        n_arms: Arms along the line (1 to 20).
        n_mobiles: Mobile robots (0 to 20).
        n_objects: Objects in each queue (1 to 500).
        grasps_per_ee: Grasps of each end-effector (1 to 4).
        time_limit: Default ``20 * n_objects * (n_arms + 1)`` seconds.
        options: The other keyword arguments of :class:`HandlingEnv` (``mode``,
            ``render_mode``, ``max_steps``, ``delivery_bonus``, ...).
    """

    def __init__(
        self,
        n_arms: int = 2,
        n_mobiles: int = 1,
        n_objects: int = 3,
        grasps_per_ee: int = 2,
        *,
        time_limit: float | None = None,
        **options: Any,
    ) -> None:
        EzPickle.__init__(
            self, n_arms, n_mobiles, n_objects, grasps_per_ee, time_limit=time_limit, **options
        )
        _check_options(options)
        for name, value, lo, hi in (
            ("n_arms", n_arms, 1, 20),
            ("n_mobiles", n_mobiles, 0, 20),
            ("n_objects", n_objects, 1, 500),
            ("grasps_per_ee", grasps_per_ee, 1, 4),
        ):
            _check_number(name, value, low=lo, integer=True)
            if value > hi:
                raise EnvConfigError(f"{name} must be at most {hi}, got {value!r}")
        from mhandling.envs.random_factory import line_universe

        self.n_arms, self.n_mobiles = int(n_arms), int(n_mobiles)
        self.n_objects, self.grasps_per_ee = int(n_objects), int(grasps_per_ee)
        self.scenario = None
        self.source = f"RandomFactory({n_arms} arms, {n_mobiles} mobiles, {n_objects} objects)"
        universe = line_universe(self.n_arms, self.n_mobiles, self.n_objects, self.grasps_per_ee)
        if time_limit is None:
            time_limit = 20.0 * self.n_objects * (self.n_arms + 1)
        self._configure(universe, Enumeration.of(universe), time_limit=time_limit, **options)

    def _draw(self) -> Bound:
        from mhandling.planning.generate import line_factory

        seed = int(self.np_random.integers(2**31))
        domain = line_factory(
            self.n_arms, self.n_mobiles, self.n_objects, seed, grasps_per_ee=self.grasps_per_ee
        )
        return self.tables.bind(domain)


def episode_end(info: Mapping[str, Any]) -> tuple[str, str | None]:
    """``(info["end"], info.get("failure"))`` of an episode's last step; ``end`` is
    ``truncated by a wrapper`` when a wrapper ended the episode before the environment did."""
    return str(info.get("end", "truncated by a wrapper")), info.get("failure")


def no_episode_finished(ends: Sequence[str], failures: Sequence[str | None]) -> str | None:
    """Why no episode delivered every object, one line, or None when one did.

    ``ends`` and ``failures`` are the episodes' :func:`episode_end`. The ends are counted, the
    most common first, then the motion failure of the episodes that ended with one (the most
    common when they differ), e.g. ``no episode finished: 10 of 10 ended at the step limit;
    motion failed: object3: ...: injected failure (...)`` or ``no episode finished: 6 of 10
    ended at the time limit, 4 at the step limit; motion failed in 4 (3 different failures),
    e.g. object3: ...``.
    """
    if "delivered" in ends:
        return None
    phrases = [(n, ENDS.get(end, end)) for end, n in Counter(ends).most_common()]
    if not phrases:
        return "no episode finished"
    (n, first), *rest = phrases
    text = f"no episode finished: {n} of {len(ends)} ended {first}"
    text += "".join(f", {n} {phrase}" for n, phrase in rest)
    failed = Counter(f for f in failures if f)
    if failed:
        k = sum(failed.values())
        text += "; motion failed" + (f" in {k}" if k < len(ends) else "")
        text += f" ({len(failed)} different failures), e.g." if len(failed) > 1 else ":"
        text += f" {failed.most_common(1)[0][0]}"
    return text


def default_time_limit(domain: Domain) -> float:
    """Ten times the last release plus every object's static shortest path duration [s]
    (objects one after the other, with no waiting for end-effectors), at least 60 s."""
    from mhandling.planning.graph import SearchGraph

    total = max((o.release for o in domain.objects), default=0.0)
    for obj in domain.objects:
        cost = SearchGraph(obj).static_cost(obj.initial)
        if math.isfinite(cost):
            total += cost
    return max(60.0, 10.0 * total)
