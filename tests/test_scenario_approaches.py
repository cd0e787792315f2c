"""Object types' grasp approaches in scenario files (mhandling.io.scenario.GraspApproach)."""

from __future__ import annotations

import copy
from typing import Any

import pytest
import yaml

from mhandling.errors import ScenarioError
from mhandling.io.resources import bundled_scenarios
from mhandling.io.scenario import GraspApproach, load_scenario, scenario_from_dict


def _base() -> dict[str, Any]:
    data = yaml.safe_load(bundled_scenarios()["two_arms_two_mobiles"].read_text())
    assert isinstance(data, dict)
    return data


def _with(approaches: Any) -> dict[str, Any]:
    data = copy.deepcopy(_base())
    data["object_types"]["cylinder"]["approaches"] = approaches
    return data


def test_approaches_are_read_per_grasp_and_default_to_none() -> None:
    sc = scenario_from_dict(
        _with({"side": {"point": [0, 0, 0.06], "tilt": 30}, "top": {"direction": [0, 0, -1]}}),
        "a.yaml",
    )
    approaches = sc.object_types["cylinder"].approaches
    assert approaches["side"] == GraspApproach(point=(0.0, 0.0, 0.06), tilt=30.0)
    assert approaches["top"] == GraspApproach(direction=(0.0, 0.0, -1.0))
    assert "bottom" not in approaches
    assert (
        load_scenario(bundled_scenarios()["two_arms_one_mobile"])
        .object_types["cylinder"]
        .approaches
        == {}
    )


def test_the_bundled_assembly_gives_its_parts_grasps_in_their_own_frames() -> None:
    sc = load_scenario(bundled_scenarios()["assembly"])
    for part in ("socket", "peg"):
        top = sc.object_types[part].approaches["top"]
        assert top.direction is not None and top.closing is not None and top.point is not None


@pytest.mark.parametrize(
    ("approaches", "entry", "problem"),
    [
        ({"knob": {"tilt": 10}}, "object_types.cylinder.approaches", "unknown grasp 'knob'"),
        ({"top": {"angle": 3}}, "object_types.cylinder.approaches.top", "unknown key 'angle'"),
        ({"top": {"direction": [0, 0, 0]}}, "approaches.top.direction", "the zero vector"),
        ({"top": {"point": [0, 0]}}, "approaches.top.point", "a list of 3 numbers"),
        (
            {"top": {"direction": [0, 0, -1], "closing": [0, 0, 2]}},
            "approaches.top.closing",
            "parallel to the direction",
        ),
        ({"side": {"tilt": 95}}, "approaches.side.tilt", "between -90 and 90"),
        ({"side": {"tilt": "steep"}}, "approaches.side.tilt", "expected a number"),
        (
            {"top": {"direction": [0, 0, -1], "tilt": 20}},
            "approaches.top.tilt",
            "only without a direction",
        ),
        ({"top": [0, 0, -1]}, "approaches.top", "expected a mapping"),
    ],
)
def test_bad_approaches_name_the_entry_and_the_problem(
    approaches: Any, entry: str, problem: str
) -> None:
    with pytest.raises(ScenarioError) as exc:
        scenario_from_dict(_with(approaches), "bad.yaml")
    text = str(exc.value)
    assert text.startswith("bad.yaml: ")
    assert entry in text and problem in text


def test_a_bad_approach_exits_2_with_one_line(
    tmp_path: Any, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import sys

    from mhandling.cli.app import main

    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(_with({"side": {"tilt": 120}})))
    monkeypatch.setattr(sys, "argv", ["mhandling", "graph", str(path), "--json", "-"])
    with pytest.raises(SystemExit) as exc:
        main()
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "approaches.side.tilt" in err[0] and "Traceback" not in err[0]
