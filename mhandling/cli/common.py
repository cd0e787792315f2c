"""What the commands share: the consoles (wide when piped), the common arguments and options,
and the helpers for bad input (:func:`write`, :func:`scenario_of`, :func:`exit_if_failed`)."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
import typer.rich_utils
from rich.console import Console

from mhandling.errors import PlanningError
from mhandling.options import Option

if TYPE_CHECKING:
    from mhandling.io.scenario import Scenario

#: Width of piped output (not a terminal, COLUMNS unset): wide, so that scripts reading the
#: output get a table row or a message on one line.
PIPED_WIDTH = 10_000
#: Width of piped ``--help`` (TERMINAL_WIDTH and COLUMNS unset): typer's own default is 80.
PIPED_HELP_WIDTH = 120


def _piped(stream: object) -> bool:
    """Whether ``stream`` is not a terminal and COLUMNS does not set the width."""
    isatty = getattr(stream, "isatty", None)
    tty = bool(isatty()) if callable(isatty) else False
    return not tty and not os.environ.get("COLUMNS", "").isdigit()


def _console(stderr: bool = False) -> Console:
    """A console on stdout or stderr that does not wrap at 80 columns when piped."""
    piped = _piped(sys.stderr if stderr else sys.stdout)
    return Console(stderr=stderr, width=PIPED_WIDTH if piped else None)


console = _console()
err = _console(stderr=True)
if _piped(sys.stdout) and typer.rich_utils.MAX_WIDTH is None:
    typer.rich_utils.MAX_WIDTH = PIPED_HELP_WIDTH

InputArg = Annotated[
    str, typer.Argument(help="Scenario name, scenario YAML, database (.db) or domain JSON.")
]
PlannerOpt = Annotated[str, typer.Option("--planner", "-p", help="sipp (exact, default) or paper.")]
TimingOpt = Annotated[
    str,
    typer.Option(
        "--timing", help="late (each object's steps as late as its arrival allows) or early."
    ),
]


def check_choice(
    value: str, kind: type[Option], option: str, among: tuple[Option, ...] | None = None
) -> None:
    """Raise :class:`PlanningError` naming ``option`` unless ``value`` is one of ``kind``."""
    try:
        kind.parse(value, PlanningError, among=among)
    except PlanningError as exc:
        raise PlanningError(f"{option}: {exc}") from None


def write(path: Path, writer: Callable[[Path], object]) -> None:
    """Run ``writer(path)``, reporting an unwritable path as bad input."""
    try:
        writer(path)
    except OSError as exc:
        raise PlanningError(f"{path}: cannot write ({exc.strerror})") from None


def scenario_of(input: str) -> Scenario:
    """The scenario of INPUT; bad input when INPUT is a database or a domain JSON."""
    from mhandling.io.inputs import load_input

    loaded = load_input(input)
    if loaded.scenario is None:
        raise PlanningError(
            f"{input}: a scene needs a scenario (a bundled name or a YAML file), "
            "not a database or domain JSON, which hold no geometry"
        )
    return loaded.scenario


def exit_if_failed(reason: str | None) -> None:
    """With a ``reason`` (no episode finished, ...): print it on stderr as one line and exit
    with status 1, as ``run`` does when an object is not delivered."""
    if reason is not None:
        err.print(reason, highlight=False, markup=False, soft_wrap=True)
        raise typer.Exit(1)
