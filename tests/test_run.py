"""Runs of scenarios: videos (mhandling.sim.video), reports (mhandling.pipeline) and the
``mhandling run`` command that prints them (mhandling.cli.sim)."""

from __future__ import annotations

import functools
import io
import json
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pytest
import yaml
from rich.console import Console

from mhandling.cli import sim as cli_sim
from mhandling.cli.sim import run_command
from mhandling.errors import MhandlingError
from mhandling.io.resources import bundled_scenarios
from mhandling.io.scenario import Scenario, load_scenario, scenario_from_dict
from mhandling.pipeline import (
    RUN_FORMAT,
    RunModeError,
    plan_with_kinematics,
    run_scenario,
)
from mhandling.sim.execution import traffic
from mhandling.sim.execution.executor import execute_kinematic
from mhandling.sim.video import VideoRecorder, expected_frames
from mhandling.sim.worlds.kinematic import KinematicWorld

DT = 0.02


def _one_object_data() -> dict:
    data = yaml.safe_load(bundled_scenarios()["two_arms_two_mobiles"].read_text())
    data["objects"] = data["objects"][:1]
    return data


def _one_object() -> Scenario:
    """``two_arms_two_mobiles`` with only object1 in the queue (about 25 s simulated)."""
    return scenario_from_dict(_one_object_data(), str(bundled_scenarios()["two_arms_two_mobiles"]))


def test_a_run_is_recorded_at_a_fixed_frame_rate(tmp_path: Path) -> None:
    planned = plan_with_kinematics(_one_object())
    plan, scene = planned.plan, planned.scene
    out = tmp_path / "sub" / "run.mp4"
    with VideoRecorder(scene.model, out, fps=5, width=160, height=120) as rec:
        report = execute_kinematic(scene, plan, dt=DT, on_step=rec)
    assert report.delivered == ("object1",)
    n = expected_frames(report.steps * DT, 5)
    assert rec.frames == n > 50
    assert out.stat().st_size > 10_000
    with imageio.get_reader(out) as reader:  # its length is unknown: list() would fail
        frames = [f for f in reader]
    assert len(frames) == n
    assert frames[0].shape == (120, 160, 3)
    assert len({f.tobytes() for f in frames}) > n // 2  # things move
    assert float(np.abs(frames[0].astype(int) - frames[n // 2].astype(int)).mean()) > 0.5


@functools.cache
def _full_report() -> str:
    return json.dumps(
        run_scenario(
            load_scenario(bundled_scenarios()["two_arms_two_mobiles"]), durations="nominal"
        )
    )


def test_run_scenario_reports_the_executed_plan_as_json() -> None:
    text = _full_report()
    report = json.loads(text)
    assert json.dumps(report) == text
    json.dumps(report, allow_nan=False)  # strict JSON: no Infinity
    assert report["format"] == RUN_FORMAT and report["mode"] == "kinematic"
    assert report["delivered"] == ["object1", "object2", "object3"]
    assert report["undelivered"] == [] and report["skipped"] == []
    assert report["executed_makespan"] > 0
    assert report["plan"]["format"] == "mhandling-plan/1"
    assert report["plan"]["makespan"] == report["planned_makespan"] > 0
    assert report["video"] is None and report["collisions"] == []
    for name, r in report["objects"].items():
        assert r["delivered"] and r["failure"] == "", name
        assert r["delivered_at"] <= report["executed_makespan"] + 1e-6
        assert len(r["pose"]["position"]) == 3 and len(r["pose"]["quaternion"]) == 4
    timeline = report["timeline"]
    assert set(timeline["end_effectors"]) == {"table_left", "KL", "M1", "M2", "KR", "table_right"}
    for ee, occ in timeline["end_effectors"].items():
        assert len(occ["planned"]) == len(occ["executed"]), ee
        for interval in occ["executed"]:
            assert interval["end"] is None or interval["start"] <= interval["end"]
    # every object ends on the right table, held to the end
    right = timeline["end_effectors"]["table_right"]["executed"]
    assert [(i["object"], i["end"]) for i in right] == [(f"object{k}", None) for k in (1, 2, 3)]
    actions = timeline["actions"]
    n_actions = sum(len(c["actions"]) for c in report["plan"]["commands"])
    assert len(actions) == n_actions
    assert all(a["executed_start"] is not None and not a["skipped"] for a in actions)
    for ee in timeline["end_effectors"]:  # each end-effector runs its actions in order
        starts = [a["executed_start"] for a in actions if a["ee"] == ee]
        assert starts == sorted(starts), ee
    # the two swaps of exchange areas are resolved by M2 waiting beside M1's spot (staging),
    # then M2 gives way to M1 for object3
    parking = [(p["ee"], p["for"], p["staging"]) for p in timeline["parking"]]
    assert parking == [("M2", "M1", True), ("M2", "M1", True), ("M2", "M1", False)]
    assert timeline["events"] and report["steps"] > 0


def test_an_unknown_mode_is_refused() -> None:
    sc = _one_object()
    with pytest.raises(RunModeError, match="unknown mode 'dynamic'; choose one of") as info:
        run_scenario(sc, mode="dynamic")
    assert isinstance(info.value, MhandlingError)
    with pytest.raises(RunModeError, match="kinematic, physics"):
        run_command("two_arms_two_mobiles", "dynamic", None, None, Console(file=io.StringIO()))


def test_run_command_prints_a_summary_and_writes_the_report(tmp_path: Path) -> None:
    out = tmp_path / "out" / "report.json"
    buf = io.StringIO()
    console = Console(file=buf, width=120)
    assert (
        run_command("two_arms_two_mobiles", "kinematic", None, out, console, durations="nominal")
        == 0
    )
    report = json.loads(out.read_text())
    assert report["delivered"] == ["object1", "object2", "object3"]
    printed = buf.getvalue()
    assert "executed makespan" in printed and "delivered 3, undelivered 0" in printed
    assert "at [s]" in printed


def test_run_command_exits_1_when_an_object_is_not_delivered(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # as in test_execute: with no room to give way, object1's base motion fails (by the paper's
    # command rule: the timeline dispatch waits 120 s for a parking pose first)
    monkeypatch.setattr(traffic, "PARK_RANGE", 0.05)
    path = tmp_path / "one.yaml"
    data = yaml.safe_load(bundled_scenarios()["two_arms_two_mobiles"].read_text())
    data["objects"] = data["objects"][:1]
    path.write_text(yaml.safe_dump(data))
    out = tmp_path / "report.json"
    buf = io.StringIO()
    console = Console(file=buf, width=160)
    code = run_command(
        str(path), "kinematic", None, out, console, dispatch="commands", durations="nominal"
    )
    assert code == 1
    report = json.loads(out.read_text())
    assert report["delivered"] == [] and report["undelivered"] == ["object1"]
    assert report["objects"]["object1"]["delivered_at"] is None
    assert "parking" in report["objects"]["object1"]["failure"]
    skipped = [a for a in report["timeline"]["actions"] if a["skipped"]]
    assert skipped and all(a["object"] == "object1" for a in skipped)
    assert "undelivered 1" in buf.getvalue()


def test_run_command_exits_1_on_a_collision_and_lists_them(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # every contact of object1 counts (not only those deeper than 5 mm): it is delivered, but
    # it touches its tables and M1's tray while it is handed over, two collisions in all
    monkeypatch.setattr(KinematicWorld, "penetration", -1e-3)
    monkeypatch.setattr(cli_sim, "LISTED", 1)
    path = tmp_path / "one.yaml"
    path.write_text(yaml.safe_dump(_one_object_data()))
    out = tmp_path / "report.json"
    buf = io.StringIO()
    assert (
        run_command(
            str(path), "kinematic", None, out, Console(file=buf, width=160), durations="nominal"
        )
        == 1
    )
    report = json.loads(out.read_text())
    assert report["delivered"] == ["object1"] and report["undelivered"] == []
    first, _ = report["collisions"]
    printed = buf.getvalue()
    assert "delivered 1, undelivered 0, skipped 0; 2 collision(s)" in printed
    listed = [line for line in printed.splitlines() if line.startswith("collision ")]
    assert listed == [f"collision {first}"]  # after the summary (the progress shows each)
    assert "and 1 more collision(s)" in printed


def test_an_object_no_feasible_path_delivers_stops_the_run_with_the_arc_and_cause(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    # KL may only take the cylinders from the side, which it cannot do low over the table:
    # no run starts, and the message names the object, the rejected arc and why
    from tests.test_bad_input import expect_error

    path = bundled_scenarios()["two_arms_two_mobiles"]
    data = yaml.safe_load(path.read_text())
    data["objects"] = data["objects"][:1]
    for ee in data["end_effectors"]:
        if ee["name"] == "KL":
            ee["grasps"] = {"cylinder": ["side"]}
    bad = tmp_path / "side_only.yaml"
    bad.write_text(yaml.safe_dump(data))
    expect_error(
        ["run", str(bad)],
        [
            str(bad),
            "object 'object1' cannot be delivered",
            "table_left/bottom@left_table -> KL/side@left_table",
            "no inverse-kinematics solution",
        ],
        capsys,
        monkeypatch,
    )


def test_a_frame_sheet_shows_frames_spread_over_the_video(tmp_path: Path) -> None:
    from mhandling.sim.video import frame_sheet

    video = tmp_path / "grey.mp4"
    with imageio.get_writer(video, fps=10, macro_block_size=1) as w:
        for k in range(60):  # six seconds, getting brighter
            w.append_data(np.full((48, 64, 3), 4 * k, dtype=np.uint8))
    out = tmp_path / "sheet.png"
    times = frame_sheet(video, out, count=6, columns=3, fps=10)
    assert len(times) == 6 and times == sorted(times)
    assert times[0] < 1.0 and times[-1] == pytest.approx(5.9)
    sheet = imageio.imread(out)
    assert sheet.shape[1] > sheet.shape[0] > 100  # three columns, two rows
    with pytest.raises(MhandlingError, match="cannot read"):
        frame_sheet(tmp_path / "missing.mp4", out)
