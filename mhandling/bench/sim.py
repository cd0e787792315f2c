"""Simulation benchmark (``mhandling bench sim``): what a MuJoCo scene costs to build, step, and
check for arm collisions.

:func:`bench_sim` takes scene builders (name -> a function of no arguments returning an
:class:`mujoco.MjModel`) and measures per scene the build [ms], the median ``mj_step`` and
``mj_forward`` [µs] from the ``home`` keyframe with its controls held, and the median arm check
[µs] of :class:`ArmCollisionChecker` (a focused copy of the model,
:func:`mhandling.sim.collision.focus_model`) against the full ``mj_kinematics`` +
``mj_collision`` check, and whether both count the same contacts. Wall-clock medians on one
core; targets :data:`TARGET_STEP_US` and :data:`TARGET_CHECK_US` (reported, not enforced).
See docs/benchmarks.md and docs/conversion.md (focused collision models).
"""

from __future__ import annotations

import functools
import gc
import math
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np
from rich import box
from rich.console import Console
from rich.table import Table

from mhandling.errors import MhandlingError
from mhandling.sim.collision import collision_geoms, focus_model, subtree_mask

if TYPE_CHECKING:
    from mhandling.io.scenario import Scenario

TARGET_STEP_US = 500.0  #: target step cost of a factory with two arms and two mobiles [µs]
TARGET_CHECK_US = 20.0  #: target cost of one arm collision check [µs]
ARM_JOINTS = 7
DEFAULT_STEPS = 2000
DEFAULT_SETTLE = 500
DEFAULT_CHECKS = 2000

Builder = Callable[[], mujoco.MjModel]


class SimBenchError(MhandlingError):
    """A scene cannot be benchmarked (its builder failed or it has no usable arm)."""


@dataclass(frozen=True)
class SimBench:
    """The figures of one scene (times are medians, see the module text).

    Attributes:
        scene: The name the scene was given.
        bodies, geoms, actuators: Size of the model (the world body counted).
        build_ms: Time of one call of the builder [ms].
        step_us: Cost of one ``mj_step`` [µs].
        forward_us: Cost of one ``mj_forward`` [µs].
        contacts: Contacts in the settled state.
        warnings: MuJoCo warnings raised while stepping (instabilities, overflows).
        arm: Prefix of the arm that was checked (``""`` for an unprefixed one), ``None`` when the
            scene has no arm (and then every arm figure is ``None``).
        check_us: Cost of one :meth:`ArmCollisionChecker.check` [µs].
        full_check_us: Cost of the same check on the whole model [µs].
        colliding: Fraction of the random configurations that were in collision.
        agree: Whether both checks counted the same contacts on every configuration.
    """

    scene: str
    bodies: int
    geoms: int
    actuators: int
    build_ms: float
    step_us: float
    forward_us: float
    contacts: int
    warnings: int
    arm: str | None = None
    check_us: float | None = None
    full_check_us: float | None = None
    colliding: float | None = None
    agree: bool | None = None


def find_arm(model: mujoco.MjModel) -> str | None:
    """The prefix of the first arm of the model, or ``None`` when it has no arm.

    An arm is a joint named ``joint1`` or ending in ``/joint1``, with the same prefix on
    ``joint2`` ... ``joint7``, all of them hinges. The prefix is ``""`` for an unprefixed arm,
    as in ``models/kuka_lwr4``. Otherwise it is ``"<end-effector>/"``, as in generated scenes.
    """
    for j in range(model.njnt):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or ""
        if name != "joint1" and not name.endswith("/joint1"):
            continue
        prefix = name[: -len("joint1")]
        ids = [_joint_id(model, f"{prefix}joint{i}") for i in range(1, ARM_JOINTS + 1)]
        if all(i >= 0 and model.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE for i in ids):
            return prefix
    return None


class ArmCollisionChecker:
    """Counts the penetrating contacts of one arm at a configuration (see the module text).

    Args:
        model: The scene; it is not changed (the checker works on a copy).
        arm: Prefix of the arm's joints (``"KL/"`` for ``KL/joint1`` ...); the first arm of the
            model (:func:`find_arm`) when ``None``.
        qpos: The positions of everything else (other robots, objects); the model's ``home``
            keyframe when ``None``, else its default pose. Change them with :meth:`set_qpos`.

    Raises:
        SimBenchError: The model has no such arm.
    """

    def __init__(
        self, model: mujoco.MjModel, arm: str | None = None, qpos: np.ndarray | None = None
    ) -> None:
        found = find_arm(model) if arm is None else arm
        if found is None:
            raise SimBenchError("the model has no arm (no joint named joint1 or <prefix>/joint1)")
        joints = [_joint_id(model, f"{found}joint{i}") for i in range(1, ARM_JOINTS + 1)]
        if any(j < 0 for j in joints):
            raise SimBenchError(f"the model has no joints {found}joint1 ... {found}joint7")
        self.arm = found
        self.source = model
        self.joints = np.array(joints)
        self.qpos_adr = model.jnt_qposadr[self.joints].copy()
        first = int(self.qpos_adr[0])
        contiguous = np.array_equal(self.qpos_adr, np.arange(first, first + ARM_JOINTS))
        self._index: slice | np.ndarray = (
            slice(first, first + ARM_JOINTS) if contiguous else self.qpos_adr
        )
        limited = model.jnt_limited[self.joints].astype(bool)
        ranges = model.jnt_range[self.joints].copy()
        ranges[~limited] = (-math.pi, math.pi)
        self.lower, self.upper = ranges[:, 0], ranges[:, 1]

        moving = subtree_mask(model, int(model.jnt_bodyid[self.joints[0]]))
        #: geoms that move with the arm and can collide (gripper included)
        self.arm_geoms = moving[model.geom_bodyid] & collision_geoms(model)
        self._full_data = mujoco.MjData(model)

        focused = focus_model(model, self.arm_geoms)
        self.model = focused.model
        self._filter = focused.needs_filter
        self.data = mujoco.MjData(self.model)
        self.set_qpos(_home_qpos(model) if qpos is None else qpos)

    def set_qpos(self, qpos: np.ndarray) -> None:
        """Place everything else (other robots, objects) at ``qpos`` (all of the model's)."""
        self.data.qpos[:] = qpos
        self._full_data.qpos[:] = qpos

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """A configuration drawn uniformly within the joint limits (±π for an unlimited joint)."""
        return rng.uniform(self.lower, self.upper)

    def check(self, q: np.ndarray) -> int:
        """The number of penetrating contacts involving the arm at joint angles ``q`` [rad]."""
        data = self.data
        data.qpos[self._index] = q
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_collision(self.model, data)
        if data.ncon == 0:
            return 0
        contact = data.contact
        if self._filter:
            return _count_arm_contacts(contact, self.arm_geoms)
        return int(np.count_nonzero(contact.dist < 0))

    def full_check(self, q: np.ndarray) -> int:
        """:meth:`check` done on the whole original model (the reference it is compared to)."""
        data = self._full_data
        data.qpos[self._index] = q
        mujoco.mj_kinematics(self.source, data)
        mujoco.mj_collision(self.source, data)
        if data.ncon == 0:
            return 0
        return _count_arm_contacts(data.contact, self.arm_geoms)


def bench_scene(
    name: str,
    builder: Builder,
    *,
    steps: int = DEFAULT_STEPS,
    settle: int = DEFAULT_SETTLE,
    checks: int = DEFAULT_CHECKS,
    seed: int = 0,
) -> SimBench:
    """Measure one scene (see the module text); ``checks=0`` skips the arm figures."""
    start = time.perf_counter()
    try:
        model = builder()
    except MhandlingError:
        raise
    except Exception as exc:
        raise SimBenchError(f"scene {name!r}: the builder failed: {exc}") from exc
    build_ms = (time.perf_counter() - start) * 1e3
    if not isinstance(model, mujoco.MjModel):
        raise SimBenchError(f"scene {name!r}: the builder returned {type(model).__name__}")

    data = mujoco.MjData(model)
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    if key >= 0:
        mujoco.mj_resetDataKeyframe(model, data, key)  # qpos and the controls that hold it
    for _ in range(settle):
        mujoco.mj_step(model, data)
    step_us = _median_us(lambda: mujoco.mj_step(model, data), max(steps, 1))
    warnings = int(sum(w.number for w in data.warning))
    forward_us = _median_us(lambda: mujoco.mj_forward(model, data), max(steps, 1))
    contacts = int(data.ncon)
    figures = SimBench(
        name,
        model.nbody,
        model.ngeom,
        model.nu,
        build_ms,
        step_us,
        forward_us,
        contacts,
        warnings,
    )
    arm = find_arm(model)
    if arm is None or checks <= 0:
        return figures

    checker = ArmCollisionChecker(model, arm, data.qpos.copy())
    rng = np.random.default_rng(seed)
    configurations = [checker.random_configuration(rng) for _ in range(checks)]
    counts = np.zeros(checks, dtype=int)
    full_counts = np.zeros(checks, dtype=int)
    check_us = _median_each_us(checker.check, configurations, counts)
    full_us = _median_each_us(checker.full_check, configurations, full_counts)
    return SimBench(
        **{
            **figures.__dict__,
            "arm": arm,
            "check_us": check_us,
            "full_check_us": full_us,
            "colliding": float(np.mean(counts > 0)),
            "agree": bool(np.array_equal(counts, full_counts)),
        }
    )


def bench_sim(
    builders: Mapping[str, Builder],
    *,
    steps: int = DEFAULT_STEPS,
    settle: int = DEFAULT_SETTLE,
    checks: int = DEFAULT_CHECKS,
    seed: int = 0,
    console: Console | None = None,
) -> list[SimBench]:
    """Benchmark each scene; print the figures (:func:`sim_table`, :func:`check_table`).

    Args:
        builders: Scene name -> a function of no arguments that builds the scene's
            :class:`mujoco.MjModel` (timed as the build).
        steps: Number of single ``mj_step`` calls timed (and of ``mj_forward`` calls).
        settle: Steps run before timing, from the ``home`` keyframe.
        checks: Random arm configurations checked (0: no arm figures).
        seed: Seed of the random configurations.
        console: Where the table goes; a new rich console on standard output when ``None``.

    Returns:
        The figures of each scene, in the order of ``builders``.
    """
    rows = [
        bench_scene(name, builder, steps=steps, settle=settle, checks=checks, seed=seed)
        for name, builder in builders.items()
    ]
    console = console if console is not None else Console()
    console.print(sim_table(rows))
    if any(r.arm is not None and r.check_us is not None for r in rows):
        console.print(check_table(rows))
    return rows


def _scene_table(title: str, caption: str) -> Table:
    """A figures table with its first column, the scene."""
    table = Table(
        title=title, box=box.SIMPLE_HEAD, pad_edge=False, collapse_padding=True, caption=caption
    )
    table.add_column("scene", overflow="fold", min_width=18)
    return table


def sim_table(rows: list[SimBench]) -> Table:
    """Build and simulation figures per scene, as a rich table (fits 80 columns)."""
    table = _scene_table(
        "MuJoCo scenes: build and simulation",
        f"medians; target: a factory of 2 arms and 2 mobiles steps in < {TARGET_STEP_US:.0f} µs",
    )
    for title in (
        "bodies",
        "geoms",
        "act",
        "build\n\\[ms]",
        "step\n\\[µs]",
        "forward\n\\[µs]",
        "contacts",
        "warn",
    ):
        table.add_column(title, justify="right", no_wrap=True)
    for r in rows:
        table.add_row(
            r.scene,
            str(r.bodies),
            str(r.geoms),
            str(r.actuators),
            f"{r.build_ms:.1f}",
            f"{r.step_us:.1f}",
            f"{r.forward_us:.1f}",
            str(r.contacts),
            f"[yellow]{r.warnings}[/yellow]" if r.warnings else "0",
        )
    return table


def check_table(rows: list[SimBench]) -> Table:
    """Arm check figures of the scenes with an arm; above :data:`TARGET_CHECK_US` in red."""
    table = _scene_table(
        "arm collision check (random configurations within the limits)",
        "medians; check: ArmCollisionChecker; full: mj_kinematics + mj_collision on the whole "
        f"model; target: check < {TARGET_CHECK_US:.0f} µs",
    )
    table.add_column("first joint", no_wrap=True)
    for title in ("check\n\\[µs]", "full\n\\[µs]", "colliding", "same\ncounts"):
        table.add_column(title, justify="right", no_wrap=True)
    for r in rows:
        if r.arm is None or r.check_us is None or r.full_check_us is None:
            continue
        check = f"{r.check_us:.1f}"
        table.add_row(
            r.scene,
            f"{r.arm}joint1",
            f"[red]{check}[/red]" if r.check_us > TARGET_CHECK_US else check,
            f"{r.full_check_us:.1f}",
            f"{100 * (r.colliding or 0.0):.0f}%",
            "yes" if r.agree else "[red]NO[/red]",
        )
    return table


def model_scene_builders(models_dir: Path | None = None) -> dict[str, Builder]:
    """A builder per ``models/<name>/scene.xml`` (loading the file), named ``<name>``."""
    if models_dir is None:
        from mhandling.io.resources import data_dir

        models_dir = data_dir("models")
    builders: dict[str, Builder] = {}
    for scene in sorted(models_dir.glob("*/scene.xml")):
        builders[scene.parent.name] = _xml_builder(scene)
    return builders


def scenario_builders(scenarios: Mapping[str, Scenario]) -> dict[str, Builder]:
    """A builder per scenario (building its scene with
    :func:`~mhandling.sim.scene.builder.build_scene`), under the same name."""
    return {name: functools.partial(_scene_model, s) for name, s in scenarios.items()}


def main() -> int:
    """``python -m mhandling.bench.sim``: benchmark the model scenes."""
    bench_sim(model_scene_builders())
    return 0


# --------------------------------------------------------------------------- helpers


def _scene_model(scenario: Scenario) -> mujoco.MjModel:
    from mhandling.sim.scene.builder import build_scene

    return build_scene(scenario).model


def _xml_builder(path: Path) -> Builder:
    def build() -> mujoco.MjModel:
        return mujoco.MjModel.from_xml_path(str(path))

    return build


def _joint_id(model: mujoco.MjModel, name: str) -> int:
    return int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name))


def _home_qpos(model: mujoco.MjModel) -> np.ndarray:
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    if key >= 0:
        return np.array(model.key_qpos[key])
    return np.array(model.qpos0)


def _count_arm_contacts(contact: mujoco.MjContact, arm_geoms: np.ndarray) -> int:
    geom = np.asarray(contact.geom).reshape(-1, 2)
    involved = arm_geoms[geom[:, 0]] | arm_geoms[geom[:, 1]]
    return int(np.count_nonzero(involved & (np.asarray(contact.dist) < 0)))


@contextmanager
def _no_gc() -> Iterator[None]:
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def _median_us(call: Callable[[], object], n: int) -> float:
    times = np.empty(n)
    clock = time.perf_counter_ns
    with _no_gc():
        for i in range(n):
            t0 = clock()
            call()
            times[i] = clock() - t0
    return float(np.median(times)) / 1e3


def _median_each_us(
    call: Callable[[np.ndarray], int], arguments: list[np.ndarray], results: np.ndarray
) -> float:
    times = np.empty(len(arguments))
    clock = time.perf_counter_ns
    with _no_gc():
        for i, argument in enumerate(arguments):
            t0 = clock()
            results[i] = call(argument)
            times[i] = clock() - t0
    return float(np.median(times)) / 1e3


if __name__ == "__main__":
    raise SystemExit(main())
