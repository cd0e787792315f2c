"""Exceptions of mhandling, all rooted at :class:`MhandlingError`.

The command line turns every :class:`MhandlingError` into one line on standard error and exit
status 2; library users catch the typed classes below.
"""

from __future__ import annotations

from pathlib import Path


class MhandlingError(Exception):
    """Root of every error that mhandling raises on purpose."""


class InputError(MhandlingError):
    """A file given to mhandling cannot be used.

    The message names the file, the entry inside it and what is wrong, as
    ``FILE: ENTRY: PROBLEM``.
    """

    def __init__(self, source: str, entry: str, problem: str) -> None:
        self.source = source
        self.entry = entry
        self.problem = problem
        where = f"{source}: {entry}" if entry else source
        super().__init__(f"{where}: {problem}")


class ScenarioError(InputError):
    """A scenario YAML file is malformed or inconsistent."""


class DomainError(InputError):
    """A domain (JSON or compiled database) is malformed or inconsistent."""


class PlanFormatError(InputError):
    """A plan JSON file is malformed (not to be confused with an invalid plan)."""


class DatabaseError(InputError):
    """A file given as a compiled configuration database is not one of ours."""


class OutputError(InputError):
    """An output that would not be valid, made from an input that allows no valid one: a
    number that strict JSON cannot hold (NaN, an infinity), or a plan whose times are too
    large for the microsecond precision of the plan format.

    The message names the input (or the output file), the entry of the output and the problem,
    as ``FILE: ENTRY: PROBLEM``; nothing is written.
    """


def read_text(path: str | Path, error: type[InputError]) -> str:
    """The text of a file that must not be empty; every defect becomes ``error(path, "", ...)``."""
    source = str(path)
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise error(source, "", f"cannot read file ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise error(source, "", "not a text file") from None
    if not text.strip():
        raise error(source, "", "empty file")
    return text


class PlanningError(MhandlingError):
    """The planner was asked for something it cannot do (not: an object that is skipped)."""
