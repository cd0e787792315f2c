"""The generated line factories: deterministic, consistent, and plannable by both planners."""

from __future__ import annotations

import pytest

from mhandling.planning.domain import ArcKind
from mhandling.planning.generate import line_factory
from mhandling.planning.planner import plan_domain
from mhandling.plans.plan import Status
from mhandling.plans.validate import validate_plan


def test_same_seed_same_domain_other_seed_other_domain() -> None:
    a = line_factory(3, 2, 8, seed=5)
    assert a == line_factory(3, 2, 8, seed=5)
    assert a.to_json() == line_factory(3, 2, 8, seed=5).to_json()
    assert a.to_json() != line_factory(3, 2, 8, seed=6).to_json()


def test_more_objects_keep_the_factory_and_the_first_objects() -> None:
    small, large = line_factory(4, 2, 10, seed=1), line_factory(4, 2, 30, seed=1)
    assert small.objects == large.objects[:10]
    assert [e.name for e in small.end_effectors] == [e.name for e in large.end_effectors]


@pytest.mark.parametrize(("arms", "mobiles"), [(1, 0), (1, 1), (2, 1), (4, 2), (10, 4)])
def test_layout(arms: int, mobiles: int) -> None:
    d = line_factory(arms, mobiles, 12, seed=3).check()
    last = f"w{2 * arms}"
    assert [w.name for w in d.workspaces] == [f"w{i}" for i in range(2 * arms + 1)]
    ees = d.ee_by_name
    assert not ees["table_in"].movable and not ees["table_out"].movable
    assert ees["table_in"].capacity >= 12
    assert sum(1 for e in d.end_effectors if e.kind == "arm") == arms
    assert sum(1 for e in d.end_effectors if e.kind == "mobile") == mobiles
    benches = [e for e in d.end_effectors if e.name.startswith("bench")]
    assert all(not e.movable and 1 <= e.capacity <= 2 for e in benches)
    for e in d.end_effectors:
        if e.movable:
            assert e.capacity == 1 and e.home is not None and e.travel
            assert all(t > 0 for t in e.travel.values())
    reach: dict[str, set[str]] = {}
    arcs = d.objects[0].arcs
    for arc in arcs:
        for s in (arc.source, arc.target):
            reach.setdefault(s.ee, set()).add(s.workspace)
        if arc.kind is ArcKind.TRANSITION:
            assert ees[arc.source.ee].movable or ees[arc.target.ee].movable
            assert 1.0 <= arc.duration <= 2.5
    assert reach["table_in"] == {"w0"} and reach["table_out"] == {last}
    for k in range(arms):
        assert reach[f"arm{k}"] == {f"w{2 * k}", f"w{2 * k + 1}", f"w{2 * k + 2}"}
    grasps = {s.grasp for arc in arcs for s in (arc.source, arc.target)}
    assert grasps == {"g0", "g1"}
    keys = {arc.key for arc in arcs}
    assert all((arc.target, arc.source) in keys for arc in arcs)  # both directions
    releases = [o.release for o in d.objects]
    assert releases == sorted(releases) and len(set(releases)) == len(releases)
    for o in d.objects:
        assert {o.initial.ee, o.goal.ee} == {"table_in", "table_out"}


def test_grasps_per_ee() -> None:
    d = line_factory(2, 1, 2, grasps_per_ee=3)
    assert {s.grasp for a in d.objects[0].arcs for s in (a.source, a.target)} == {"g0", "g1", "g2"}


@pytest.mark.parametrize("kwargs", [{"n_arms": 0}, {"n_mobiles": -1}, {"grasps_per_ee": 0}])
def test_bad_counts_raise(kwargs: dict[str, int]) -> None:
    args = {"n_arms": 2, "n_mobiles": 1, "n_objects": 3} | kwargs
    with pytest.raises(ValueError):
        line_factory(**args)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("planner", ["sipp", "paper"])
def test_both_planners_give_valid_plans(planner: str, seed: int) -> None:
    d = line_factory(3, 2, 8, seed=seed)
    plan = plan_domain(d, planner)
    assert validate_plan(plan, d) == []
    assert len(plan.objects) == 8


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_small_factory_plans_every_object(seed: int) -> None:
    """Tables never fill up, so every object can wait on its table: sipp (complete) plans all."""
    d = line_factory(2, 1, 6, seed=seed)
    plan = plan_domain(d, "sipp")
    assert all(o.status is Status.PLANNED for o in plan.objects)
    assert validate_plan(plan, d) == []


def test_conveyors_carry_forward_only_and_plans_stay_valid() -> None:
    d = line_factory(4, 2, 12, seed=3, n_conveyors=2)
    belts = [e for e in d.end_effectors if e.kind == "conveyor"]
    assert [b.name for b in belts] == ["conveyor0", "conveyor1"]
    assert all(b.movable and b.capacity == 1 for b in belts)
    for arc in d.objects[0].arcs:
        if arc.source.ee == arc.target.ee and arc.source.ee.startswith("conveyor"):
            assert int(arc.target.workspace[1:]) > int(arc.source.workspace[1:])
    # without conveyors the factory is the one from before they existed
    assert line_factory(4, 2, 12, seed=3, n_conveyors=0) == line_factory(4, 2, 12, seed=3)
    plan = plan_domain(d)
    assert validate_plan(plan, d) == []
    with pytest.raises(ValueError, match="n_conveyors"):
        line_factory(2, 1, 3, n_conveyors=2)
