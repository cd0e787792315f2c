"""What the command line prints around the commands: help texts that keep their brackets
(rich markup would take ``[ray]`` or ``[s]`` for a tag), the tool's description, and piped
output that does not wrap at 80 columns."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import typer

from mhandling.cli.app import app
from tests.test_bad_input import run

ROOT = Path(__file__).resolve().parent.parent


def cli(
    args: list[str], env: dict[str, str] | None = None, timeout: float = 120
) -> subprocess.CompletedProcess[str]:
    """Run the command line in a child process, stdout and stderr piped, COLUMNS unset."""
    base = {k: v for k, v in os.environ.items() if k not in ("COLUMNS", "TERMINAL_WIDTH")}
    base["PYTHONPATH"] = str(ROOT)
    return subprocess.run(
        [sys.executable, "-c", "from mhandling.cli.app import main; main()", *args],
        capture_output=True,
        text=True,
        env={**base, **(env or {})},
        timeout=timeout,
        check=False,
    )


def _commands(group: object, path: tuple[str, ...] = ()) -> list[tuple[tuple[str, ...], object]]:
    found = []
    for name, command in getattr(group, "commands", {}).items():
        found.append(((*path, name), command))
        found.extend(_commands(command, (*path, name)))
    return found


def test_plan_help_keeps_the_ray_extra(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    code, out, _ = run(["plan", "--help"], capsys, monkeypatch)
    assert code == 0 and "mhandling[ray]" in out


def test_no_help_text_loses_its_brackets(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    commands = _commands(typer.main.get_command(app))
    assert len(commands) > 20
    for path, command in commands:
        texts = [getattr(command, "help", None) or ""]
        texts += [getattr(p, "help", None) or "" for p in getattr(command, "params", [])]
        brackets = [b for t in texts for b in re.findall(r"\[[^\]]*\]", t.replace("\\[", "["))]
        if not brackets:
            continue
        _, out, _ = run([*path, "--help"], capsys, monkeypatch)
        flat = " ".join(out.replace("│", " ").split())
        for bracket in brackets:
            assert " ".join(bracket.split()) in flat, (path, bracket)


def test_main_help_describes_the_whole_tool(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    code, out, _ = run(["--help"], capsys, monkeypatch)
    flat = " ".join(out.replace("│", " ").split())
    assert code == 0
    for words in ("validate", "MuJoCo", "Gymnasium", "train and evaluate", "benchmarks", "doctor"):
        assert words in flat


def test_piped_output_does_not_wrap_at_80_columns(tmp_path: Path) -> None:
    folder = tmp_path / "a_folder_with_a_rather_long_name_so_that_the_line_is_long"
    folder.mkdir()
    target = folder / "domain_of_the_two_arms_two_mobiles_factory.json"
    done = cli(["graph", "two_arms_two_mobiles", "--json", str(target)])
    assert done.returncode == 0, done.stderr
    line = f"two_arms_two_mobiles: 6 end-effectors, 4 workspaces, 3 objects, 108 arcs -> {target}"
    assert len(line) > 80 and done.stdout.splitlines() == [line]
    narrow = cli(["graph", "two_arms_two_mobiles", "--json", str(target)], {"COLUMNS": "60"})
    assert max(len(x) for x in narrow.stdout.splitlines()) <= 60  # COLUMNS still rules


def test_piped_help_is_not_80_columns_narrow() -> None:
    done = cli(["plan", "--help"])
    assert done.returncode == 0
    widths = {len(line) for line in done.stdout.splitlines() if line.startswith("╭")}
    assert widths == {120}
