"""A fresh install works: the wheel, built from this checkout and installed with the lock into a
new virtual environment, passes `mhandling doctor` and runs the main job from outside the
repository (no file of the checkout is used). Slow: it installs the whole scientific stack
(about a minute with a warm pip cache, several without)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from mhandling.doctor import read_lock

ROOT = Path(__file__).resolve().parents[1]
LOCK = ROOT / "scripts" / "constraints.txt"


def _run(args: list[str], cwd: Path, timeout: float) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["MUJOCO_GL"] = "egl"
    done = subprocess.run(
        args, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout, check=False
    )
    assert done.returncode == 0, (args, done.stdout[-3000:], done.stderr[-3000:])
    return done


def test_the_lock_pins_every_dependency_exactly() -> None:
    """Every line of the lock is ``name==version``, and every requirement of pyproject.toml
    (dev extras included) is pinned in it within its bounds."""
    from packaging.requirements import Requirement
    from packaging.utils import canonicalize_name
    from packaging.version import Version

    pins: dict[str, Version] = {}
    for line in LOCK.read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        name, sep, version = line.partition("==")
        assert sep and version.strip(), f"{LOCK}: {line!r} is not name==version"
        pins[canonicalize_name(name)] = Version(version)
    import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    required = [*project["dependencies"], *project["optional-dependencies"]["dev"]]
    for text in required:
        req = Requirement(text)
        assert str(req.specifier), f"{text}: no version bounds"
        name = canonicalize_name(req.name)
        assert name in pins, f"{req.name} is not in the lock"
        assert req.specifier.contains(pins[name], prereleases=True), (text, str(pins[name]))


@pytest.mark.slow
def test_the_wheel_runs_the_main_job_in_a_new_venv(tmp_path: Path) -> None:
    wheels = tmp_path / "wheels"
    _run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--quiet",
            "--no-deps",
            "-w",
            str(wheels),
            str(ROOT),
        ],
        cwd=tmp_path,
        timeout=600,
    )
    (wheel,) = wheels.glob("mhandling-*.whl")
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", str(venv)], cwd=tmp_path, timeout=300)
    python = venv / "bin" / "python"
    pip = [str(python), "-m", "pip", "install", "--quiet", "-c", str(LOCK)]
    _run([*pip, "--upgrade", "pip"], cwd=tmp_path, timeout=600)
    _run([*pip, "torch"], cwd=tmp_path, timeout=1200)  # the CPU build, as scripts/venv.sh
    _run([*pip, str(wheel)], cwd=tmp_path, timeout=1200)
    work = tmp_path / "elsewhere"
    work.mkdir()
    located = _run(
        [
            str(python),
            "-c",
            "import mhandling, mujoco; print(mhandling.__file__, mujoco.__version__)",
        ],
        cwd=work,
        timeout=300,
    ).stdout.split()
    assert Path(located[0]).is_relative_to(venv)  # not this checkout
    locked = read_lock(LOCK)
    assert located[1] == locked["mujoco"]
    mhandling = str(venv / "bin" / "mhandling")
    _run([mhandling, "doctor", "--json", "doctor.json"], cwd=work, timeout=300)
    doctor = json.loads((work / "doctor.json").read_text())
    assert Path(doctor["lock_file"]).is_relative_to(venv)  # the lock shipped in the wheel
    assert doctor["warnings"] == [] and doctor["gl"]["egl"]["works"]
    assert all(p["status"] == "ok" for p in doctor["packages"]), doctor["packages"]
    _run(
        [mhandling, "run", "two_arms_two_mobiles", "--json", "run.json", "--durations", "nominal"],
        cwd=work,
        timeout=1200,
    )
    report = json.loads((work / "run.json").read_text())
    assert report["delivered"] == ["object1", "object2", "object3"]
    assert report["undelivered"] == [] and report["collisions"] == []
