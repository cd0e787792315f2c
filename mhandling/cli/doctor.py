"""The ``doctor`` command: versions, lock file and rendering of the installation."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from mhandling.cli.common import console, write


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
    from mhandling.doctor import collect, print_report
    from mhandling.io.resources import lock_file

    report = collect(lock if lock is not None else lock_file())
    print_report(report, console)
    if json_out is not None:
        write(json_out, report.write)
        console.print(f"doctor -> {json_out}", highlight=False, soft_wrap=True)
    if report.exit_status:
        raise typer.Exit(report.exit_status)
