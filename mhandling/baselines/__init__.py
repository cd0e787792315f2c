"""RL baselines measured against the planner as expert (``mhandling train``, ``evaluate``,
``compare``): stable-baselines3 only; the policies by name are in :mod:`mhandling.policies`.

:mod:`~mhandling.baselines.config` (zoo-style YAML configs), :mod:`~mhandling.baselines.train`
(runs, checkpoints, curves), :mod:`~mhandling.baselines.bc` (behaviour cloning),
:mod:`~mhandling.baselines.evaluate` (figures over fixed seeds),
:mod:`~mhandling.baselines.compare` (the table and plot) and
:mod:`~mhandling.baselines.policies` (policies by name or folder, saved models).
See docs/baselines.md.
"""

from mhandling.baselines.config import ALGOS
from mhandling.errors import BaselineConfigError, RunError

__all__ = ["ALGOS", "BaselineConfigError", "RunError"]
