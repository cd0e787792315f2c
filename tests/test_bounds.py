"""Lower bounds on the makespan: never above any plan's, and tight where they should be."""

from __future__ import annotations

import pytest

from mhandling.io.inputs import load_input
from mhandling.io.resources import bundled_scenarios
from mhandling.planning.bounds import lower_bound
from mhandling.planning.domain import Arc, Domain, EndEffector, ObjectSpec, State, Workspace
from mhandling.planning.generate import line_factory
from mhandling.planning.planner import plan_domain
from tests.conftest import random_domain


def _one_arm(n_objects: int, gap: float) -> Domain:
    """A table, one arm and a second table: every object needs 1 + 2 + 1 s of the arm."""
    a, b = State("in", "g", "w0"), State("out", "g", "w1")
    up, there = State("arm", "g", "w0"), State("arm", "g", "w1")
    arcs = (Arc(a, up, 1.0), Arc(up, there, 2.0), Arc(there, b, 1.0))
    ees = (
        EndEffector("in", "table", False, n_objects),
        EndEffector("out", "table", False, n_objects),
        EndEffector("arm", "arm", True, 1, "w0", {("w0", "w1"): 2.0, ("w1", "w0"): 2.0}),
    )
    objs = tuple(ObjectSpec(f"o{k}", k * gap, a, b, arcs) for k in range(n_objects))
    return Domain("one_arm", ees, (Workspace("w0"), Workspace("w1")), objs).check()


def test_path_bound_is_release_plus_shortest_path() -> None:
    lb = lower_bound(_one_arm(3, gap=10.0))
    assert lb.path == pytest.approx(20.0 + 4.0)
    assert [b.earliest for b in lb.objects] == pytest.approx([4.0, 14.0, 24.0])


def test_end_effector_bound_counts_the_work_of_a_shared_arm() -> None:
    lb = lower_bound(_one_arm(5, gap=0.0))
    # five holds of 4 s each on the arm, none can start before 0 and none ends before its goal
    assert lb.ee == pytest.approx(20.0)
    assert lb.value == pytest.approx(20.0) and lb.ee_name == "arm"
    assert plan_domain(_one_arm(5, gap=0.0)).makespan >= lb.value


@pytest.mark.parametrize("seed", range(10))
def test_bounds_never_exceed_a_plan(seed: int) -> None:
    for domain in (random_domain(seed, n_objects=5), line_factory(2 + seed % 3, 1, 6, seed)):
        plan = plan_domain(domain)
        if not plan.skipped:
            assert lower_bound(domain).value <= plan.makespan + 1e-9


@pytest.mark.parametrize("name", bundled_scenarios())
def test_bounds_of_bundled_scenarios_are_below_their_plans(name: str) -> None:
    domain = load_input(name).domain
    lb = lower_bound(domain)
    assert 0 < lb.value <= plan_domain(domain).makespan + 1e-9
