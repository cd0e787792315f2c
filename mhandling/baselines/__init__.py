"""RL baselines measured against the planner as expert (``mhandling train``, ``evaluate``,
``compare``).

* :mod:`~mhandling.baselines.config`: zoo-style YAML configs, one per algorithm (``baselines/``);
* :mod:`~mhandling.baselines.policies`: the expert, random and greedy policies by name, and
  saved models;
* :mod:`~mhandling.baselines.bc`: behaviour cloning of the expert into a MaskablePPO policy;
* :mod:`~mhandling.baselines.train`: training runs with checkpoints, curves and resumption;
* :mod:`~mhandling.baselines.evaluate`: figures of a policy over fixed evaluation seeds;
* :mod:`~mhandling.baselines.compare`: the comparison table and plot.
"""

from mhandling.baselines.config import ALGOS
from mhandling.errors import BaselineConfigError, RunError

__all__ = ["ALGOS", "BaselineConfigError", "RunError"]
