"""Simulation benchmark (mhandling.bench.sim): figures of model scenes and the arm checker."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # this may be the first test to import mujoco

import io
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
from rich.console import Console

from mhandling.bench import sim as bench

MODELS = Path(__file__).resolve().parent.parent / "models"
HOME = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 0.9, 0.0])
INTO_FLOOR = np.array([0.0, 2.0, 0.0, -2.0, 0.0, 0.0, 0.0])


def positive(x: float | None) -> bool:
    return x is not None and math.isfinite(x) and x > 0


def test_bench_sim_on_two_model_scenes() -> None:
    builders = bench.model_scene_builders(MODELS)
    assert {"kuka_lwr4", "objects"} <= set(builders)
    out = io.StringIO()
    rows = bench.bench_sim(
        {"kuka_lwr4": builders["kuka_lwr4"], "objects": builders["objects"]},
        steps=300,
        settle=100,
        checks=300,
        console=Console(file=out, width=100),
    )
    assert [r.scene for r in rows] == ["kuka_lwr4", "objects"]
    for r in rows:
        assert positive(r.build_ms) and positive(r.step_us) and positive(r.forward_us)
        assert r.bodies > 1 and r.geoms > 1 and r.warnings == 0
    arm, objects = rows
    assert arm.arm == "" and arm.actuators == 7
    assert positive(arm.check_us) and positive(arm.full_check_us)
    assert arm.colliding is not None and 0 < arm.colliding < 1
    assert arm.agree is True
    assert objects.arm is None and objects.check_us is None
    assert objects.contacts > 0  # objects resting on the floor
    text = out.getvalue()
    assert "kuka_lwr4" in text and "objects" in text and "check" in text


def test_checker_counts_arm_contacts_only() -> None:
    # a prefixed arm beside a free box that sinks into the floor: the box-floor contact is
    # not the arm's and must not be counted
    spec = mujoco.MjSpec.from_file(str(MODELS / "table" / "scene.xml"))
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    arm = mujoco.MjSpec.from_file(str(MODELS / "kuka_lwr4" / "kuka_lwr4.xml"))
    spec.worldbody.add_frame(pos=[1.2, 0, 0]).attach_body(arm.body("base"), "KL/", "")
    box = spec.worldbody.add_body(name="crate", pos=[1.2, 0.6, 0.05])
    box.add_freejoint()
    box.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.1, 0.1, 0.1])
    model = spec.compile()
    assert bench.find_arm(model) == "KL/"
    checker = bench.ArmCollisionChecker(model)
    assert checker.arm == "KL/"
    assert checker.check(HOME) == 0 == checker.full_check(HOME)
    assert checker.check(INTO_FLOOR) > 0
    assert checker.check(INTO_FLOOR) == checker.full_check(INTO_FLOOR)
    # the whole model does see the crate in the floor
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert data.ncon > 0
    # the model given is left as it was
    assert np.all(model.geom_contype[model.geom_contype != 0] == 1)
    rng = np.random.default_rng(1)
    for _ in range(200):
        q = checker.random_configuration(rng)
        assert np.all(q >= checker.lower) and np.all(q <= checker.upper)
        assert checker.check(q) == checker.full_check(q)


def test_scene_without_arm() -> None:
    model = mujoco.MjModel.from_xml_path(str(MODELS / "table" / "scene.xml"))
    assert bench.find_arm(model) is None
    with pytest.raises(bench.SimBenchError, match="no arm"):
        bench.ArmCollisionChecker(model)


def test_builder_failure_is_reported() -> None:
    def broken() -> mujoco.MjModel:
        return mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom/></worldbody>")

    with pytest.raises(bench.SimBenchError, match="'broken'"):
        bench.bench_scene("broken", broken, steps=10, settle=0, checks=0)


def test_scenario_builders_build_each_scenarios_scene() -> None:
    from mhandling.io.inputs import load_input

    scenario = load_input("dual_arm_table").scenario
    assert scenario is not None
    builders = bench.scenario_builders({"table": scenario})
    assert list(builders) == ["table"]
    model = builders["table"]()
    assert isinstance(model, mujoco.MjModel) and model.nbody > 1
