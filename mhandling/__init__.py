"""mhandling: multi-object handling by heterogeneous robots.

The planning core (:mod:`mhandling.domain`, :mod:`mhandling.planner`, :mod:`mhandling.validate`,
:mod:`mhandling.commands`) needs no MuJoCo. Importing the package registers the Gymnasium
environments ``mhandling/<Name>-v0`` (:mod:`mhandling.registration`); ``HandlingEnv``,
``RandomFactoryEnv`` and ``ExpertPolicy`` are loaded on first use.
"""

from typing import Any

from mhandling.domain import Arc, ArcKind, Domain, EndEffector, ObjectSpec, State, Workspace
from mhandling.errors import MhandlingError
from mhandling.plan import Action, ActionType, Command, ObjectPlan, Plan, Status, Step
from mhandling.planner import plan_domain
from mhandling.registration import register_envs
from mhandling.validate import validate_plan

register_envs()

_LAZY = {
    "ExpertPolicy": "mhandling.expert",
    "HandlingEnv": "mhandling.gym_env",
    "RandomFactoryEnv": "mhandling.gym_env",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'mhandling' has no attribute {name!r}")


__version__ = "0.1.0"

__all__ = [
    "Action",
    "ActionType",
    "Arc",
    "ArcKind",
    "Command",
    "Domain",
    "EndEffector",
    "ExpertPolicy",
    "HandlingEnv",
    "MhandlingError",
    "ObjectPlan",
    "ObjectSpec",
    "Plan",
    "RandomFactoryEnv",
    "State",
    "Status",
    "Step",
    "Workspace",
    "plan_domain",
    "validate_plan",
]
