"""Where the bundled data lives: scenario files (``envs/``), MJCF models (``models/``), JSON
Schemas (``schemas/``) and the lock file of tested versions (``scripts/constraints.txt``), in
the repository or inside an installed wheel."""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parents[1]  # the mhandling package folder


def data_dir(name: str) -> Path:
    """The folder ``name`` (``envs``, ``models`` or ``schemas``): the wheel's own copy
    (``mhandling/_data/``) first, then the repository's (an unrelated ``site-packages/models``
    of another package is never taken for ours)."""
    for candidate in (_PACKAGE / "_data" / name, _PACKAGE.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"bundled folder {name!r} not found next to {_PACKAGE}")


def bundled_scenarios() -> dict[str, Path]:
    """Bundled scenario names and their YAML files, sorted by name."""
    return {p.stem: p for p in sorted(data_dir("envs").glob("*.yaml"))}


def lock_file() -> Path | None:
    """The lock file of tested versions (pip constraints), ``None`` when there is none.

    Inside a wheel it is ``mhandling/_data/constraints.txt``; in the repository,
    ``scripts/constraints.txt``.
    """
    for candidate in (
        _PACKAGE / "_data" / "constraints.txt",
        _PACKAGE.parent / "scripts" / "constraints.txt",
    ):
        if candidate.is_file():
            return candidate
    return None
