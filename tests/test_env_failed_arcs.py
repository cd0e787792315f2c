"""Arcs whose motion fails in the simulated modes: they fail at once when nothing will clear
the way, the environment masks them until the scene changes, and an episode that ends with
them masked says why; evaluations and comparisons that finish nothing say so."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from mhandling.baselines.compare import (
    Row,
    add_evaluation,
    expert_failure,
    read_table,
    write_tables,
)
from mhandling.baselines.evaluate import Evaluation, evaluate
from mhandling.envs.handling import HandlingEnv
from mhandling.errors import RunError
from mhandling.io.resources import bundled_scenarios
from mhandling.io.scenario import load_scenario
from mhandling.plans.plan import Step
from mhandling.sim.execution.executor import WAIT_LIMIT, Executor
from mhandling.sim.scene.builder import build_scene

#: object3 stands behind object1 and object2 on the left table of the Fig. 8 factory: the left
#: arm's side grasp of it hits them while they stand there
BEHIND = ("object3", "table_left/bottom@left_table", "KL/side@left_table")


def _action(env: HandlingEnv, obj: str, source: str, target: str) -> int:
    en = env.enumeration
    return next(
        k
        for k, (i, s, t) in enumerate(en.arcs)
        if en.objects[i] == obj and str(s) == source and str(t) == target
    )


def test_motion_durations_mask_an_arc_whose_conversion_fails() -> None:
    env = HandlingEnv("two_arms_two_mobiles", mode="kinematic")
    env.reset(seed=0)
    env.step(env.wait_action)  # the objects are released at 1 s
    assert not env.action_masks()[_action(env, *BEHIND)]


def test_a_single_step_blocked_by_objects_nobody_handles_fails_at_once() -> None:
    scene = build_scene(load_scenario(bundled_scenarios()["two_arms_two_mobiles"]))
    ex = Executor(scene, replan=False)
    obj, source, target = BEHIND
    arc = next(
        a for a in ex.domain.object(obj).arcs if str(a.source) == source and str(a.target) == target
    )
    ex.start_step(obj, Step(arc.source, arc.target, 0.0, arc.duration))
    done = ex.run_until_step_done()
    assert [d.ok for d in done] == [False]
    assert "object2" in done[0].failure or "object1" in done[0].failure
    assert ex.t < 1.0 < WAIT_LIMIT  # no waiting for objects that no running arc moves


def test_a_failed_arc_is_masked_and_refused_until_another_arc_ends() -> None:
    # nominal durations: with motion durations the arc's failed conversion drops it from the
    # start, and this is about an arc that fails while it runs
    env = HandlingEnv("two_arms_two_mobiles", mode="kinematic", durations="nominal")
    env.reset(seed=0)
    env.step(env.wait_action)  # the objects are released at 1 s
    k = _action(env, *BEHIND)
    assert env.action_masks()[k]
    env.step(k)
    _, _, _, _, info = env.step(env.wait_action)
    assert any(f.startswith("object3:") for f in info["failed"])
    assert not env.action_masks()[k]
    _, reward, _, _, info = env.step(k)
    assert info["invalid"] and reward == -env.invalid_penalty
    # the first object goes to the left arm: once that arc has ended, object3 may be tried again
    first = _action(env, "object1", "table_left/bottom@left_table", "KL/top@left_table")
    env.step(first)
    while env.core.moving.any():
        env.step(env.wait_action)
    assert k not in env._failed_arcs


def test_an_episode_ended_after_a_failed_motion_says_why_in_its_last_info() -> None:
    """The left arm's side grasp of object3 hits the objects in front (a motion error, not an
    injected one); the step limit comes before any other arc has ended."""
    env = HandlingEnv("two_arms_two_mobiles", mode="kinematic", max_steps=4, durations="nominal")
    env.reset(seed=0)
    env.step(env.wait_action)  # the objects are released at 1 s
    env.step(_action(env, *BEHIND))
    *_, trunc, info = env.step(env.wait_action)
    assert not trunc and info["failed"] and "failure" not in info  # named where it happens
    _, _, term, trunc, info = env.step(env.wait_action)
    assert trunc and not term and info["end"] == "step_limit" and not info["stuck"]
    obj, source, target = BEHIND
    assert info["failure"].startswith(f"{obj}: {source} -> {target}: ")
    assert " KL " in info["failure"] and (
        "object1" in info["failure"] or "object2" in info["failure"]
    )


def test_a_broken_arm_makes_the_evaluation_say_no_episode_finished_and_why() -> None:
    """KL is the only arm at the left table: with every motion of it failing, no object moves,
    and each episode runs to its step limit on refused actions."""
    ev = evaluate(
        "random", "TwoArmsTwoMobiles-v0", episodes=2, mode="kinematic",
        env_kwargs={"failures": ["ee=KL,times=0"], "max_steps": 50},
    )  # fmt: skip
    assert ev.success_rate == 0.0 and ev.ends == ("step_limit", "step_limit")
    assert all(f and "move KL " in f and "injected failure (ee=KL" in f for f in ev.failures)
    assert ev.failure is not None
    assert ev.failure.startswith(
        "no episode finished: 2 of 2 ended at the step limit; motion failed"
    )
    assert "injected failure (ee=KL,after=0,times=0)" in ev.failure


def test_a_comparison_fails_when_the_expert_finishes_no_episode() -> None:
    def row(policy: str, mode: str, makespan: float | None) -> Row:
        ev = _evaluation("A-v0", mode, makespan)
        if makespan is None:
            ev = replace(ev, ends=("stuck", "stuck"), failures=(None, None))
        return Row("A-v0", policy, mode, ev, None, None, None, "")

    weak = [row("expert", "abstract", 20.0), row("ppo", "abstract", None)]
    assert expert_failure(weak) is None  # a baseline may finish nothing
    broken = [*weak, row("expert", "kinematic", None)]
    assert expert_failure(broken) == (
        "expert on A-v0 (kinematic): no episode finished: 2 of 2 ended stuck "
        "(no arc could start, nothing to wait for)"
    )


def _evaluation(env: str, mode: str, makespan: float | None) -> Evaluation:
    spread = None if makespan is None else 0.5
    return Evaluation(
        "p", env, mode, 2, 0, makespan, spread, makespan, makespan, 1.0 if makespan else 0.0,
        0.0, 100.0, 10, (makespan, makespan),
    )  # fmt: skip


def test_an_evaluation_joins_a_committed_comparison(tmp_path: Path) -> None:
    def expert(env: str, makespan: float) -> Row:
        return Row(env, "expert", "abstract", _evaluation(env, "abstract", makespan), 1.0,
                   None, None, "")  # fmt: skip

    ppo = _evaluation("A-v0", "abstract", 21.0)
    rows = [
        expert("A-v0", 20.0),
        Row("A-v0", "maskable_ppo", "abstract", ppo, 1.05, 1000, 12.0, "met (<= 1.10)"),
        expert("B-v0", 30.0),
    ]
    write_tables(rows, tmp_path)
    add_evaluation(tmp_path, "expert", _evaluation("A-v0", "kinematic", 40.0))
    add_evaluation(tmp_path, "maskable_ppo", _evaluation("A-v0", "kinematic", 50.0))
    table = read_table(tmp_path / "comparison.csv")
    assert [(r["env"], r["policy"], r["mode"]) for r in table] == [
        ("A-v0", "expert", "abstract"),
        ("A-v0", "maskable_ppo", "abstract"),
        ("A-v0", "expert", "kinematic"),
        ("A-v0", "maskable_ppo", "kinematic"),
        ("B-v0", "expert", "abstract"),
    ]
    assert table[3]["ratio_to_expert"] == "1.250"  # to the expert of the same mode
    assert (
        "| A-v0 | maskable_ppo | kinematic | 50.00 ± 0.50 | 1.250 |"
        in (tmp_path / "comparison.md").read_text()
    )
    assert (tmp_path / "evaluations" / "A-v0" / "maskable_ppo-kinematic.json").is_file()
    # evaluated again: the row is replaced, its training kept
    add_evaluation(tmp_path, "maskable_ppo", _evaluation("A-v0", "abstract", 22.0))
    table = read_table(tmp_path / "comparison.csv")
    assert len(table) == 5
    assert (table[1]["makespan_mean"], table[1]["train_steps"]) == ("22.00", "1000")
    assert table[1]["target"] == "met (<= 1.10)"


def test_an_evaluation_needs_a_comparison(tmp_path: Path) -> None:
    with pytest.raises(RunError, match=r"no comparison\.csv"):
        add_evaluation(tmp_path, "expert", _evaluation("A-v0", "kinematic", 40.0))
