"""``mhandling doctor``: what this installation runs on, and whether it is a supported one.

:func:`collect` gathers a :class:`Report`: Python and platform, mhandling's version, the
scientific stack (:data:`STACK`) against the supported ranges and the lock file, the OpenGL
variables and whether EGL renders. :meth:`Report.facts` and :attr:`Package.verdict` are what
``mhandling doctor`` (:mod:`mhandling.cli.doctor`) prints as tables;
:meth:`Report.to_json` gives format ``mhandling-doctor/1``. See
docs/development.md#versions-supported-locked-upgrading.
"""

from __future__ import annotations

import importlib.metadata
import json
import os
import platform
import subprocess
import sys
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from packaging.requirements import InvalidRequirement, Requirement
from packaging.specifiers import InvalidSpecifier, SpecifierSet
from packaging.utils import canonicalize_name
from packaging.version import InvalidVersion, Version

from mhandling.errors import InputError
from mhandling.io import jsonout
from mhandling.io.checks import read_text

#: The scientific stack whose versions the doctor reports, in the order it prints them.
STACK: tuple[str, ...] = (
    "mujoco",
    "mink",
    "ompl",
    "gymnasium",
    "stable-baselines3",
    "sb3-contrib",
    "torch",
    "ortools",
    "numpy",
    "networkx",
)

#: Format tag of :meth:`Report.to_json`.
DOCTOR_FORMAT = "mhandling-doctor/1"

#: Statuses of a package, from :func:`classify`.
OK, WARNING, NOTE, MISSING = "ok", "WARNING", "note", "missing"

#: Seconds the EGL check may take before it counts as failed.
EGL_TIMEOUT = 60.0

_PACKAGE = Path(__file__).resolve().parent

# Run by :func:`check_egl` in a child process with MUJOCO_GL=egl: prints the milliseconds that
# building the model, making the renderer and rendering one frame took.
_EGL_SCRIPT = """
import time
import mujoco
t0 = time.perf_counter()
model = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size=".1"/></worldbody></mujoco>')
data = mujoco.MjData(model)
mujoco.mj_forward(model, data)
renderer = mujoco.Renderer(model, 32, 32)
try:
    renderer.update_scene(data)
    frame = renderer.render()
finally:
    renderer.close()
if frame.max() == frame.min():
    raise SystemExit("rendered a blank frame")
print(1000 * (time.perf_counter() - t0))
"""


@dataclass(frozen=True)
class Package:
    """One package of the stack: installed, supported and locked version, and the verdict."""

    name: str
    version: str | None
    supported: str
    locked: str | None
    status: str
    message: str

    @property
    def verdict(self) -> str:
        """The status, with the reason unless it is :data:`OK`."""
        return self.status if self.status == OK else f"{self.status}: {self.message}"

    def to_json(self) -> dict[str, Any]:
        """The package as a JSON object."""
        return {
            "name": self.name,
            "version": self.version,
            "supported": self.supported or None,
            "locked": self.locked,
            "status": self.status,
            "message": self.message,
        }


@dataclass(frozen=True)
class EGLCheck:
    """The outcome of :func:`check_egl`: rendering time when it works, else the error."""

    works: bool
    milliseconds: float | None = None
    error: str | None = None

    def describe(self) -> str:
        """``works (N ms)`` or the error."""
        if self.works:
            return f"works ({self.milliseconds:.0f} ms)"
        return f"fails: {self.error}"


@dataclass
class Report:
    """Everything :func:`collect` found out; :attr:`warnings` decide the exit status."""

    python: str
    python_supported: str
    platform: str
    mhandling: str
    mhandling_location: str
    requirements_source: str
    lock: Path | None
    packages: list[Package]
    mujoco_gl: str | None
    pyopengl_platform: str | None
    egl: EGLCheck | None
    notes: list[str] = field(default_factory=list)

    @property
    def warnings(self) -> list[str]:
        """One short phrase per problem: a missing package, a version out of range, EGL."""
        found = []
        if self.python_supported and not _within(self.python, SpecifierSet(self.python_supported)):
            found.append(f"Python {self.python} outside {self.python_supported}")
        for p in self.packages:
            if p.status in (WARNING, MISSING):
                found.append(f"{p.name} {p.message}")
        if self.egl is not None and not self.egl.works:
            found.append(f"EGL rendering fails ({self.egl.error})")
        return found

    def facts(self) -> list[tuple[str, str]]:
        """The environment as ``(fact, value)`` rows: Python (and its supported range),
        platform, mhandling, where the ranges were read, the lock file, the OpenGL variables
        and the EGL check."""
        python = self.python
        if self.python_supported:
            ok = _within(self.python, SpecifierSet(self.python_supported))
            python += f" (supported {self.python_supported}{'' if ok else ': WARNING outside'})"
        egl = "not checked" if self.egl is None else self.egl.describe()
        return [
            ("Python", python),
            ("platform", self.platform),
            ("mhandling", f"{self.mhandling} ({self.mhandling_location})"),
            ("supported ranges", self.requirements_source),
            ("lock file", "no lock file found" if self.lock is None else str(self.lock)),
            ("MUJOCO_GL", self.mujoco_gl or "unset"),
            ("PYOPENGL_PLATFORM", self.pyopengl_platform or "unset"),
            ("EGL rendering", egl),
        ]

    @property
    def exit_status(self) -> int:
        """0 when everything is supported and EGL works, else 1."""
        return 1 if self.warnings else 0

    def to_json(self) -> dict[str, Any]:
        """The facts as a JSON object (format :data:`DOCTOR_FORMAT`)."""
        return {
            "format": DOCTOR_FORMAT,
            "python": {
                "version": self.python,
                "supported": self.python_supported or None,
                "platform": self.platform,
            },
            "mhandling": {"version": self.mhandling, "location": self.mhandling_location},
            "requirements_source": self.requirements_source,
            "lock_file": None if self.lock is None else str(self.lock),
            "packages": [p.to_json() for p in self.packages],
            "gl": {
                "MUJOCO_GL": self.mujoco_gl,
                "PYOPENGL_PLATFORM": self.pyopengl_platform,
                "egl": None
                if self.egl is None
                else {
                    "works": self.egl.works,
                    "milliseconds": self.egl.milliseconds,
                    "error": self.egl.error,
                },
            },
            "notes": self.notes,
            "warnings": self.warnings,
            "exit_status": self.exit_status,
        }

    def write(self, path: Path) -> None:
        """Write :meth:`to_json` to ``path`` (strict JSON: no NaN or infinity)."""
        jsonout.write(path, self.to_json())


def _within(version: str, specifiers: SpecifierSet) -> bool:
    """Whether ``version`` satisfies ``specifiers``; pre-releases count like releases."""
    try:
        return specifiers.contains(Version(version), prereleases=True)
    except InvalidVersion:
        return False


def _same_version(installed: str, locked: str) -> bool:
    """Whether ``installed`` is what the lock's ``==locked`` admits (a local build such as
    ``2.13.0+cpu`` matches a lock of ``2.13.0``, as pip's constraint does)."""
    try:
        return Version(installed) in SpecifierSet(f"=={locked}")
    except (InvalidVersion, InvalidSpecifier):
        return installed == locked


def classify(
    version: str | None, supported: SpecifierSet | None, locked: str | None
) -> tuple[str, str]:
    """The status of an installed ``version`` (``None``: not installed) and why.

    Returns:
        ``(status, message)``: :data:`MISSING`; :data:`WARNING` when the version is outside
        ``supported`` (or not a PEP 440 version while a range is given); :data:`NOTE` when it is
        within the range but differs from ``locked``; else :data:`OK`.
    """
    if version is None:
        return MISSING, "not installed"
    if supported is not None and str(supported) and not _within(version, supported):
        return WARNING, f"{version} outside the supported range {supported}"
    if locked is not None and not _same_version(version, locked):
        return NOTE, f"{version} differs from the lock ({locked})"
    return OK, ""


def supported_ranges(requirements: Iterable[str]) -> dict[str, SpecifierSet]:
    """The version range of each required distribution, by canonical name.

    Requirements of extras (``extra == 'dev'``) and those whose markers do not hold here are
    left out; several requirements of one name are intersected.
    """
    ranges: dict[str, SpecifierSet] = {}
    for text in requirements:
        req = Requirement(text)
        if req.marker is not None and not req.marker.evaluate({"extra": ""}):
            continue
        name = canonicalize_name(req.name)
        ranges[name] = ranges.get(name, SpecifierSet()) & req.specifier
    return ranges


def read_lock(path: Path) -> dict[str, str]:
    """The pinned versions (``name==version`` lines) of a pip constraints file, by canonical
    name; comments, blank lines, options (``-c``, ``--index-url``) and unpinned lines are
    skipped.

    Raises:
        InputError: the file cannot be read or a line is not a requirement.
    """
    text = read_text(path, InputError)
    pins: dict[str, str] = {}
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line or line.startswith("-"):
            continue
        try:
            req = Requirement(line)
        except InvalidRequirement as exc:
            raise InputError(str(path), f"line {number}", f"not a requirement ({exc})") from None
        if req.marker is not None and not req.marker.evaluate({"extra": ""}):
            continue
        exact = [s.version for s in req.specifier if s.operator in ("==", "===")]
        if exact:
            pins[canonicalize_name(req.name)] = exact[0]
    return pins


def installed_version(name: str) -> str | None:
    """The installed version of distribution ``name``, ``None`` when it is not installed."""
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


def own_requirements() -> tuple[list[str], str, str]:
    """mhandling's requirements, its supported Python range and where both were read.

    From the installed distribution's metadata; from ``pyproject.toml`` next to the package
    when mhandling is not installed.
    """
    try:
        dist = importlib.metadata.distribution("mhandling")
    except importlib.metadata.PackageNotFoundError:
        import tomllib

        pyproject = _PACKAGE.parent / "pyproject.toml"
        project = tomllib.loads(pyproject.read_text())["project"]
        return list(project["dependencies"]), project.get("requires-python", ""), str(pyproject)
    source = f"metadata of the installed mhandling {dist.version}"
    origin = _install_origin(dist)
    if origin is not None:
        source += f" (editable install of {origin})"
    python = dist.metadata.json.get("requires_python", "")
    return list(dist.requires or []), str(python), source


def _install_origin(dist: importlib.metadata.Distribution) -> str | None:
    """The source folder of an editable install (PEP 610 ``direct_url.json``), else ``None``."""
    text = dist.read_text("direct_url.json")
    if not text:
        return None
    try:
        data = json.loads(text)
    except ValueError:
        return None
    url = data.get("url", "")
    if not data.get("dir_info", {}).get("editable") or not url.startswith("file://"):
        return None
    from urllib.parse import unquote, urlparse

    return unquote(urlparse(url).path)


def check_egl(timeout: float = EGL_TIMEOUT, python: str | None = None) -> EGLCheck:
    """Render one small frame with MuJoCo in a child process with ``MUJOCO_GL=egl``.

    Args:
        timeout: Seconds before the child is stopped and the check fails.
        python: The interpreter of the child (default: this one).
    """
    env = dict(os.environ, MUJOCO_GL="egl", PYOPENGL_PLATFORM="egl")
    try:
        done = subprocess.run(
            [python or sys.executable, "-c", _EGL_SCRIPT],
            capture_output=True,
            text=True,
            timeout=timeout,
            env=env,
            check=False,
        )
    except subprocess.TimeoutExpired:
        return EGLCheck(False, error=f"no frame within {timeout:g} s")
    except OSError as exc:
        return EGLCheck(False, error=f"cannot start {python or sys.executable} ({exc.strerror})")
    if done.returncode != 0:
        return EGLCheck(False, error=last_line(done.stderr) or f"exit status {done.returncode}")
    try:
        return EGLCheck(True, milliseconds=round(float(last_line(done.stdout)), 1))
    except ValueError:
        return EGLCheck(False, error=f"unexpected output {last_line(done.stdout)!r}")


def last_line(text: str) -> str:
    """The last line of ``text`` that is not blank, stripped ('' when there is none)."""
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    return lines[-1] if lines else ""


def collect(
    lock: Path | None,
    *,
    egl: bool = True,
    egl_timeout: float = EGL_TIMEOUT,
    version_of: Callable[[str], str | None] | None = None,
    requirements: tuple[list[str], str, str] | None = None,
) -> Report:
    """Gather the facts of this installation.

    Args:
        lock: The lock file to compare with (``None``: there is none).
        egl: Whether to try EGL rendering (:func:`check_egl`).
        egl_timeout: Seconds the EGL check may take.
        version_of: Installed version of a distribution, ``None`` when missing (default:
            :func:`installed_version`).
        requirements: ``(requirements, Python range, source)`` instead of
            :func:`own_requirements`.
    """
    import mhandling

    version_of = version_of or installed_version
    reqs, python_range, source = requirements or own_requirements()
    ranges = supported_ranges(reqs)
    pins = read_lock(lock) if lock is not None else {}
    packages = []
    for name in STACK:
        key = canonicalize_name(name)
        version = version_of(name)
        supported = ranges.get(key)
        status, message = classify(version, supported, pins.get(key))
        packages.append(
            Package(
                name=name,
                version=version,
                supported=str(supported) if supported is not None else "",
                locked=pins.get(key),
                status=status,
                message=message,
            )
        )
    notes = []
    missing_pins = [p.name for p in packages if lock is not None and p.locked is None]
    if missing_pins:
        notes.append(f"not in the lock: {', '.join(missing_pins)}")
    return Report(
        python=platform.python_version(),
        python_supported=python_range,
        platform=f"{platform.python_implementation()} on {platform.platform()}",
        mhandling=mhandling.__version__,
        mhandling_location=str(_PACKAGE),
        requirements_source=source,
        lock=lock,
        packages=packages,
        mujoco_gl=os.environ.get("MUJOCO_GL"),
        pyopengl_platform=os.environ.get("PYOPENGL_PLATFORM"),
        egl=check_egl(egl_timeout) if egl else None,
        notes=notes,
    )
