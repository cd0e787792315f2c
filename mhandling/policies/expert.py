"""The planner as expert policy of the handling environments: :class:`ExpertPolicy` (public as
``mhandling.ExpertPolicy``).

It plans the episode's queue (:func:`mhandling.planning.planner.plan_domain`, with the scene's
kinematic check in the simulated modes) when it first sees the episode, then emits the plan's
steps in the order of their planned starts: in ``abstract`` mode each once its start has
come, in the simulated modes each as soon as the mask allows it. See
docs/environments.md#the-expert.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from mhandling.options import TIME_TOL
from mhandling.plans.plan import Plan

#: A planned start counts as due when the clock is within this many seconds of it.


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
        self._sequence: list[tuple[float, int, int, int]] = []  # (start, object, k, action)
        self._next = 0
        self._issued: tuple[int, float] | None = None  # last step emitted (kinematic) and when

    def _base(self) -> Any:
        return self.env.unwrapped

    def replan(self) -> Plan:
        """Plan the current episode's queue; return the plan."""
        from mhandling.planning.solve import solve

        base = self._base()
        plan = solve(
            base.domain,
            self.planner or base.planner,
            timing="early",
            checker=base.backend.checker(),
            annotate=False,
        )
        tb = base.tables
        sequence = []
        for i, op in enumerate(plan.objects):
            for k, s in enumerate(op.steps):
                sequence.append((s.start, i, k, tb.arc_index[(i, s.source, s.target)]))
        sequence.sort()
        self.plan, self._sequence, self._next = plan, sequence, 0
        self._episode = (id(base), base.episode)
        return plan

    def action(self) -> int:
        """The expert's action in the environment's current state."""
        base = self._base()
        if self._episode != (id(base), base.episode):
            self.replan()
        core = base.core
        seq = self._sequence
        # the first step neither done nor running (a running step may still fail)
        while self._next < len(seq) and seq[self._next][2] < core.n_steps[seq[self._next][1]]:
            self._next += 1
        p = self._next
        while p < len(seq) and seq[p][2] < core.n_steps[seq[p][1]] + core.moving[seq[p][1]]:
            p += 1
        if p == len(seq):
            return int(base.wait_action)
        start, i, k, action = seq[p]
        if core.moving[i] or k != core.n_steps[i]:
            return int(base.wait_action)
        if base.backend.timed:
            return action if start <= core.t + TIME_TOL else int(base.wait_action)
        if self._issued == (p, core.t) or not base.action_masks()[action]:
            return int(base.wait_action)  # not allowed, or failed at this instant: wait first
        self._issued = (p, core.t)
        return action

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
