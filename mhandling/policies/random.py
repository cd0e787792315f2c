"""The random policy of the handling environments: uniform over the allowed actions."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np


class RandomPolicy:
    """Draws each action uniformly among those that the action mask allows, seeded.

    Args:
        env: A handling environment, wrapped or not (``env.unwrapped`` gives the mask).
        seed: Seed of the draws (:func:`numpy.random.default_rng`).
    """

    def __init__(self, env: gym.Env[Any, Any], seed: int) -> None:
        self.rng = np.random.default_rng(seed)
        self.base: Any = env.unwrapped

    def action(self) -> int:
        """A random allowed action in the environment's current state."""
        return int(self.rng.choice(np.flatnonzero(self.base.action_masks())))
