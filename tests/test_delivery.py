"""Every bundled scenario, run end to end in the kinematic mode (mhandling.sim.run): planned with
the kinematic check, executed in MuJoCo, every object delivered at its goal within the
executor's tolerances, and no collision recorded by the run's own check."""

from __future__ import annotations

import functools
from typing import Any

import pytest

from mhandling.resources import bundled_scenarios
from mhandling.scenario import Scenario, load_scenario
from mhandling.sim.execute import POS_TOLERANCE, ROT_TOLERANCE, Executor
from mhandling.sim.run import run_scenario

#: runs longer than about 20 s on this machine (whole run: scene, kinematic plan, execution)
SLOW = {"assembly_chain"}

SCENARIOS = [
    pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n
    for n in sorted(bundled_scenarios())
]


@functools.cache
def _scenario(name: str) -> Scenario:
    return load_scenario(bundled_scenarios()[name])


@pytest.mark.parametrize("name", SCENARIOS)
def test_the_kinematic_run_delivers_every_object_without_a_collision(name: str) -> None:
    scenario = _scenario(name)
    report: dict[str, Any] = run_scenario(scenario)
    queue = [o.name for o in scenario.objects]
    assert report["skipped"] == [], report["plan"]["objects"]
    assert report["undelivered"] == [], {
        n: r["failure"] for n, r in report["objects"].items() if not r["delivered"]
    }
    assert sorted(report["delivered"]) == sorted(queue)
    assert report["collisions"] == []
    for obj in queue:
        r = report["objects"][obj]
        assert r["delivered"] and r["failure"] == "", obj
        assert r["position_error"] <= POS_TOLERANCE, obj
        assert r["orientation_error"] <= ROT_TOLERANCE, obj
        assert r["delivered_at"] is not None
    assert 0.0 < report["executed_makespan"] <= max(
        r["delivered_at"] for r in report["objects"].values()
    )


def test_without_the_retreat_the_released_object_is_dragged_through_the_fingers(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # the run's collision check at work: when KL lets go of a cylinder on M1's tray and stays
    # where it is, M1 drives the cylinder out through KL's open fingers
    monkeypatch.setattr(Executor, "_add_retreat", lambda self, task: None)
    report = run_scenario(_scenario("two_arms_one_mobile"))
    assert report["collisions"], "expected the check to see the fingers in the cylinder"
    assert all("KL/gripper/" in c and "/cylinder_collision" in c for c in report["collisions"])
