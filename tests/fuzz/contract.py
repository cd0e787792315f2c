"""The command line's contract on any input, checked in-process: exit 0 with a valid result, or
exit 2 with one line ``error: ...`` naming the file, within a time limit; never a traceback."""

from __future__ import annotations

import contextlib
import io
import json
import signal
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from mhandling.cli.app import main

#: seconds one command may take on one input
TIME_LIMIT = 10.0


class Hang(Exception):
    """The command ran past :data:`TIME_LIMIT`."""


@contextlib.contextmanager
def _alarm(seconds: float) -> Iterator[None]:
    def ring(signum: int, frame: object) -> None:
        raise Hang(f"still running after {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, ring)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


@dataclass(frozen=True)
class Outcome:
    """What one command did: exit status, its output and error streams, wall time [s]."""

    code: int
    out: str
    err: str
    seconds: float


def run_cli(args: list[str]) -> Outcome:
    """Run ``mhandling ARGS`` in this process (as the console script does)."""
    out, err = io.StringIO(), io.StringIO()
    argv = sys.argv
    sys.argv = ["mhandling", *args]
    start = time.perf_counter()
    code = 0
    try:
        with _alarm(TIME_LIMIT), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            main()
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    finally:
        sys.argv = argv
    return Outcome(code, out.getvalue(), err.getvalue(), time.perf_counter() - start)


def assert_refused_clearly(outcome: Outcome, path: Path) -> None:
    """Exit 2 with exactly one line ``error: ...`` that names ``path``."""
    lines = [line for line in outcome.err.splitlines() if line.strip()]
    assert len(lines) == 1, f"{len(lines)} lines on stderr: {outcome.err[:2000]!r}"
    assert lines[0].startswith("error: "), lines[0][:300]
    assert str(path) in lines[0] or path.name in lines[0], f"no file named: {lines[0][:300]}"
    assert len(lines[0]) < 2000, f"an error line of {len(lines[0])} characters"


def assert_contract(outcome: Outcome, path: Path, ok: tuple[int, ...] = (0,)) -> None:
    """The outcome is an accepted status of ``ok``, or a clear refusal (exit 2); never a
    traceback, never slower than :data:`TIME_LIMIT`."""
    assert "Traceback" not in outcome.err, outcome.err[-3000:]
    assert outcome.seconds < TIME_LIMIT, f"{outcome.seconds:.1f} s"
    if outcome.code == 2:
        assert_refused_clearly(outcome, path)
    else:
        assert outcome.code in ok, (outcome.code, outcome.err[-2000:])


def strict_json(path: Path) -> object:
    """The file's JSON, which must be strict (no NaN or Infinity)."""

    def refuse(name: str) -> object:
        raise AssertionError(f"{path}: non-standard JSON constant {name}")

    return json.loads(path.read_text(), parse_constant=refuse)
