"""Arc durations from motions (mhandling.sim.durations): computed once per scene and cached,
invalidated when the scene changes, and used by the planner."""

from __future__ import annotations

import dataclasses
import json
import sqlite3
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest

from mhandling.io.database import read_motion_durations
from mhandling.io.inputs import domain_of
from mhandling.io.resources import bundled_scenarios
from mhandling.io.scenario import Scenario, load_scenario
from mhandling.options import Durations
from mhandling.pipeline import RunModeError, plan_with_kinematics
from mhandling.planning.domain import State
from mhandling.plans.plan import Step
from mhandling.sim import durations as durations_mod
from mhandling.sim.durations import MotionTimer, compute_durations, fingerprint, motion_durations
from mhandling.sim.grasp.checker import make_checker
from mhandling.sim.scene.builder import Scene, build_scene

NAME = "two_arms_two_mobiles"


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    return load_scenario(bundled_scenarios()[NAME])


@pytest.fixture(scope="module")
def scene(scenario: Scenario) -> Scene:
    return build_scene(scenario)


def _count_plannings(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """Record every motion planning the durations make (plan_arm and plan_base)."""
    calls: list[str] = []
    for name in ("plan_arm", "plan_base"):
        real = getattr(durations_mod, name)

        def counted(*args: object, _real=real, _name=name, **kwargs: object) -> object:
            calls.append(_name)
            return _real(*args, **kwargs)

        monkeypatch.setattr(durations_mod, name, counted)
    return calls


def test_computed_once_then_read_from_the_cache(
    scene: Scene, scenario: Scenario, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    cache = tmp_path / "cache.db"
    calls = _count_plannings(monkeypatch)
    domain = domain_of(scenario)
    first = motion_durations(scene, domain, cache=cache)
    assert not first.cached and first.plannings > 0 and len(calls) == first.plannings
    assert first.arcs and first.travel
    second = motion_durations(scene, domain, cache=cache)
    assert second.cached and second.plannings == 0
    assert len(calls) == first.plannings  # nothing planned the second time
    assert second.arcs == first.arcs and second.travel == first.travel
    assert second.infeasible == first.infeasible
    # the cache is a table of its own, keyed by the scene's fingerprint
    con = sqlite3.connect(cache)
    rows = con.execute("SELECT DISTINCT fingerprint FROM motion_durations").fetchall()
    con.close()
    assert rows == [(first.fingerprint,)]
    # a transition takes the handling times plus the releasing arm's retreat
    nominal = {(o.name, a.source, a.target): a.duration for o in domain.objects for a in o.arcs}
    for (obj, source, target), d in first.arcs.items():
        if source.ee != target.ee:
            assert d >= nominal[(obj, source, target)]
            if source.ee in ("KL", "KR"):
                assert d > nominal[(obj, source, target)]


def test_a_changed_scene_invalidates_the_cache(
    scene: Scene, scenario: Scenario, tmp_path: Path
) -> None:
    cache = tmp_path / "cache.db"
    domain = domain_of(scenario)
    motion_durations(scene, domain, cache=cache)
    spec = scene.spec.copy()
    spec.worldbody.add_geom(
        name="crate", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.1, 0.1, 0.1], pos=[0, 2.5, 0.1]
    )
    changed = dataclasses.replace(scene, spec=spec, model=spec.compile())
    assert fingerprint(changed, domain) != fingerprint(scene, domain)
    again = motion_durations(changed, domain, cache=cache)
    assert not again.cached
    # and a slower robot (another nominal domain) too
    slow = dataclasses.replace(
        scenario,
        end_effectors=tuple(
            dataclasses.replace(e, handling_time=e.handling_time + 0.5)
            for e in scenario.end_effectors
        ),
    )
    assert fingerprint(scene, domain_of(slow)) != fingerprint(scene, domain)


def test_the_planner_uses_the_cached_durations(scenario: Scenario, scene: Scene) -> None:
    planned = plan_with_kinematics(scenario, scene=scene, durations="motion")
    assert planned.durations == Durations.MOTION
    cached = motion_durations(scene, domain_of(scenario))
    assert cached.cached
    steps = [(o.name, s) for o in planned.plan.planned for s in o.steps]
    assert steps
    for obj, s in steps:
        assert (obj, s.source, s.target) in cached.arcs
        assert s.end - s.start == pytest.approx(cached.arcs[(obj, s.source, s.target)], abs=1e-6)
    nominal = plan_with_kinematics(scenario, scene=scene, durations="nominal")
    assert nominal.plan.makespan == pytest.approx(25.0)
    assert planned.plan.makespan > nominal.plan.makespan  # the motions take longer


def test_unknown_durations_are_refused(scenario: Scenario) -> None:
    with pytest.raises(RunModeError, match="durations"):
        plan_with_kinematics(scenario, durations="fast")


def test_plan_keeps_the_papers_19_commands_by_default_and_takes_motion_durations(
    tmp_path: Path,
) -> None:
    from tests.test_cli_output import cli
    from tests.test_planner import FIG8

    for extra in ([], ["--durations", "nominal"]):
        out = tmp_path / "plan.json"
        done = cli(["plan", NAME, "--json", str(out), "-q", *extra])
        assert done.returncode == 0, done.stderr
        plan = json.loads(out.read_text())
        got = [{(a["type"], a["ee"], a["object"]) for a in c["actions"]} for c in plan["commands"]]
        assert got == FIG8
        assert plan["makespan"] == pytest.approx(25.0)
    done = cli(["plan", NAME, "--json", str(out), "-q", "--durations", "motion"], timeout=600)
    assert done.returncode == 0, done.stderr
    assert json.loads(out.read_text())["makespan"] > 25.0
    bad = cli(["plan", NAME, "--durations", "fast"])
    assert bad.returncode == 2 and "durations" in bad.stderr


def _expert_makespan(env: Any) -> float:
    import mhandling

    expert = mhandling.ExpertPolicy(env)
    obs, _ = env.reset(seed=0)
    for _ in range(3000):
        obs, _, terminated, truncated, info = env.step(int(expert.predict(obs)[0]))
        if terminated or truncated:
            break
    assert terminated, info
    return float(info["makespan"])


def test_environments_take_the_durations_keyword() -> None:
    from mhandling.envs.handling import HandlingEnv
    from mhandling.errors import EnvConfigError

    nominal = HandlingEnv("dual_arm_table")
    assert nominal.durations == Durations.NOMINAL  # the -v0 ids' committed results
    motion = HandlingEnv("dual_arm_table", durations="motion")
    assert motion.durations == Durations.MOTION
    with pytest.raises(EnvConfigError, match="durations"):
        HandlingEnv("dual_arm_table", durations="fast")
    kinematic = HandlingEnv("dual_arm_table", mode="kinematic")
    assert kinematic.durations == Durations.MOTION
    # the same durations in both modes (abstract leaves out the arcs the robots cannot realise)
    a, k = motion.domain, kinematic.domain
    for oa, ok in zip(a.objects, k.objects, strict=True):
        durations = {arc.key: arc.duration for arc in ok.arcs}
        assert oa.arcs and all(durations[arc.key] == arc.duration for arc in oa.arcs)
    # point 6 of issue 15, measured: the expert's abstract makespan with motion durations
    # (29.7 s) is much nearer its kinematic one (39.6 s) than with nominal ones (18.5 s); the
    # target, within 10%, is not reached yet (the executor's waits and approaches)
    kin = _expert_makespan(kinematic)
    abstract_nominal = _expert_makespan(nominal)
    abstract_motion = _expert_makespan(motion)
    assert abstract_nominal == pytest.approx(18.5)
    assert abs(kin - abstract_motion) < 0.6 * abs(kin - abstract_nominal)
    assert abstract_motion <= kin


@pytest.mark.parametrize("name", sorted(bundled_scenarios()))
def test_the_bundled_scenarios_durations_ship_precomputed(name: str) -> None:
    """A fresh install reads every bundled scenario's motion durations from envs/ instead of
    planning them (minutes for assembly_chain); a changed scene or model must be stored
    again with scripts/bundled_durations.py."""
    sc = load_scenario(bundled_scenarios()[name])
    key = fingerprint(build_scene(sc), domain_of(sc))
    con = sqlite3.connect(durations_mod.bundled_cache())
    try:
        stored = read_motion_durations(con, key)
    finally:
        con.close()
    assert stored is not None, f"{name}: run scripts/bundled_durations.py {name}"
    assert stored.arcs


def test_an_arm_is_timed_around_the_pallet_that_gave_it_the_object() -> None:
    # assembly_chain: arm5 takes cylinder1 off the pallet at belt5 and carries it to the
    # output, around the pallet (its rims) standing there, as the executor runs it (1.92 s,
    # the best of 3 paths; 3.11 s with one); with no pallet there it is timed 1.56 s
    sc = load_scenario(bundled_scenarios()["assembly_chain"])
    scene = build_scene(sc)
    domain = domain_of(sc)
    give = (State("conveyor", "bottom", "belt5"), State("arm5", "top", "belt5"))
    carry = (State("arm5", "top", "belt5"), State("arm5", "top", "output"))
    obj = next(o for o in domain.objects if o.name == "cylinder1")
    arcs = tuple(a for a in obj.arcs if a.key in (give, carry))
    assert len(arcs) == 2
    small = dataclasses.replace(
        domain,
        objects=(dataclasses.replace(obj, arcs=arcs),),
        end_effectors=tuple(dataclasses.replace(e, travel={}) for e in domain.end_effectors),
    )
    checker = make_checker(scene)
    timed = compute_durations(scene, small, checker=checker).arcs[("cylinder1", *carry)]
    taken = checker.convert("cylinder1", Step(*give, 0.0, 1.0))
    goal = checker.convert("cylinder1", Step(*carry, 0.0, 1.0)).config("arm5")
    start = taken.config("arm5")
    pallet = taken.config("conveyor")
    home = scene.home[scene.model.joint("conveyor/pallet_slide").qposadr[0]]
    assert abs(pallet.q[0] - home) > 1.0  # at belt5, far from its home at belt1
    alone = MotionTimer(scene).motion(
        "arm5", start.joints, start.q, goal.q, "cylinder1", pose=taken.object_pose, loaded=True
    )
    there = MotionTimer(scene).motion(
        "arm5",
        start.joints,
        start.q,
        goal.q,
        "cylinder1",
        pose=taken.object_pose,
        loaded=True,
        stand=[(tuple(pallet.joints), np.asarray(pallet.q))],
    )
    assert timed == pytest.approx(there) and there > alone + 0.25
