"""The CP-SAT planner: valid plans, never longer than the other planners on small factories,
optimal where it proves it."""

from __future__ import annotations

import pytest

from mhandling.io.inputs import load_input
from mhandling.planning.bounds import lower_bound
from mhandling.planning.cpsat import CpsatInfo, plan_cpsat
from mhandling.planning.generate import line_factory
from mhandling.planning.order import plan_ordered
from mhandling.plans.validate import validate_plan
from tests.conftest import random_domain

SMALL = [(2, 1, 4, 0), (2, 2, 4, 2), (3, 1, 5, 4)]


@pytest.mark.parametrize(("arms", "mobiles", "objects", "seed"), SMALL)
def test_cpsat_plans_are_valid_and_no_longer_than_any_other_planner(
    arms: int, mobiles: int, objects: int, seed: int
) -> None:
    domain = line_factory(arms, mobiles, objects, seed)
    others = [
        plan_ordered(domain, planner, order, time_limit=0.2)
        for planner in ("sipp", "paper")
        for order in ("fifo", "best", "search")
    ]
    info = CpsatInfo()
    plan = plan_cpsat(domain, time_limit=3.0, info=info)
    assert validate_plan(plan, domain) == []
    assert plan.planner == "cpsat"
    assert plan.makespan <= min(p.makespan for p in others) + 1e-6
    assert plan.makespan >= lower_bound(domain).value - 1e-6
    assert plan.extra["cpsat_bound"] <= plan.makespan + 1e-6


def test_cpsat_proves_the_optimum_of_a_small_factory() -> None:
    domain = line_factory(2, 1, 2, seed=0)
    info = CpsatInfo()
    plan = plan_cpsat(domain, time_limit=20.0, info=info)
    assert info.status == "OPTIMAL" and plan.extra["optimal"]
    assert plan.extra["cpsat_bound"] == pytest.approx(plan.makespan, abs=1e-3)
    assert plan.makespan <= plan_ordered(domain, "sipp", "best").makespan + 1e-6


def test_cpsat_finds_the_papers_25_seconds_for_fig8() -> None:
    domain = load_input("two_arms_two_mobiles").domain
    plan = plan_cpsat(domain, time_limit=10.0)
    assert validate_plan(plan, domain) == []
    assert plan.makespan == pytest.approx(25.0)
    assert plan.extra["optimal"]


@pytest.mark.parametrize("name", ["assembly_chain", "dual_arm_table", "simple_factory"])
def test_cpsat_plans_of_bundled_scenarios_are_valid(name: str) -> None:
    """Durations that are not whole milliseconds are rounded up in the model; an object that
    needs a second visit to an end-effector (the flipped cylinder) gets the incumbent's plan."""
    domain = load_input(name).domain
    plan = plan_cpsat(domain, time_limit=2.0)
    assert validate_plan(plan, domain) == []
    assert plan.makespan <= plan_ordered(domain, "sipp", "fifo").makespan + 1e-6


@pytest.mark.parametrize("seed", range(6))
def test_cpsat_plans_of_random_domains_are_valid(seed: int) -> None:
    """Arbitrary factories: capacities above one, movable end-effectors of capacity two."""
    domain = random_domain(seed, n_objects=4)
    plan = plan_cpsat(domain, time_limit=1.0)
    assert validate_plan(plan, domain) == []
    incumbent = plan_ordered(domain, "sipp", "search", time_limit=0.1)
    assert len(plan.skipped) <= len(incumbent.skipped)
    if len(plan.skipped) == len(incumbent.skipped):
        assert plan.makespan <= incumbent.makespan + 1e-6
