"""Exceptions of mhandling, all rooted at :class:`MhandlingError`.

The command line turns every :class:`MhandlingError` into one line on standard error and exit
status 2; library users catch the typed classes below.
"""

from __future__ import annotations

from collections.abc import Sequence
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


class InvalidPlanError(PlanningError):
    """A planner made a plan that :mod:`mhandling.validate` rejects: a bug of the planner,
    found by its self-check (``MHANDLING_CHECK_PLANS=1``, or ``check=True``).

    Attributes:
        planner: The planner that made it.
        scenario: The domain's scenario name.
        rules: The rules broken (``V0`` to ``V3``), sorted, each once.
        problems: Every violation, as ``RULE: MESSAGE``, in the validator's order.
    """

    SHOWN = 3  #: violations quoted in the message

    def __init__(
        self, planner: str, scenario: str, rules: Sequence[str], messages: Sequence[str]
    ) -> None:
        self.planner = planner
        self.scenario = scenario
        self.rules = tuple(sorted(set(rules)))
        self.problems = tuple(f"{r}: {m}" for r, m in zip(rules, messages, strict=True))
        more = len(self.problems) - self.SHOWN
        shown = "; ".join(self.problems[: self.SHOWN]) + (f"; and {more} more" if more > 0 else "")
        super().__init__(
            f"planner {planner} made an invalid plan of {scenario} (rule "
            f"{', '.join(self.rules)}): {shown}"
        )
