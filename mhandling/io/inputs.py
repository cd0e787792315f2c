"""The one input loader: :func:`load_input` turns the INPUT argument of the command line (a
bundled scenario name, a scenario YAML file, a compiled configuration database or a domain
JSON file) into a :class:`~mhandling.planning.domain.Domain`, with its
:class:`~mhandling.io.scenario.Scenario` when there is one."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from mhandling.errors import InputError
from mhandling.io.database import domain_from_db, load_domain_db, to_memory
from mhandling.io.resources import bundled_scenarios
from mhandling.io.scenario import Scenario, load_scenario
from mhandling.planning.domain import Domain, load_domain_json


@dataclass(frozen=True)
class Loaded:
    """What an INPUT resolved to."""

    domain: Domain
    scenario: Scenario | None
    source: str


def resolve_path(text: str) -> tuple[str, Path]:
    """``(kind, path)`` with kind ``scenario``, ``database`` or ``domain``."""
    bundled = bundled_scenarios()
    if text in bundled:
        return "scenario", bundled[text]
    path = Path(text)
    if not path.exists():
        raise InputError(
            text, "", f"no such file, and not a bundled scenario (known: {', '.join(bundled)})"
        )
    if path.is_dir():
        raise InputError(text, "", "is a folder, not a scenario, database or domain file")
    suffix = path.suffix.lower()
    if suffix in (".yaml", ".yml"):
        return "scenario", path
    if suffix in (".db", ".sqlite", ".sqlite3"):
        return "database", path
    if suffix == ".json":
        return "domain", path
    with path.open("rb") as fh:
        head = fh.read(16)
    if head.startswith(b"SQLite format 3"):
        return "database", path
    if head.lstrip().startswith(b"{"):
        return "domain", path
    return "scenario", path


def domain_of(scenario: Scenario) -> Domain:
    """The planning domain of a scenario, compiled through the in-memory configuration
    database (the one scenario -> domain rule)."""
    con = to_memory(scenario)
    try:
        return domain_from_db(con, scenario.source)
    finally:
        con.close()


def load_input(text: str) -> Loaded:
    """Resolve and load an INPUT; raise an :class:`InputError` subclass on any defect."""
    kind, path = resolve_path(text)
    if kind == "scenario":
        scenario = load_scenario(path)
        return Loaded(domain_of(scenario), scenario, str(path))
    if kind == "database":
        return Loaded(load_domain_db(path), None, str(path))
    return Loaded(load_domain_json(path), None, str(path))
