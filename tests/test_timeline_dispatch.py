"""Timeline dispatch (the executor's default): each action starts once its plan predecessors
are done; the run's Gantt chart and per-arc times (issue 15)."""

from __future__ import annotations

import functools
import inspect
import io
from pathlib import Path
from typing import Any

import pytest
from rich.console import Console

from mhandling.cli import sim as cli_sim
from mhandling.io.resources import bundled_scenarios
from mhandling.io.scenario import load_scenario
from mhandling.options import Dispatch
from mhandling.pipeline import execute_plan, plan_with_kinematics, run_scenario
from mhandling.plans.plan import Action, ActionType, Command
from mhandling.sim.execution.dispatch import Dispatcher, timeline_nodes
from mhandling.sim.execution.executor import Executor
from mhandling.sim.execution.tasks import Task
from mhandling.sim.scene.builder import build_scene

MOVE, GRASP, UNGRASP = ActionType.MOVE, ActionType.GRASP, ActionType.UNGRASP

# A carries x to wx, where B takes it; C carries y alone. The paper's merge puts C's move in
# the command of the hand-over, which starts once A and B are free.
A_IN = Action(MOVE, "A", "x", "wx", 0.0, 1.0, True, 0)
B_IN = Action(MOVE, "B", "x", "wx", 1.0, 1.0, False, 0)
TAKE = Action(GRASP, "B", "x", "wx", 1.0, 2.0, step=0)
GIVE = Action(UNGRASP, "A", "x", "wx", 1.0, 2.0, step=0)
C_ALONE = Action(MOVE, "C", "y", "wy", 1.0, 2.0, True, 0)
COMMANDS = (Command(1, 0.0, (A_IN, B_IN)), Command(2, 1.0, (TAKE, GIVE, C_ALONE)))


def _queued(d: Dispatcher) -> dict[str, list[Action]]:
    return {ee: [q.action for q in queue] for ee, queue in d.queues.items()}


def _start_heads(d: Dispatcher, running: dict[str, Task]) -> None:
    for ee, queue in d.queues.items():
        if queue and ee not in running:
            running[ee] = Task(queue.popleft().action, 0, 0.0, 1.0)


def test_timeline_nodes_link_an_action_to_its_plan_predecessors() -> None:
    nodes = {n.item.action: n for n in timeline_nodes(COMMANDS, None)}
    uid = {a: n.item.uid for a, n in nodes.items()}
    # both halves of the hand-over wait for both approaches, and are each other's partner
    assert nodes[TAKE].deps == nodes[GIVE].deps == {uid[A_IN], uid[B_IN]}
    assert (nodes[TAKE].partner, nodes[GIVE].partner) == (uid[GIVE], uid[TAKE])
    # nothing in the plan comes before C's move, nor before the two approaches
    assert nodes[C_ALONE].deps == nodes[A_IN].deps == nodes[B_IN].deps == frozenset()


def test_timeline_dispatch_starts_an_action_once_its_predecessors_are_done() -> None:
    paper = Dispatcher("commands", "ABC")
    paper.add_plan(COMMANDS, None)
    paper.dispatch({})
    # the paper's rule: C waits for the hand-over's command, A and B being busy
    assert _queued(paper) == {"A": [A_IN], "B": [B_IN], "C": []}

    d = Dispatcher("timeline", "ABC")
    d.add_plan(COMMANDS, None)
    running: dict[str, Task] = {}
    d.dispatch(running)
    assert _queued(d) == {"A": [A_IN], "B": [B_IN], "C": [C_ALONE]}
    _start_heads(d, running)
    del running["A"]  # A is in place, B still on its way: neither half of the transfer goes
    assert not d.dispatch(running)
    assert _queued(d) == {"A": [], "B": [], "C": []}
    del running["B"]  # both in place: both halves go together
    assert d.dispatch(running)
    assert _queued(d) == {"A": [GIVE], "B": [TAKE], "C": []}
    assert d.waiting() and not d.lines["A"] and not d.lines["B"]


def test_timeline_is_the_default_dispatch() -> None:
    scene = build_scene(load_scenario(bundled_scenarios()["dual_arm_table"]))
    assert Executor(scene).dispatch == Dispatch.TIMELINE
    for fn in (run_scenario, execute_plan, cli_sim.run, cli_sim.run_command):
        assert inspect.signature(fn).parameters["dispatch"].default == "timeline", fn


@functools.cache
def _dual_arm_runs() -> dict[str, dict[str, Any]]:
    scenario = load_scenario(bundled_scenarios()["dual_arm_table"])
    planned = plan_with_kinematics(scenario)
    return {d: execute_plan(scenario, planned, dispatch=d) for d in ("commands", "timeline")}


def _action(report: dict[str, Any], kind: str, ee: str, obj: str) -> dict[str, Any]:
    return next(
        a
        for a in report["timeline"]["actions"]
        if (a["type"], a["ee"], a["object"]) == (kind, ee, obj) and not a["skipped"]
    )


def test_an_arm_does_not_wait_for_an_unrelated_command() -> None:
    # dual_arm_table: the paper's merge puts the right arm's move towards cylinder_flipped in
    # a command with the left arm's move of cylinder_upright, so under the command rule it
    # waits for the left arm's grasp; by the timeline it starts when its own release ends
    runs = _dual_arm_runs()
    for report in runs.values():
        assert len(report["delivered"]) == 3 and report["collisions"] == []
    paper, ours = runs["commands"], runs["timeline"]
    assert (paper["dispatch"], ours["dispatch"]) == ("commands", "timeline")

    def times(report: dict[str, Any]) -> tuple[float, float, float]:
        move = _action(report, "move", "right_arm", "cylinder_flipped")["executed_start"]
        release = _action(report, "ungrasp", "right_arm", "cylinder_upright")["executed_end"]
        other = _action(report, "grasp", "left_arm", "cylinder_upright")["executed_end"]
        return move, release, other

    move, release, other = times(ours)
    assert move == pytest.approx(release, abs=0.021) and move < other - 1.0
    move, release, other = times(paper)
    assert move >= other - 1e-6
    assert ours["executed_makespan"] < paper["executed_makespan"]


def test_the_run_report_gives_planned_and_executed_times_per_arc() -> None:
    report = _dual_arm_runs()["timeline"]
    plan = {o["name"]: o["steps"] for o in report["plan"]["objects"]}
    for name, result in report["objects"].items():
        rows = result["steps"]
        assert [(r["from"], r["to"]) for r in rows] == [(s["from"], s["to"]) for s in plan[name]]
        for row, step in zip(rows, plan[name], strict=True):
            assert (row["planned_start"], row["planned_end"]) == (step["start"], step["end"])
            for kind in ("planned", "executed"):
                start, end = row[f"{kind}_start"], row[f"{kind}_end"]
                assert row[f"{kind}_duration"] == pytest.approx(end - start, abs=1e-6)
        starts = [r["executed_start"] for r in rows]
        assert starts == sorted(starts) and starts[0] >= 0.0
        assert rows[-1]["executed_end"] <= result["delivered_at"] + 1e-6


def test_run_draws_the_plan_above_the_executed_timeline(tmp_path: Path) -> None:
    out = tmp_path / "charts" / "run.png"
    console = Console(file=io.StringIO(), width=200)
    status = cli_sim.run_command("dual_arm_table", "kinematic", None, None, console, gantt=out)
    assert status == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"gantt chart -> {out}" in console.file.getvalue()  # type: ignore[attr-defined]


def test_a_gantt_path_that_cannot_be_written_is_refused_before_the_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from tests.test_bad_input import expect_error

    blocker = tmp_path / "file"
    blocker.write_text("")
    expect_error(
        ["run", "dual_arm_table", "--gantt", str(blocker / "run.png")],
        [str(blocker / "run.png"), "cannot write"],
        capsys,
        monkeypatch,
    )
