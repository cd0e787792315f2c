"""Exceptions of mhandling, all rooted at :class:`MhandlingError`, and the one formatting of
their messages.

Inputs (:class:`InputError` and its kinds), planning (:class:`PlanningError`), the
environments (:class:`EnvConfigError`, :class:`EnumerationError`) and the RL baselines
(:class:`BaselineConfigError`, :class:`RunError`).

The command line turns every :class:`MhandlingError` into one line on standard error and exit
status 2; library users catch the typed classes below. A message is always one line: every
control character in it (a newline in a name, say) is escaped, and a value that a message
quotes is cut to a short excerpt (:func:`excerpt`).
"""

from __future__ import annotations

import reprlib
from collections.abc import Sequence
from typing import Any

import gymnasium as gym

#: the longest excerpt of a value that a message quotes [characters]
MAX_EXCERPT = 40
#: the longest part (file, entry or problem) of a message [characters]
MAX_PART = 1000

_REPR = reprlib.Repr()
_REPR.maxlevel = 2
_REPR.maxlist = _REPR.maxtuple = _REPR.maxset = _REPR.maxfrozenset = _REPR.maxdeque = 4
_REPR.maxdict = 3
_REPR.maxstring = _REPR.maxother = _REPR.maxlong = MAX_EXCERPT + 10


def one_line(text: str, limit: int = MAX_PART) -> str:
    """``text`` with every character that is not printable escaped (``\\n``, ``\\x1b``,
    ``\\ud800``) and cut to ``limit`` characters with ``…``."""
    if not text.isprintable():
        text = "".join(c if c.isprintable() else _escape(c) for c in text)
    if len(text) > limit:
        text = text[: limit - 1] + "…"
    return text


def _escape(c: str) -> str:
    if c in "\n\r\t":
        return {"\n": "\\n", "\r": "\\r", "\t": "\\t"}[c]
    n = ord(c)
    return f"\\x{n:02x}" if n < 0x100 else f"\\u{n:04x}" if n < 0x10000 else f"\\U{n:08x}"


def excerpt(value: Any, limit: int = MAX_EXCERPT) -> str:
    """A short, escaped ``repr`` of ``value`` for a message: at most ``limit`` characters,
    ending in ``…`` when cut. Bounded in time and size whatever the value (a deeply nested or
    alias-expanded structure, an integer of thousands of digits)."""
    if isinstance(value, str):
        text = repr(value[: limit + 1])
    elif isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 128:
        text = f"an integer of about {int(value.bit_length() * 0.30103) + 1} digits"
    else:
        try:
            text = _REPR.repr(value)
        except Exception:  # a value whose repr fails is still reported
            text = f"<{type(value).__name__}>"
    return one_line(text, limit)


def format_message(source: str, entry: str, problem: str) -> str:
    """The one line ``FILE: ENTRY: PROBLEM`` (``FILE: PROBLEM`` without an entry)."""
    parts = [one_line(p) for p in (source, entry, problem) if p]
    return ": ".join(parts)


class MhandlingError(Exception):
    """Root of every error that mhandling raises on purpose; its message is one line."""

    def __str__(self) -> str:
        return one_line(super().__str__(), 4 * MAX_PART)


class InputError(MhandlingError):
    """A file given to mhandling cannot be used.

    The message names the file, the entry inside it and what is wrong, as
    ``FILE: ENTRY: PROBLEM`` (:func:`format_message`).
    """

    def __init__(self, source: str, entry: str, problem: str) -> None:
        self.source = source
        self.entry = entry
        self.problem = problem
        super().__init__(format_message(source, entry, problem))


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


class PlanningError(MhandlingError):
    """The planner was asked for something it cannot do (not: an object that is skipped)."""


class InvalidPlanError(PlanningError):
    """A planner made a plan that :mod:`mhandling.plans.validate` rejects: a bug of the planner,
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


# ---------------------------------------------------------------- environments


class EnvConfigError(MhandlingError, gym.error.Error, ValueError):
    """An environment cannot be made with these arguments (raised at ``make``)."""


class ModeUnavailableError(EnvConfigError):
    """An execution mode that this installation cannot run yet."""


class EnumerationError(MhandlingError):
    """A factory does not fit the fixed enumeration of its environment."""


# ---------------------------------------------------------------- RL baselines


class BaselineConfigError(InputError):
    """A baseline configuration (``baselines/<algo>.yml``) has an unknown key or a bad value."""


class RunError(MhandlingError):
    """A training run or saved policy cannot be used: unknown algorithm, missing folder or
    model, nothing to resume."""


class TrainingInterrupted(RunError):
    """A training stopped by the user (Ctrl-C); its last checkpoint is kept."""
