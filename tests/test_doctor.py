"""`mhandling doctor` (mhandling.doctor): versions against the supported ranges and the lock
file, the lock parser, the EGL check, the exit status and the JSON."""

from __future__ import annotations

import importlib.metadata
import json
import re
import sys
from pathlib import Path

import pytest
from packaging.specifiers import SpecifierSet

from mhandling import doctor
from mhandling.errors import InputError
from tests.test_bad_input import run
from tests.test_cli_output import ROOT, cli

REQUIREMENTS = (
    ["numpy>=1.26", "Mujoco>=3.2", "mink>=1.0,<2", "mink!=1.1", "ray>=2.9; extra == 'dev'"],
    ">=3.11",
    "test requirements",
)


@pytest.mark.parametrize(
    ("version", "supported", "locked", "status"),
    [
        ("2.1.0", ">=1.26", "2.1.0", doctor.OK),
        ("2.1", ">=1.26", "2.1.0", doctor.OK),  # the same version, spelt otherwise
        ("2.1.0", ">=1.26", None, doctor.OK),
        ("2.1.0", None, None, doctor.OK),
        ("3.0rc1", ">=2", None, doctor.OK),  # a pre-release within the range
        ("2.13.0+cpu", ">=2.3", "2.13.0+cpu", doctor.OK),
        ("2.13.0+cpu", ">=2.3", "2.13.0", doctor.OK),  # what pip takes for ==2.13.0
        ("2.13.0", ">=2.3", "2.13.0+cpu", doctor.NOTE),  # not the locked build
        ("2.2.0", ">=1.26", "2.1.0", doctor.NOTE),
        ("1.2", ">=1.26", None, doctor.WARNING),
        ("1.2", ">=1.26", "1.2", doctor.WARNING),  # locked, but outside the range
        ("2.0.0", ">=1.0,<2", "1.5", doctor.WARNING),
        ("not-a-version", ">=1", None, doctor.WARNING),
        (None, ">=1.26", "2.1.0", doctor.MISSING),
    ],
)
def test_classify_a_version_against_the_range_and_the_lock(
    version: str | None, supported: str | None, locked: str | None, status: str
) -> None:
    found, message = doctor.classify(
        version, None if supported is None else SpecifierSet(supported), locked
    )
    assert found == status
    if status == doctor.WARNING:
        assert f"{version} outside the supported range" in message
    if status == doctor.NOTE:
        assert message == f"{version} differs from the lock ({locked})"
    if status == doctor.MISSING:
        assert message == "not installed"


def test_supported_ranges_leave_out_extras_and_intersect() -> None:
    ranges = doctor.supported_ranges(REQUIREMENTS[0])
    assert set(ranges) == {"numpy", "mujoco", "mink"}
    assert ranges["mink"] == SpecifierSet(">=1.0,<2,!=1.1")
    assert str(ranges["numpy"]) == ">=1.26"


def test_the_lock_parser_reads_pins_and_skips_the_rest(tmp_path: Path) -> None:
    lock = tmp_path / "constraints.txt"
    lock.write_text(
        "# tested versions, made by scripts/lock\n"
        "\n"
        "--index-url https://download.pytorch.org/whl/cpu\n"
        "numpy==2.4.5\n"
        "Stable_Baselines3==2.9.2  # the one the baselines were trained with\n"
        "torch==2.13.0+cpu\n"
        "   # an indented comment\n"
        "rich>=13\n"
        "pywin32==306 ; sys_platform == 'nonexistent-os'\n"
    )
    assert doctor.read_lock(lock) == {
        "numpy": "2.4.5",
        "stable-baselines3": "2.9.2",
        "torch": "2.13.0+cpu",
    }


def test_a_bad_lock_line_names_the_file_and_line(tmp_path: Path) -> None:
    lock = tmp_path / "constraints.txt"
    lock.write_text("numpy==2.4.5\n# fine\nthis is not a requirement\n")
    with pytest.raises(InputError, match=r"constraints\.txt: line 3: not a requirement"):
        doctor.read_lock(lock)
    with pytest.raises(InputError, match="cannot read file"):
        doctor.read_lock(tmp_path / "missing.txt")


def test_report_warns_outside_the_range_and_only_notes_the_lock(tmp_path: Path) -> None:
    lock = tmp_path / "constraints.txt"
    lock.write_text("numpy==2.4.5\nmujoco==4.1.0\n")
    versions = {"numpy": "2.4.6", "mujoco": "3.1.0", "torch": None}
    report = doctor.collect(
        lock,
        egl=False,
        version_of=lambda name: versions.get(name, "1.0"),
        requirements=REQUIREMENTS,
    )
    by_name = {p.name: p for p in report.packages}
    assert [p.name for p in report.packages] == list(doctor.STACK)
    assert by_name["numpy"].status == doctor.NOTE
    assert by_name["mujoco"].status == doctor.WARNING
    assert by_name["torch"].status == doctor.MISSING
    assert by_name["gymnasium"].status == doctor.OK and by_name["gymnasium"].supported == ""
    assert report.warnings == [
        "mujoco 3.1.0 outside the supported range >=3.2",
        "torch not installed",
    ]
    assert report.exit_status == 1
    data = json.loads(json.dumps(report.to_json(), allow_nan=False))
    assert data["format"] == doctor.DOCTOR_FORMAT and data["exit_status"] == 1
    assert data["lock_file"] == str(lock) and data["gl"]["egl"] is None
    only_note = doctor.collect(
        lock,
        egl=False,
        version_of=lambda name: {"numpy": "2.4.6", "mink": "1.3"}.get(name, "4.1.0"),
        requirements=REQUIREMENTS,
    )
    assert only_note.warnings == [] and only_note.exit_status == 0
    assert doctor.collect(None, egl=False, requirements=REQUIREMENTS).lock is None


def test_cli_prints_the_warning_and_exits_1(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    real = doctor.installed_version
    monkeypatch.setattr(
        doctor, "installed_version", lambda name: "1.2" if name == "numpy" else real(name)
    )
    monkeypatch.setattr(doctor, "own_requirements", lambda: REQUIREMENTS)
    monkeypatch.setattr(doctor, "check_egl", lambda timeout: doctor.EGLCheck(True, 12.0))
    lock = tmp_path / "constraints.txt"
    lock.write_text("numpy==1.2\n")
    out_file = tmp_path / "doctor.json"
    code, out, _ = run(
        ["doctor", "--lock", str(lock), "--json", str(out_file)], capsys, monkeypatch
    )
    assert code == 1
    assert re.search(r"numpy +│ 1\.2 +│ >=1\.26 +│ 1\.2 +│ WARNING: 1\.2 outside", out)
    assert "works (12 ms)" in out
    lines = out.strip().splitlines()
    assert "1 warning(s): numpy 1.2 outside the supported range >=1.26" in lines[-2]
    data = json.loads(out_file.read_text())
    assert data["exit_status"] == 1 and len(data["warnings"]) == 1


def test_cli_end_to_end_names_every_package_and_its_version(tmp_path: Path) -> None:
    lock = tmp_path / "constraints.txt"
    lock.write_text("# made up\nnumpy==0.0.1\n")
    out_file = tmp_path / "doctor.json"
    done = cli(["doctor", "--lock", str(lock), "--json", str(out_file)], {"MUJOCO_GL": "egl"})
    data = json.loads(out_file.read_text())
    assert done.returncode == data["exit_status"] == (1 if data["warnings"] else 0)
    rows = {line.split("│")[1].strip(): line for line in done.stdout.splitlines() if "│" in line}
    for name in doctor.STACK:
        try:
            version = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            version = "not installed"
        assert version in rows[name]
    assert "differs from the lock (0.0.1)" in rows["numpy"]  # a note, not a warning
    assert not any(w.startswith("numpy") for w in data["warnings"])
    assert "MUJOCO_GL" in rows and "egl" in rows["MUJOCO_GL"]
    assert data["gl"]["MUJOCO_GL"] == "egl"
    assert data["python"]["version"] == ".".join(map(str, sys.version_info[:3]))


def test_cli_reports_a_missing_lock_file_as_bad_input(tmp_path: Path) -> None:
    done = cli(["doctor", "--lock", str(tmp_path / "none.txt")])
    assert done.returncode == 2
    assert done.stderr.startswith("error: ") and "cannot read file" in done.stderr


def test_egl_renders_a_frame(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MUJOCO_GL", "egl")
    check = doctor.check_egl()
    assert check.works, check.error
    assert check.milliseconds is not None and check.milliseconds > 0
    assert re.fullmatch(r"works \(\d+ ms\)", check.describe())


def test_egl_failures_are_reported_in_one_line() -> None:
    slow = doctor.check_egl(timeout=0.001)
    assert not slow.works and slow.error == "no frame within 0.001 s"
    absent = doctor.check_egl(python="/nonexistent/python")
    assert not absent.works and absent.error is not None and "cannot start" in absent.error
    assert doctor.last_line("Traceback\n  ...\nRuntimeError: no EGL\n\n") == "RuntimeError: no EGL"
    assert doctor.last_line("") == ""


def test_lock_file_is_looked_up_in_the_wheel_then_the_repository(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from mhandling.io import resources

    package = tmp_path / "mhandling"
    monkeypatch.setattr(resources, "_PACKAGE", package)
    assert resources.lock_file() is None
    (tmp_path / "scripts").mkdir()
    (tmp_path / "scripts" / "constraints.txt").write_text("numpy==2.4.5\n")
    assert resources.lock_file() == tmp_path / "scripts" / "constraints.txt"
    (package / "_data").mkdir(parents=True)
    (package / "_data" / "constraints.txt").write_text("numpy==2.4.5\n")
    assert resources.lock_file() == package / "_data" / "constraints.txt"


def test_without_an_installed_distribution_the_ranges_come_from_pyproject(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def not_installed(name: str) -> None:
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "distribution", not_installed)
    requirements, python, source = doctor.own_requirements()
    assert source == str(ROOT / "pyproject.toml") and python == ">=3.11"
    ranges = doctor.supported_ranges(requirements)
    assert set(doctor.STACK) - {"torch"} <= set(ranges) and "packaging" in ranges
