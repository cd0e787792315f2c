"""The policies of the comparison, as action functions of one environment.

:func:`make_policy` turns a name or a folder into ``act(obs) -> action`` for one environment:

* ``expert``: the planner's plan (:class:`mhandling.policies.expert.ExpertPolicy`);
* ``random``: uniform over the allowed actions (the action mask), seeded;
* ``greedy``: the dispatch rule of :class:`GreedyDispatch`;
* a training run or saved policy folder (``config.yml`` and ``model.zip``, as written by
  :func:`mhandling.baselines.train.train`) or a model ``.zip`` beside its ``config.yml``: the
  learned model, deterministic; MaskablePPO and behaviour-cloned policies see the action mask,
  PPO and DQN do not (their invalid actions are refused and penalized by the environment).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

from mhandling.baselines.config import ALGOS, algo_class
from mhandling.errors import RunError

#: Policies known by name.
NAMED_POLICIES = ("expert", "random", "greedy")

Act = Callable[[np.ndarray], int]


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
        self._shorter = b.present & (h_tgt < h_src - 1e-9)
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


@dataclass(frozen=True)
class SavedPolicy:
    """A learned model on disk: its algorithm, folder and model file."""

    algo: str
    env: str
    folder: Path
    model: Path

    @property
    def masked(self) -> bool:
        """Whether the model reads the action mask (MaskablePPO and behaviour cloning)."""
        return self.algo in ("maskable_ppo", "bc")


def find_saved(path: str | Path) -> SavedPolicy:
    """The saved policy at ``path``: a folder with ``config.yml`` and ``model.zip`` (or only
    checkpoints, the newest taken), or a model ``.zip`` whose folder (or its parent) has the
    ``config.yml``. Raise :class:`RunError` when there is none."""
    p = Path(path)
    if not p.exists():
        raise RunError(
            f"{p}: no such run folder or policy (policies by name: {', '.join(NAMED_POLICIES)})"
        )
    if p.is_file():
        model = p
        folder = next(
            (d for d in (p.parent, p.parent.parent) if (d / "config.yml").is_file()), None
        )
        if folder is None:
            raise RunError(f"{p}: no config.yml beside the model (which algorithm is it?)")
    else:
        folder = p
        model = p / "model.zip"
        if not model.is_file():
            from mhandling.baselines.train import latest_checkpoint

            ckpt = latest_checkpoint(p)
            if ckpt is None:
                raise RunError(f"{p}: neither model.zip nor a checkpoint in this folder")
            model = ckpt[0]
    cfg_file = folder / "config.yml"
    if not cfg_file.is_file():
        raise RunError(f"{folder}: config.yml is missing (not a run or policy folder)")
    try:
        cfg = yaml.safe_load(cfg_file.read_text())
        algo, env = cfg["algo"], cfg["env"]
    except (yaml.YAMLError, TypeError, KeyError):
        raise RunError(f"{cfg_file}: not a run configuration (algo and env expected)") from None
    if algo not in ALGOS:
        raise RunError(f"{cfg_file}: unknown algorithm {algo!r}")
    return SavedPolicy(algo, env, folder, model)


def load_model(saved: SavedPolicy) -> Any:
    """The stable-baselines3 model of a saved policy (on the CPU)."""
    try:
        return algo_class(saved.algo).load(str(saved.model), device="cpu")
    except (ValueError, OSError, KeyError, RuntimeError) as exc:
        raise RunError(f"{saved.model}: cannot load the {saved.algo} model ({exc})") from None


def make_policy(spec: str | Path, env: gym.Env[Any, Any], seed: int = 0) -> Act:
    """The action function of policy ``spec`` (a name or a saved policy) in ``env``."""
    name = str(spec)
    if name in ("expert", "random"):
        from mhandling.policies.rollout import policy_fn

        return policy_fn(name, env, seed)
    if name == "greedy":
        greedy = GreedyDispatch(env)
        return lambda obs: greedy.action()
    saved = find_saved(spec)
    model = load_model(saved)
    return model_act(model, env, masked=saved.masked)


def model_act(model: Any, env: gym.Env[Any, Any], *, masked: bool) -> Act:
    """The deterministic action function of a stable-baselines3 ``model`` in ``env``."""
    base: Any = env.unwrapped
    expected = env.observation_space.shape
    if model.observation_space.shape != expected or model.action_space != env.action_space:
        raise RunError(
            f"the model's spaces ({model.observation_space.shape}, {model.action_space}) do not "
            f"fit this environment ({expected}, {env.action_space})"
        )
    if masked:
        return lambda obs: int(
            model.predict(obs, action_masks=base.action_masks(), deterministic=True)[0]
        )
    return lambda obs: int(model.predict(obs, deterministic=True)[0])
