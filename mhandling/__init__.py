"""mhandling: multi-object handling by heterogeneous robots.

The public names of the package. The planning core (:mod:`mhandling.planning`,
:mod:`mhandling.plans`) needs no MuJoCo. Importing the package registers the Gymnasium
environments ``mhandling/<Name>-v0`` (:mod:`mhandling.envs.registration`) and the aliases of
the deprecated import paths (:mod:`mhandling._compat`); ``HandlingEnv``, ``RandomFactoryEnv``
and ``ExpertPolicy`` are loaded on first use. See docs/architecture.md.
"""

from typing import Any

from mhandling import _compat
from mhandling._version import __version__
from mhandling.envs.registration import register_envs
from mhandling.errors import MhandlingError
from mhandling.planning.domain import (
    Arc,
    ArcKind,
    Domain,
    EndEffector,
    ObjectSpec,
    State,
    Workspace,
)
from mhandling.planning.planner import plan_domain
from mhandling.plans.plan import Action, ActionType, Command, ObjectPlan, Plan, Status, Step
from mhandling.plans.validate import validate_plan

register_envs()
_compat.install()

_LAZY = {
    "ExpertPolicy": "mhandling.policies.expert",
    "HandlingEnv": "mhandling.envs.handling",
    "RandomFactoryEnv": "mhandling.envs.handling",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'mhandling' has no attribute {name!r}")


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
    "__version__",
    "plan_domain",
    "validate_plan",
]
