"""The package's structure as issue 14 fixed it: no import cycle, the planning core without
MuJoCo, one definition of each option and of the time tolerance, a complete world protocol,
and the deprecated import paths of release 0.1 still working."""

from __future__ import annotations

import ast
import importlib
import re
import warnings
from collections.abc import Iterator
from pathlib import Path

import networkx as nx
import pytest

import mhandling
from mhandling import _compat, options

PACKAGE = Path(mhandling.__file__).resolve().parent


def _modules() -> dict[str, Path]:
    """Every module of the package by its dotted name (a package by its own name)."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(tree: ast.AST) -> Iterator[ast.Import | ast.ImportFrom]:
    """Every import statement, at module level or inside functions, except under
    ``if TYPE_CHECKING:`` (which never runs)."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, ast.If) and _type_checking(node):
            yield from (n for s in node.orelse for n in _imports_in(s))
            continue
        yield from _imports_in(node)


def _imports_in(node: ast.AST) -> Iterator[ast.Import | ast.ImportFrom]:
    if isinstance(node, ast.Import | ast.ImportFrom):
        yield node
    elif isinstance(node, ast.If) and _type_checking(node):
        yield from (n for s in node.orelse for n in _imports_in(s))
    else:
        for child in ast.iter_child_nodes(node):
            yield from _imports_in(child)


def import_graph() -> nx.DiGraph:
    """Module -> module it imports, for all modules of the package."""
    graph = nx.DiGraph()
    for name, path in MODULES.items():
        graph.add_node(name)
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in _imports(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                base = node.module or ""
                if node.level:
                    up = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join([*up, base] if base else up)
                subs = [f"{base}.{a.name}" for a in node.names]
                # ``from package import submodule`` imports the submodule, not the package's
                # own names (a parent package is imported first anyway)
                targets = subs if all(s in MODULES for s in subs) else [base, *subs]
            for target in targets:
                if target in MODULES and target != name:
                    graph.add_edge(name, target)
    return graph


def test_no_import_cycle() -> None:
    """No module imports, directly or through others, a module that imports it back; imports
    inside functions count too (only ``if TYPE_CHECKING:`` blocks do not)."""
    cycles = list(nx.simple_cycles(import_graph()))
    assert not cycles, "import cycles: " + "; ".join(" -> ".join(c + c[:1]) for c in cycles[:5])


def _trees() -> Iterator[tuple[str, ast.Module]]:
    for name, path in MODULES.items():
        yield name, ast.parse(path.read_text(), str(path))


CORE = ("mhandling.planning", "mhandling.plans", "mhandling.io", "mhandling.options")


def test_planning_core_imports_no_mujoco() -> None:
    """The planning core (planning/, plans/, io/, options) imports neither MuJoCo nor mink,
    nor the simulation modules of the package."""
    graph = import_graph()
    core = [m for m in MODULES if m.startswith(CORE)]
    reached = set(core).union(*(nx.descendants(graph, m) for m in core))
    assert not {m for m in reached if m.startswith("mhandling.sim")}
    for name in reached:
        for node in _imports(ast.parse(MODULES[name].read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module]
            assert not any((n or "").split(".")[0] in ("mujoco", "mink") for n in names), name


def _option_values() -> dict[frozenset[str], str]:
    return {
        frozenset(m.value for m in cls): cls.__name__ for cls in options.Option.__subclasses__()
    }


def test_options_are_defined_once() -> None:
    """No module but :mod:`mhandling.options` lists the values of an option: a module-level
    tuple, list or set of strings that are all values of one option is a second definition."""
    values = {v for cls in options.Option.__subclasses__() for v in cls}
    found = []
    for name, tree in _trees():
        if name == "mhandling.options":
            continue
        for node in tree.body:
            value = node.value if isinstance(node, ast.Assign | ast.AnnAssign) else None
            if not isinstance(value, ast.Tuple | ast.List | ast.Set) or len(value.elts) < 2:
                continue
            items = [e.value for e in value.elts if isinstance(e, ast.Constant)]
            if len(items) == len(value.elts) and all(v in values for v in items):
                found.append(f"{name}:{node.lineno} {items}")
    assert not found, found


def test_time_tolerance_is_defined_once() -> None:
    """No module but :mod:`mhandling.options` defines its own time tolerance: a constant named
    a bare tolerance or epsilon (``TOL``, ``EPS``), or one of time (``TIME_TOL``, ``DUE_TOL``).
    Tolerances of other quantities (``POS_TOL`` [m], ``ROT_TOL`` [rad]) are named by them."""
    pattern = re.compile(r"^_?((TIME|DUE|T)_)?(TOL|EPS|EPSILON)$")
    found = []
    for name, tree in _trees():
        for node in tree.body:
            targets = node.targets if isinstance(node, ast.Assign) else []
            if isinstance(node, ast.AnnAssign):
                targets = [node.target]
            for t in targets:
                if isinstance(t, ast.Name) and pattern.search(t.id) and name != "mhandling.options":
                    found.append(f"{name}:{node.lineno} {t.id}")
    assert not found, found
    assert options.TIME_TOL == 1e-6


def test_the_executor_never_probes_its_world() -> None:
    """The world protocol is complete: no ``getattr(world, ..., None)`` anywhere."""
    found = []
    for name, tree in _trees():
        for node in ast.walk(tree):
            if not (isinstance(node, ast.Call) and getattr(node.func, "id", None) == "getattr"):
                continue
            target = ast.unparse(node.args[0]) if node.args else ""
            if target.split(".")[-1] == "world":
                found.append(f"{name}:{node.lineno} {ast.unparse(node)}")
    assert not found, found


@pytest.mark.parametrize("old", sorted(_compat.MOVED))
def test_old_import_paths_still_work_with_a_warning(old: str) -> None:
    """Every import path of release 0.1 gives the module at its new place, with a
    DeprecationWarning that names the new place."""
    new = _compat.MOVED[old]
    with pytest.warns(DeprecationWarning, match=re.escape(new)):
        module = importlib.import_module(old)
    assert module is importlib.import_module(new)


@pytest.mark.parametrize(
    "package",
    ["mhandling.bench", "mhandling.sim.scene", "mhandling.sim.motion", "mhandling.sim.grasp"],
)
def test_old_names_of_modules_that_became_packages(package: str) -> None:
    """A 0.1 module whose path is now a package keeps its public names there, each with a
    DeprecationWarning, and each is the object at its new place."""
    module = importlib.import_module(package)
    table = module.__getattr__.__closure__  # the names table of _compat.moved_names
    assert table is not None
    names = next(c.cell_contents for c in table if isinstance(c.cell_contents, dict))
    assert names
    for name, new in names.items():
        module.__dict__.pop(name, None)
        with pytest.warns(DeprecationWarning, match=re.escape(new)):
            value = getattr(module, name)
        assert value is getattr(importlib.import_module(new), name)
    with pytest.raises(AttributeError):
        module.no_such_name  # noqa: B018


def test_public_names_keep_working() -> None:
    """What users import from the package itself."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        from mhandling import ExpertPolicy, HandlingEnv, plan_domain, validate_plan
    assert ExpertPolicy.__module__ == "mhandling.policies.expert"
    assert HandlingEnv.__module__ == "mhandling.envs.handling"
    assert callable(plan_domain) and callable(validate_plan)


def _calls(name: str) -> list[str]:
    """Where the package calls a function named ``name`` (as ``name(...)`` or ``x.name(...)``)."""
    found = []
    for module, tree in _trees():
        for node in ast.walk(tree):
            if isinstance(node, ast.Call):
                f = node.func
                called = f.id if isinstance(f, ast.Name) else getattr(f, "attr", None)
                if called == name:
                    found.append(module)
    return found


def _definitions(name: str) -> list[str]:
    """The modules that define a function or class named ``name``."""
    return [
        module
        for module, tree in _trees()
        for node in ast.walk(tree)
        if isinstance(node, ast.FunctionDef | ast.ClassDef) and node.name == name
    ]


def test_one_planning_entry_point() -> None:
    """Outside the planning package everything plans through
    :func:`mhandling.planning.solve.solve`, not the queue planner or the orders directly."""
    direct = [m for n in ("plan_domain", "plan_ordered") for m in _calls(n)]
    assert all(m.startswith("mhandling.planning.") for m in direct), direct


def test_one_scenario_to_domain_rule() -> None:
    """A scenario becomes a domain in one place: :func:`mhandling.io.inputs.domain_of`."""
    assert set(_calls("to_memory")) == {"mhandling.io.inputs"}  # scenario -> database
    assert set(_calls("domain_from_db")) <= {"mhandling.io.inputs", "mhandling.io.database"}
    assert _definitions("domain_of") == ["mhandling.io.inputs"]


def test_one_step_to_action_rule_and_one_contact_rule() -> None:
    """The actions of a step come from :mod:`mhandling.plans.commands` only, and which geoms
    may touch what an arm takes from :mod:`mhandling.sim.collision` only."""
    assert _definitions("step_actions") == ["mhandling.plans.commands"]
    assert not _definitions("_step_of")
    for name in ("gripper_geoms", "handling_geoms", "ContactRule"):
        assert _definitions(name) == ["mhandling.sim.collision"], name


def test_only_the_command_line_and_the_benchmarks_print_tables() -> None:
    """Algorithm modules return data; rich (tables, progress bars) is imported only by
    :mod:`mhandling.cli` and :mod:`mhandling.bench`."""
    found = []
    for name, tree in _trees():
        if name.startswith(("mhandling.cli", "mhandling.bench")):
            continue
        for node in _imports(tree):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module]
            if any((n or "").split(".")[0] == "rich" for n in names):
                found.append(name)
    assert not found, found


def test_a_kinematic_plan_still_unpacks_as_in_release_0_1() -> None:
    """``plan, scene, removed = plan_with_kinematics(...)`` keeps working, with a warning."""
    from mhandling.pipeline import KinematicPlan

    kp = KinematicPlan(plan="p", scene="s", domain="d", checker="c", removed={})  # type: ignore[arg-type]
    with pytest.warns(DeprecationWarning, match=r"\.plan, \.scene and \.removed"):
        plan, scene, removed = kp
    assert (plan, scene, removed) == ("p", "s", {})


def test_the_queue_planners_are_the_searches_the_planner_has() -> None:
    """:data:`~mhandling.options.QUEUE_PLANNERS` names exactly the searches of the planner."""
    from mhandling.planning.search import SEARCHES

    assert set(SEARCHES) == set(options.QUEUE_PLANNERS)
