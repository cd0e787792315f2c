"""Scenes built from scenario files: every bundled one compiles, steps a simulated minute without
MuJoCo warnings, and maps the scenario's names onto its bodies, sites and joints."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import copy
import sys
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest
import yaml

from mhandling.cli.app import main
from mhandling.errors import ScenarioError
from mhandling.io.resources import bundled_scenarios
from mhandling.io.scenario import load_scenario, scenario_from_dict
from mhandling.sim.scene import names
from mhandling.sim.scene.builder import Scene, build_scene, raise_on_warnings
from mhandling.sim.scene.builder import geom_entity as scene_entity

SCENARIOS = sorted(bundled_scenarios())
_CACHE: dict[str, Scene] = {}


def scene_of(name: str) -> Scene:
    if name not in _CACHE:
        _CACHE[name] = build_scene(load_scenario(bundled_scenarios()[name]))
    return _CACHE[name]


@pytest.mark.parametrize("name", SCENARIOS)
def test_scene_steps_a_simulated_minute_without_warnings(name: str) -> None:
    scene = scene_of(name)
    model, data = scene.model, scene.data_at_home()
    rng = np.random.default_rng(7)
    lo, hi = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    steps_per_change = int(0.25 / model.opt.timestep)
    for i in range(int(60.0 / model.opt.timestep)):
        if i % steps_per_change == 0:  # small random controls around home
            noise = rng.uniform(-1, 1, model.nu) * 0.02 * (hi - lo)
            data.ctrl[:] = np.clip(scene.home_ctrl + noise, lo, hi)
        mujoco.mj_step(model, data)
    raise_on_warnings(scene, data)
    assert np.all(np.isfinite(data.qpos))
    # nothing fell off: every object stays within 5 cm of where it started
    for info in scene.objects.values():
        adr = model.jnt_qposadr[model.joint(info.joint).id]
        assert np.linalg.norm(data.qpos[adr : adr + 3] - scene.home[adr : adr + 3]) < 0.05


@pytest.mark.parametrize("name", SCENARIOS)
def test_scene_names_follow_the_scheme(name: str) -> None:
    scene = scene_of(name)
    model, data = scene.model, scene.data_at_home()
    sc = scene.scenario
    for ee in sc.end_effectors:
        info = scene.end_effectors[ee.name]
        for site in info.hold_sites:
            assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site) >= 0, site
        for joint in info.joints:
            assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint) >= 0, joint
        for act in info.actuators:
            assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, act) >= 0, act
        if info.model in names.ARM_MODELS:
            assert info.hold_site == names.tcp_site(ee.name)
        if info.model in names.BASE_MODELS:  # planar joints are world coordinates
            x, y = (
                data.qpos[model.jnt_qposadr[model.joint(j).id]]
                for j in names.base_joints(ee.name)[:2]
            )
            assert (x, y) == pytest.approx(ee.base[:2])
    for ws in sc.workspaces:
        site = data.site(names.workspace_site(ws.name))
        assert site.xpos == pytest.approx(ws.box.centre)
    for entry in sc.objects:
        info = scene.objects[entry.name]
        pos = data.body(info.body).xpos
        region = sc.workspace(entry.initial.workspace).box
        assert region.lo[0] - 1e-6 <= pos[0] <= region.hi[0] + 1e-6
        assert region.lo[1] - 1e-6 <= pos[1] <= region.hi[1] + 1e-6
        for ee, weld in info.welds.items():
            assert model.equality(weld).id >= 0 and not data.eq_active[model.equality(weld).id]
            assert scene.end_effectors[ee].active


@pytest.mark.parametrize("name", SCENARIOS)
def test_written_xml_compiles_to_the_same_model(name: str, tmp_path: Path) -> None:
    scene = scene_of(name)
    path = tmp_path / "scene.xml"
    path.write_text(scene.to_xml())
    again = mujoco.MjModel.from_xml_path(str(path))
    assert (again.nq, again.nu, again.nbody, again.neq) == (
        scene.model.nq,
        scene.model.nu,
        scene.model.nbody,
        scene.model.neq,
    )
    assert again.key("home").qpos == pytest.approx(scene.home, abs=1e-4)  # XML keeps 6 digits


def test_objects_rest_on_their_holders_turned_by_their_grasp() -> None:
    scene = scene_of("assembly")
    model, data = scene.model, scene.data_at_home()
    socket = data.body(scene.objects["socket"].body)
    peg = data.body(scene.objects["peg"].body)
    # the socket lies on its side (turned 90 deg about x): its axis is horizontal
    assert abs(socket.xmat.reshape(3, 3)[2, 2]) < 1e-6
    # so does the L-shaped peg, which would topple standing on its stem
    assert abs(peg.xmat.reshape(3, 3)[2, 2]) < 1e-6
    for _ in range(100):
        mujoco.mj_step(model, data)
    touching = {
        (scene_entity(model, data.contact[i].geom1), scene_entity(model, data.contact[i].geom2))
        for i in range(data.ncon)
    }
    assert ("table_left", "socket") in touching or ("socket", "table_left") in touching
    assert abs(data.body(scene.objects["peg"].body).xmat.reshape(3, 3)[2, 2]) < 1e-3  # still lying


def test_a_conveyors_pallet_starts_under_its_home_workspace() -> None:
    # assembly_chain: the plan has the pallet at belt1 at the start (its home); the scene's
    # home had it at the middle of the belt, and its first move took 5.8 s that no plan knew
    scene = scene_of("assembly_chain")
    data = scene.data_at_home()
    centre = scene.scenario.workspace("belt1").box.centre
    site = data.site(scene.end_effectors["conveyor"].hold_site).xpos
    assert site[:2] == pytest.approx(centre[:2], abs=1e-6)
    drive = scene.model.actuator("conveyor/pallet_drive").id
    slide = scene.model.joint("conveyor/pallet_slide").qposadr[0]
    assert scene.home_ctrl[drive] == pytest.approx(scene.home[slide])  # held there in dynamics
    for _ in range(100):
        mujoco.mj_step(scene.model, data)
    assert data.qpos[slide] == pytest.approx(scene.home[slide], abs=1e-3)


# ----------------------------------------------------------------- bad input


def two_mobiles() -> dict[str, Any]:
    return yaml.safe_load(bundled_scenarios()["two_arms_two_mobiles"].read_text())


def test_bodies_inside_each_other_are_refused() -> None:
    data = two_mobiles()
    m1 = next(e for e in data["end_effectors"] if e["name"] == "M1")
    m1["base"] = [-2.0, 0.0, 0.0, 90]  # under the left workbench
    with pytest.raises(
        ScenarioError,
        match=r"end_effectors\[0\] \(table_left\) and end_effectors\[2\] \(M1\): "
        "start inside each other",
    ):
        build_scene(scenario_from_dict(data, "crowded.yaml"))


def test_unknown_model_is_refused() -> None:
    data = two_mobiles()
    data["end_effectors"][1]["model"] = "kuka_iiwa_99"
    with pytest.raises(
        ScenarioError,
        match=r"end_effectors\[1\] \(KL\)\.model: unknown model 'kuka_iiwa_99' "
        r"\(known: .*kuka_lwr4",
    ):
        build_scene(scenario_from_dict(data, "x.yaml"))
    data = two_mobiles()
    data["object_types"]["cylinder"]["model"] = "teapot"
    with pytest.raises(
        ScenarioError, match=r"object_types\.cylinder\.model: unknown object model 'teapot'"
    ):
        build_scene(scenario_from_dict(data, "x.yaml"))


def test_scene_cli(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "scene.xml"
    monkeypatch.setattr(sys, "argv", ["mhandling", "scene", "dual_arm_table", "-o", str(out)])
    with pytest.raises(SystemExit) as exc:
        main()
    assert exc.value.code in (0, None)
    assert mujoco.MjModel.from_xml_path(str(out)).nkey == 1
    data = two_mobiles()
    data["end_effectors"][1]["model"] = "nope"
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(copy.deepcopy(data)))
    monkeypatch.setattr(sys, "argv", ["mhandling", "scene", str(bad), "-o", str(out)])
    with pytest.raises(SystemExit) as exc:
        main()
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert f"{bad}: end_effectors[1] (KL).model: unknown model 'nope'" in err


@pytest.mark.parametrize("name", SCENARIOS)
def test_render_writes_a_picture_of_each_bundled_factory(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from mhandling.sim.render import count_colours, is_blank

    out = tmp_path / f"{name}.png"
    monkeypatch.setattr(
        sys,
        "argv",
        ["mhandling", "render", name, "-o", str(out), "--width", "320", "--height", "240"],
    )
    with pytest.raises(SystemExit) as exc:
        main()
    assert exc.value.code in (0, None)
    assert not is_blank(out)
    assert count_colours(out) > 200


def test_a_warning_while_building_is_a_failure() -> None:
    from mhandling.sim.scene.builder import mujoco_warnings_as_errors

    scenario = load_scenario(bundled_scenarios()["dual_arm_table"])
    spec = mujoco.MjSpec()  # no integrator set: attaching the arm warns of a conflict
    arm = mujoco.MjSpec.from_file(
        str(Path(__file__).parents[1] / "models" / "kuka_lwr4" / "kuka_lwr4.xml")
    )
    with (
        pytest.raises(ScenarioError, match="MuJoCo warns: Attach conflict"),
        mujoco_warnings_as_errors(scenario),
    ):
        spec.worldbody.add_frame().attach_body(arm.body("base"), "a/", "")
        spec.compile()
