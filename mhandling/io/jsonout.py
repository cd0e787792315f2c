"""Strict JSON output: every file mhandling writes is RFC 8259 JSON, without ``NaN`` or
``Infinity`` (which Python's :mod:`json` writes by default and other readers refuse).

:func:`dumps` finds a non-finite number before anything is written and raises
:class:`~mhandling.errors.OutputError` naming its entry (``objects[2].steps[0].end``);
:func:`write` writes a file. See docs/formats.md#output.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from mhandling.errors import OutputError


def nonfinite(data: Any, entry: str = "") -> Iterator[tuple[str, float]]:
    """``(entry, value)`` of every non-finite float in a JSON-ready value, in order."""
    if isinstance(data, float):
        if not math.isfinite(data):
            yield entry or "top level", data
    elif isinstance(data, dict):
        for key, value in data.items():
            yield from nonfinite(value, f"{entry}.{key}" if entry else str(key))
    elif isinstance(data, list | tuple):
        for i, value in enumerate(data):
            yield from nonfinite(value, f"{entry}[{i}]")


def dumps(data: Any, source: str, *, indent: int | None = 1) -> str:
    """``data`` as strict JSON text (with a final newline when indented).

    Raises:
        OutputError: ``source: ENTRY: PROBLEM`` for the first non-finite number.
    """
    for entry, value in nonfinite(data):
        raise OutputError(
            source, entry, f"{value} is not a finite number, which JSON cannot hold; not written"
        )
    text = json.dumps(data, indent=indent, allow_nan=False)
    return text + "\n" if indent is not None else text


def write(path: str | Path, data: Any, source: str | None = None) -> None:
    """Write ``data`` to ``path`` as strict JSON; ``source`` (default: ``path``) is the file
    an :class:`~mhandling.errors.OutputError` names."""
    text = dumps(data, str(path) if source is None else source)
    Path(path).write_text(text)
