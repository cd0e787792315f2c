"""The workspaces of every bundled scenario are reachable in its scene as declared, and a
scenario whose workspaces disagree with its geometry is refused."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from typing import Any

import numpy as np
import pytest
import yaml

from mhandling.errors import ScenarioError
from mhandling.io.resources import bundled_scenarios
from mhandling.io.scenario import load_scenario, scenario_from_dict
from mhandling.sim.kinematics.reachability import check_workspaces, require_reachable
from mhandling.sim.scene import names
from mhandling.sim.scene.builder import build_scene

SCENARIOS = sorted(bundled_scenarios())


@pytest.mark.parametrize("name", SCENARIOS)
def test_every_declared_workspace_is_reachable(name: str) -> None:
    scene = build_scene(load_scenario(bundled_scenarios()[name]))
    checks = require_reachable(scene)
    declared = {(w.name, e) for w in scene.scenario.workspaces for e in w.reached_by}
    assert {(c.workspace, c.ee) for c in checks} == declared
    model = scene.model
    for c in checks:
        info = scene.end_effectors[c.ee]
        if info.model in names.ARM_MODELS:  # the solution really puts the tcp at the centre
            data = scene.data_at_home()
            data.qpos[:] = c.q
            import mujoco

            mujoco.mj_forward(model, data)
            centre = np.asarray(scene.scenario.workspace(c.workspace).box.centre)
            assert np.linalg.norm(data.site(info.hold_site).xpos - centre) < 2e-3
            for j in info.joints:
                lo, hi = model.joint(j).range
                assert lo - 1e-6 <= data.qpos[model.joint(j).qposadr[0]] <= hi + 1e-6


def _scenario() -> dict[str, Any]:
    return yaml.safe_load(bundled_scenarios()["two_arms_two_mobiles"].read_text())


def test_a_workspace_out_of_an_arms_reach_is_refused() -> None:
    data = _scenario()
    # move the right exchange area 1.5 m away from KR but keep declaring that KR reaches it
    ws = next(w for w in data["workspaces"] if w["name"] == "right_exchange")
    ws["region"] = {"min": [-0.2, -0.2, 0.75], "max": [0.2, 0.2, 0.95]}
    ws["reached_by"] = ["KR", "M1", "M2"]
    scene = build_scene(scenario_from_dict(data, "far.yaml"))
    with pytest.raises(
        ScenarioError,
        match=r"far.yaml: workspaces\[2\] \(right_exchange\): KR does not reach its centre",
    ):
        require_reachable(scene)
    failing = {(c.workspace, c.ee) for c in check_workspaces(scene) if not c.ok}
    assert failing == {("right_exchange", "KR")}


def test_a_workspace_above_a_tray_is_refused() -> None:
    data = _scenario()
    for e in data["end_effectors"]:
        if e["name"] in ("M1", "M2"):
            e["model"] = "mobile_base"  # tray at 0.35 m, the exchange areas at 0.75 to 0.95 m
    scene = build_scene(scenario_from_dict(data, "low.yaml"))
    with pytest.raises(
        ScenarioError, match=r"M1 does not reach its centre .*its tray is at 0.35 m"
    ):
        require_reachable(scene)


def test_reach_cli_prints_a_cuboid_for_a_scenario_arm(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import sys

    from mhandling.cli.app import main

    monkeypatch.setattr(
        sys, "argv", ["mhandling", "reach", "dual_arm_table:left_arm", "--samples", "300"]
    )
    with pytest.raises(SystemExit) as exc:
        main()
    assert exc.value.code in (0, None)
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.strip().startswith("- {min:"))
    box = yaml.safe_load(line.strip())[0]
    lo, hi = np.asarray(box["min"]), np.asarray(box["max"])
    assert np.all(lo < hi)
    # the box lies in front of the arm (based at x -0.35, y -0.6, facing +y)
    assert lo[1] > -0.6 and hi[2] > 0.75
    monkeypatch.setattr(sys, "argv", ["mhandling", "reach", "dual_arm_table:table"])
    with pytest.raises(SystemExit) as exc:
        main()
    assert exc.value.code == 2
    assert "table is a table (table), not an arm" in capsys.readouterr().err
