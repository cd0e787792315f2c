"""The policies of the comparison by name or folder, and the saved stable-baselines3 models.

:func:`make_policy` turns a name or a folder into ``act(obs) -> action`` for one environment:

* ``expert``: the planner's plan (:class:`mhandling.policies.expert.ExpertPolicy`);
* ``random``: uniform over the allowed actions (:class:`mhandling.policies.random.RandomPolicy`);
* ``greedy``: the dispatch rule of :class:`mhandling.policies.greedy.GreedyDispatch`;
* a training run or saved policy folder (``config.yml`` and ``model.zip``, as written by
  :func:`mhandling.baselines.train.train`) or a model ``.zip`` beside its ``config.yml``: the
  learned model, deterministic; MaskablePPO and behaviour-cloned policies see the action mask,
  PPO and DQN do not (their invalid actions are refused and penalized by the environment).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from mhandling.baselines.config import ALGOS, algo_class, read_run_config
from mhandling.errors import BaselineConfigError, RunError
from mhandling.options import PolicyName
from mhandling.policies.greedy import GreedyDispatch

#: Policies known by name.

Act = Callable[[np.ndarray], int]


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
            f"{p}: no such run folder or policy (policies by name: {', '.join(PolicyName)})"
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
        cfg = read_run_config(folder)
        algo, env = cfg["algo"], cfg["env"]
    except (BaselineConfigError, KeyError):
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
