"""Dispatching a plan's commands by dependencies instead of the paper's command rule."""

from __future__ import annotations

import functools
import subprocess
import sys
from typing import Any

import pytest

from mhandling.io.resources import bundled_scenarios
from mhandling.io.scenario import load_scenario
from mhandling.pipeline import RunModeError, run_scenario
from mhandling.plans.plan import Action, ActionType
from mhandling.sim.execution.dispatch import parts
from mhandling.sim.execution.executor import ExecutionError, Executor
from mhandling.sim.execution.tasks import Queued
from mhandling.sim.scene.builder import build_scene


def _q(kind: ActionType, ee: str, obj: str) -> Queued:
    return Queued(Action(kind, ee, obj, "w"))


def test_a_command_splits_into_hand_overs_that_share_nothing() -> None:
    a = _q(ActionType.UNGRASP, "M1", "object1")
    b = _q(ActionType.GRASP, "KR", "object1")
    c = _q(ActionType.GRASP, "M2", "object2")
    d = _q(ActionType.UNGRASP, "KL", "object2")
    e = _q(ActionType.MOVE, "KL", "object3")  # KL again: joins the second hand-over
    assert parts((a, c, b, d, e)) == [(a, b), (c, d, e)]
    # an action linking two parts merges them, in the command's order
    f = _q(ActionType.MOVE, "KR", "object2")
    assert parts((a, c, b, f)) == [(a, c, b, f)]
    assert parts(()) == []


@functools.cache
def _run(name: str, dispatch: str) -> dict[str, Any]:
    return run_scenario(
        load_scenario(bundled_scenarios()[name]), dispatch=dispatch, durations="nominal"
    )


@pytest.mark.parametrize("name", ["two_arms_one_mobile", "simple_factory"])
def test_dispatch_by_dependencies_delivers_sooner_and_collides_with_nothing(name: str) -> None:
    paper, ours = _run(name, "commands"), _run(name, "dependencies")
    assert (paper["dispatch"], ours["dispatch"]) == ("commands", "dependencies")
    objects = [o.name for o in load_scenario(bundled_scenarios()[name]).objects]
    for report in (paper, ours):
        assert report["delivered"] == objects and report["collisions"] == []
    # the same plan; independent hand-overs no longer wait for each other
    assert ours["plan"] == paper["plan"]
    assert ours["executed_makespan"] < paper["executed_makespan"]


def test_an_unknown_dispatch_is_refused() -> None:
    scene = build_scene(load_scenario(bundled_scenarios()["two_arms_one_mobile"]))
    with pytest.raises(ExecutionError, match="unknown dispatch"):
        Executor(scene, dispatch="fastest")
    with pytest.raises(RunModeError, match="unknown dispatch 'fastest'"):
        run_scenario(load_scenario(bundled_scenarios()["two_arms_one_mobile"]), dispatch="fastest")
    cli = [
        sys.executable,
        "-m",
        "mhandling.cli.app",
        "run",
        "two_arms_one_mobile",
        "--dispatch",
        "x",
    ]
    out = subprocess.run(cli, capture_output=True, text=True, check=False)
    assert out.returncode == 2
    assert "unknown dispatch 'x'" in out.stderr + out.stdout and "Traceback" not in out.stderr
