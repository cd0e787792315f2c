"""Behaviour cloning from the expert's demonstrations (``mhandling-demos/1`` folders,
:mod:`mhandling.policies.rollout`) into the policy of a MaskablePPO model.

The loss is the cross-entropy of the expert's action under the masked action distribution;
the clone saves, loads and predicts as a MaskablePPO model, which can fine-tune it. See
docs/baselines.md#the-policies.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mhandling.errors import RunError


@dataclass(frozen=True)
class Demonstrations:
    """Every decision of a set of demonstration episodes, stacked."""

    observations: np.ndarray  #: ``N x obs`` float32
    actions: np.ndarray  #: ``N`` int64
    masks: np.ndarray  #: ``N x n_actions`` bool

    def __len__(self) -> int:
        return len(self.actions)


def load_demonstrations(folder: str | Path) -> Demonstrations:
    """The decisions of the demonstration folder ``folder``."""
    from mhandling.errors import EnvConfigError
    from mhandling.policies.rollout import load_episodes

    try:
        episodes = list(load_episodes(folder))
    except (OSError, KeyError, ValueError, EnvConfigError) as exc:
        raise RunError(f"{folder}: not a readable demonstration folder ({exc})") from None
    if not episodes or not any(ep.steps for ep in episodes):
        raise RunError(f"{folder}: no demonstrated decisions")
    return Demonstrations(
        np.concatenate([ep.observations[:-1] for ep in episodes]).astype(np.float32),
        np.concatenate([ep.actions for ep in episodes]).astype(np.int64),
        np.concatenate([ep.action_masks for ep in episodes]).astype(bool),
    )


def clone(
    model: Any,
    demos: Demonstrations,
    *,
    updates: int,
    batch_size: int,
    learning_rate: float,
    seed: int,
    start: int = 0,
    on_update: Callable[[int, float, float], None] | None = None,
) -> None:
    """Train ``model.policy`` on ``demos`` for minibatch updates ``start + 1 .. updates``.

    ``on_update(update, loss, accuracy)`` runs after each update (accuracy: share of the
    minibatch where the policy gives the expert's action a probability above one half).
    """
    import torch

    policy = model.policy
    policy.set_training_mode(True)
    optimizer = policy.optimizer
    for group in optimizer.param_groups:
        group["lr"] = learning_rate
    obs = torch.as_tensor(demos.observations, device=policy.device)
    acts = torch.as_tensor(demos.actions, device=policy.device)
    masks = torch.as_tensor(demos.masks, device=policy.device)
    if demos.observations.shape[1:] != model.observation_space.shape:
        raise RunError(
            f"the demonstrations' observations {demos.observations.shape[1:]} do not fit the "
            f"environment's {model.observation_space.shape}"
        )
    rng = np.random.default_rng(seed + start)
    n = len(demos)
    for update in range(start + 1, updates + 1):
        idx = torch.as_tensor(rng.integers(0, n, size=min(batch_size, n)), device=policy.device)
        _, log_prob, _ = policy.evaluate_actions(obs[idx], acts[idx], action_masks=masks[idx])
        loss = -log_prob.mean()
        optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(policy.parameters(), 1.0)
        optimizer.step()
        if on_update is not None:
            accuracy = float(log_prob.detach().exp().gt(0.5).float().mean())
            on_update(update, float(loss.detach()), accuracy)
    policy.set_training_mode(False)
