"""The ``doctor`` command: versions, lock file and rendering of the installation."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from mhandling.cli.common import console, write

if TYPE_CHECKING:
    from rich.console import Console

    from mhandling.doctor import Report


def doctor(
    json_out: Annotated[
        Path | None, typer.Option("--json", help="Also write the facts as JSON.")
    ] = None,
    lock: Annotated[
        Path | None,
        typer.Option(
            "--lock",
            help="Lock file (pip constraints) to compare with; default: the bundled "
            "scripts/constraints.txt.",
        ),
    ] = None,
) -> None:
    """Print Python, mhandling and the scientific stack's versions against the supported
    ranges and the lock file, the OpenGL settings and whether EGL rendering works; exit 0
    when all is well, 1 on a warning (see mhandling.doctor)."""
    from mhandling.doctor import collect
    from mhandling.io.resources import lock_file

    report = collect(lock if lock is not None else lock_file())
    print_report(report, console)
    if json_out is not None:
        write(json_out, report.write)
        console.print(f"doctor -> {json_out}", highlight=False, soft_wrap=True)
    if report.exit_status:
        raise typer.Exit(report.exit_status)


def print_report(report: Report, console: Console) -> None:
    """Print the report: the environment, the packages, then one line with the warnings (or
    that there are none)."""
    from rich.table import Table
    from rich.text import Text

    from mhandling.doctor import MISSING, NOTE, OK, WARNING

    styles = {OK: "green", WARNING: "bold red", NOTE: "cyan", MISSING: "bold red"}
    about = Table(title="mhandling doctor", show_header=False)
    about.add_column("fact", style="bold")
    about.add_column("value")
    for fact, value in report.facts():
        about.add_row(fact, Text(value))
    console.print(about)
    table = Table()
    for column in ("package", "installed", "supported", "locked", "status"):
        table.add_column(column)
    for p in report.packages:
        table.add_row(
            p.name,
            Text(p.version or "not installed"),
            Text(p.supported or "(not declared)"),
            Text(p.locked or "-"),
            Text(p.verdict, style=styles[p.status]),
        )
    console.print(table)
    for note in report.notes:
        console.print(f"note: {note}", highlight=False, markup=False, soft_wrap=True)
    warnings = report.warnings
    if warnings:
        line = f"{len(warnings)} warning(s): " + "; ".join(warnings)
        console.print(line, style="bold red", highlight=False, markup=False, soft_wrap=True)
    elif report.egl is None:
        console.print("no warnings (EGL not checked)", highlight=False)
    else:
        console.print("no warnings: every version within its range, EGL works", highlight=False)
