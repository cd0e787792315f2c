"""The import paths of release 0.1 (``mhandling.gym_env``, ``mhandling.sim.execute``, ...), kept
for one release: importing one gives the module at its new place and a :class:`DeprecationWarning`.

:data:`MOVED` is the one table of old path -> new path; :func:`install` (called by
``mhandling/__init__.py``) puts a finder for them at the end of :data:`sys.meta_path`, so that
it is asked only for names that no real module has.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import warnings
from collections.abc import Callable, Mapping
from types import ModuleType

#: old import path -> new import path (0.1 -> 0.2); removed in 0.3. The old modules whose path
#: is now a package (``mhandling.bench``, ``mhandling.cli``, ``mhandling.sim.scene``,
#: ``mhandling.sim.motion``) keep their names through :func:`moved_names` in that package.
MOVED: dict[str, str] = {
    "mhandling.baselines.errors": "mhandling.errors",
    "mhandling.bounds": "mhandling.planning.bounds",
    "mhandling.checks": "mhandling.io.checks",
    "mhandling.commands": "mhandling.plans.commands",
    "mhandling.cpsat": "mhandling.planning.cpsat",
    "mhandling.database": "mhandling.io.database",
    "mhandling.decision": "mhandling.envs.decision",
    "mhandling.domain": "mhandling.planning.domain",
    "mhandling.env_backend": "mhandling.envs.backends",
    "mhandling.env_bench": "mhandling.bench.env",
    "mhandling.env_errors": "mhandling.errors",
    "mhandling.env_render": "mhandling.envs.render",
    "mhandling.expert": "mhandling.policies.expert",
    "mhandling.gantt": "mhandling.plans.gantt",
    "mhandling.generate": "mhandling.planning.generate",
    "mhandling.graph": "mhandling.planning.graph",
    "mhandling.gym_env": "mhandling.envs.handling",
    "mhandling.inputs": "mhandling.io.inputs",
    "mhandling.jsonout": "mhandling.io.jsonout",
    "mhandling.order": "mhandling.planning.order",
    "mhandling.plan": "mhandling.plans.plan",
    "mhandling.planner": "mhandling.planning.planner",
    "mhandling.random_factory": "mhandling.envs.random_factory",
    "mhandling.registration": "mhandling.envs.registration",
    "mhandling.resources": "mhandling.io.resources",
    "mhandling.rollout": "mhandling.policies.rollout",
    "mhandling.scenario": "mhandling.io.scenario",
    "mhandling.search": "mhandling.planning.search",
    "mhandling.sim.bench": "mhandling.bench.sim",
    "mhandling.sim.cartesian": "mhandling.sim.grasp",
    "mhandling.sim.execute": "mhandling.sim.execution.executor",
    "mhandling.sim.failures": "mhandling.sim.execution.failures",
    "mhandling.sim.ik": "mhandling.sim.kinematics.ik",
    "mhandling.sim.names": "mhandling.sim.scene.names",
    "mhandling.sim.physics": "mhandling.sim.worlds.physics",
    "mhandling.sim.reachability": "mhandling.sim.kinematics.reachability",
    "mhandling.sim.run": "mhandling.pipeline",
    "mhandling.sim.world": "mhandling.sim.worlds.kinematic",
    "mhandling.solve": "mhandling.planning.solve",
    "mhandling.timeline": "mhandling.planning.timeline",
    "mhandling.validate": "mhandling.plans.validate",
}


def moved_names(package: str, names: Mapping[str, str]) -> Callable[[str], object]:
    """A module ``__getattr__`` for a package that replaced a module of the same path: the
    module's old public names (name -> the module that holds it now) stay importable from the
    package for one release, each with a :class:`DeprecationWarning`."""

    def __getattr__(name: str) -> object:
        new = names.get(name)
        if new is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        warnings.warn(
            f"{package}.{name} is deprecated and will be removed in mhandling 0.3; "
            f"import it from {new} instead",
            DeprecationWarning,
            stacklevel=2,
        )
        value = getattr(importlib.import_module(new), name)
        setattr(sys.modules[package], name, value)  # one warning per name
        return value

    return __getattr__


class _Alias(importlib.abc.Loader):
    """Loads an old path as the module at its new path, with a deprecation warning."""

    def __init__(self, new: str) -> None:
        self.new = new

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        warnings.warn(
            f"{spec.name} is deprecated and will be removed in mhandling 0.3; "
            f"import {self.new} instead",
            DeprecationWarning,
            stacklevel=2,
        )
        return importlib.import_module(self.new)

    def exec_module(self, module: ModuleType) -> None:
        """Nothing to run: the module is the new one, already executed."""


class _Finder(importlib.abc.MetaPathFinder):
    """Finds the old paths of :data:`MOVED`."""

    def find_spec(
        self, fullname: str, path: object = None, target: ModuleType | None = None
    ) -> importlib.machinery.ModuleSpec | None:
        new = MOVED.get(fullname)
        if new is None:
            return None
        return importlib.machinery.ModuleSpec(fullname, _Alias(new))


def install() -> None:
    """Make the old import paths importable (once)."""
    if not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.append(_Finder())
