"""The greedy dispatch rule as a policy of the handling environments (:class:`GreedyDispatch`).

It starts, among the allowed arcs on a shortest path of their object, the one whose holder is
needed by the most undelivered objects; it never looks ahead in time.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np

from mhandling.options import TIME_TOL


class GreedyDispatch:
    """Dispatch rule: free the busiest end-effector soonest, along shortest paths.

    At each decision, the candidates are the allowed arcs on a static shortest path of their
    object to its goal (arc duration plus the target's static time to goal equals the source's;
    :class:`mhandling.planning.graph.SearchGraph`). Among them it starts the arc whose current
    holder
    (the end-effector that the object will leave) is the busiest, that is, lies on the
    remaining shortest paths of the most undelivered objects; ties go to the arc after which
    the object leaves that holder soonest (:meth:`SearchGraph.stay_time`), then to queue order.
    Without such a candidate it starts any allowed arc that shortens its object's time to goal;
    otherwise it waits. It never looks ahead in time, so it can block itself (an episode that
    gets stuck counts as a failure).
    """

    def __init__(self, env: gym.Env[Any, Any]) -> None:
        self.env = env
        self._episode: object = None

    def _prepare(self, base: Any) -> None:
        from mhandling.planning.graph import SearchGraph

        tb = base.tables
        domain = base.domain
        n_states = tb.n_states
        h = np.full(n_states, math.inf)
        stay = np.full(n_states, math.inf)
        path_ees = np.zeros((n_states, tb.n_ee), dtype=bool)
        for i, obj in enumerate(domain.objects):
            graph = SearchGraph(obj)
            for state, g in tb.state_index[i].items():
                h[g] = graph.static_cost(state)
                if state in graph.succ:
                    stay[g] = graph.stay_time(state)
                # the end-effectors of the static shortest path from this state
                s = state
                seen = 0
                while s != obj.goal and math.isfinite(graph.h.get(s, math.inf)) and seen < n_states:
                    path_ees[g, tb.ee_index[s.ee]] = True
                    arc = min(
                        graph.succ[s],
                        key=lambda a: (a.duration + graph.h.get(a.target, math.inf), str(a)),
                    )
                    s = arc.target
                    seen += 1
                path_ees[g, tb.ee_index[s.ee]] = True
        b = base.core.bound
        dur = b.duration
        h_src, h_tgt = h[tb.act_src], h[tb.act_tgt]
        self._shortest = b.present & np.isfinite(h_src) & np.isclose(dur + h_tgt, h_src)
        self._shorter = b.present & (h_tgt < h_src - TIME_TOL)
        self._stay = stay[tb.act_src]
        self._path_ees = path_ees
        self._episode = (id(base), base.episode)

    def action(self) -> int:
        base: Any = self.env.unwrapped
        if self._episode != (id(base), base.episode):
            self._prepare(base)
        core = base.core
        tb = base.tables
        mask = base.action_masks()
        arcs = mask[:-1]
        for pool in (arcs & self._shortest, arcs & self._shorter):
            cand = np.flatnonzero(pool)
            if cand.size:
                waiting = ~core.delivered
                demand = self._path_ees[core.state[waiting]].sum(axis=0)
                busy = demand[tb.act_src_ee[cand]]
                order = np.lexsort((tb.act_obj[cand], self._stay[cand], -busy))
                return int(cand[order[0]])
        if mask[-1]:
            return int(base.wait_action)
        return int(np.flatnonzero(mask)[0])
