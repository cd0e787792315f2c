"""The planner as expert policy of the handling environments.

:class:`ExpertPolicy` plans the whole queue of the current episode's factory with the
time-varying-graph planner (:func:`mhandling.planner.plan_domain`) when it first sees the
episode, then emits its plan: at each decision point the next step of an object whose planned
start has come, otherwise *wait*. It plans with ``timing="early"`` (every step at its earliest
start), whose steps all start at instants the environment stops at (ends of arcs, releases,
arrivals of free mobile end-effectors), so that in ``abstract`` mode the episode's makespan
equals the plan's makespan. Its ``predict`` has the signature of a stable-baselines3 policy.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from mhandling.plan import Plan

#: A planned start counts as due when the clock is within this many seconds of it.
DUE_TOL = 1e-6


class ExpertPolicy:
    """Emits the actions of the planner's plan for ``env``'s current episode.

    Args:
        env: A handling environment, wrapped or not (``env.unwrapped`` is used).
        planner: ``None`` for the environment's planner, else ``sipp`` or ``paper``.
    """

    def __init__(self, env: gym.Env[Any, Any], planner: str | None = None) -> None:
        self.env = env
        self.planner = planner
        self.plan: Plan | None = None
        self._episode: object = None
        self._steps: list[list[tuple[float, int]]] = []

    def _base(self) -> Any:
        return self.env.unwrapped

    def replan(self) -> Plan:
        """Plan the current episode's queue; return the plan."""
        from mhandling.planner import plan_domain

        base = self._base()
        plan = plan_domain(base.domain, self.planner or base.planner, timing="early")
        tb = base.tables
        steps: list[list[tuple[float, int]]] = []
        for i, op in enumerate(plan.objects):
            steps.append([(s.start, tb.arc_index[(i, s.source, s.target)]) for s in op.steps])
        self.plan, self._steps = plan, steps
        self._episode = (id(base), base.episode)
        return plan

    def action(self) -> int:
        """The expert's action in the environment's current state."""
        base = self._base()
        if self._episode != (id(base), base.episode):
            self.replan()
        core = base.core
        now = core.t + DUE_TOL
        best: tuple[float, int, int] | None = None
        for i, steps in enumerate(self._steps):
            k = int(core.n_steps[i])
            if core.moving[i] or k >= len(steps):
                continue
            start, action = steps[k]
            if start <= now and (best is None or (start, i) < best[:2]):
                best = (start, i, action)
        return base.wait_action if best is None else best[2]

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """``(action, state)`` like :meth:`stable_baselines3.common.policies.BasePolicy.predict`
        (the observation is not needed: the expert reads the environment's state)."""
        return np.array(self.action(), dtype=np.int64), state
