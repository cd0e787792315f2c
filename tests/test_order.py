"""Queue orders: fifo, best (every order) and search (never worse than fifo), and the
QueuePlanner's push and pop they are built on."""

from __future__ import annotations

import itertools

import pytest

from mhandling.errors import PlanningError
from mhandling.planning.generate import line_factory
from mhandling.planning.order import BEST_MAX, order_search, plan_ordered
from mhandling.planning.planner import QueuePlanner, plan_domain
from mhandling.plans.validate import validate_plan
from tests.conftest import random_domain

SMALL = [(2, 1, 5, 0), (2, 2, 4, 3), (3, 1, 6, 4), (3, 2, 5, 1)]


@pytest.mark.parametrize("planner", ["sipp", "paper"])
@pytest.mark.parametrize(("arms", "mobiles", "objects", "seed"), SMALL)
def test_search_and_best_are_never_worse_than_fifo(
    planner: str, arms: int, mobiles: int, objects: int, seed: int
) -> None:
    domain = line_factory(arms, mobiles, objects, seed)
    fifo = plan_ordered(domain, planner, "fifo")
    search = plan_ordered(domain, planner, "search", time_limit=0.2)
    best = plan_ordered(domain, planner, "best")
    for plan in (fifo, search, best):
        assert validate_plan(plan, domain) == []
        assert [o.name for o in plan.objects] == [o.name for o in domain.objects]
    assert fifo.makespan == plan_domain(domain, planner).makespan
    assert search.makespan <= fifo.makespan + 1e-9
    assert best.makespan <= fifo.makespan + 1e-9
    assert search.extra["order"] == "search"
    assert sorted(search.extra["queue"]) == sorted(o.name for o in domain.objects)


@pytest.mark.parametrize("seed", [0, 3])
def test_best_is_the_shortest_of_every_order(seed: int) -> None:
    domain = line_factory(2, 1, 4, seed)
    every = min(
        plan_domain(domain.with_objects(p)).makespan for p in itertools.permutations(domain.objects)
    )
    assert plan_ordered(domain, "sipp", "best").makespan == pytest.approx(every)


def test_search_holds_objects_back_and_keeps_them_off_end_effectors() -> None:
    """Beyond orders: the greedy shortest path of an object can be what makes a plan long."""
    domain = line_factory(2, 2, 4, seed=2)
    best = plan_ordered(domain, "sipp", "best")
    search = plan_ordered(domain, "sipp", "search", time_limit=2.0)
    assert search.makespan < best.makespan - 1.0
    assert search.extra.get("avoided") or search.extra.get("held_back")


def test_other_orders_beat_fifo_on_small_factories() -> None:
    """FIFO is 10 to 25% longer than the best order on small factories (the issue's premise)."""
    gains = []
    for arms, mobiles, objects, seed in SMALL:
        domain = line_factory(arms, mobiles, objects, seed)
        fifo = order_search(domain, "sipp", "fifo").key[1]
        gains.append(fifo / order_search(domain, "sipp", "best").key[1])
    assert min(gains) >= 1.0
    assert sum(gains) / len(gains) > 1.05


@pytest.mark.parametrize("seed", range(8))
def test_search_on_random_domains_is_valid_and_never_worse(seed: int) -> None:
    domain = random_domain(seed, n_objects=5)
    fifo = plan_ordered(domain, "sipp", "fifo")
    search = plan_ordered(domain, "sipp", "search", time_limit=0.1, seed=seed)
    assert validate_plan(search, domain) == []
    assert len(search.skipped) <= len(fifo.skipped)
    if len(search.skipped) == len(fifo.skipped):
        assert search.makespan <= fifo.makespan + 1e-9


def test_orders_respect_release_times() -> None:
    domain = line_factory(2, 1, 6, seed=5)
    plan = plan_ordered(domain, "sipp", "best")
    assert plan.extra["queue"] != [o.name for o in domain.objects]  # not FIFO here
    for op in plan.objects:
        assert op.steps[0].start >= domain.object(op.name).release - 1e-9


def test_search_over_processes_is_never_worse_than_fifo() -> None:
    domain = line_factory(3, 1, 6, seed=4)
    fifo = plan_ordered(domain, "sipp", "fifo")
    par = plan_ordered(domain, "sipp", "search", time_limit=0.3, workers=2)
    assert validate_plan(par, domain) == []
    assert par.makespan <= fifo.makespan + 1e-9


def test_pop_undoes_push() -> None:
    domain = line_factory(2, 1, 5, seed=1)
    queue = QueuePlanner(domain)
    first = [queue.push(o) for o in domain.objects]
    for _ in domain.objects[2:]:
        queue.pop()
    again = [queue.push(o) for o in domain.objects[2:]]
    assert first[2:] == again
    assert queue.plan() == plan_domain(domain)


def test_bad_order_options_are_refused() -> None:
    domain = line_factory(2, 1, BEST_MAX + 1, seed=0)
    with pytest.raises(PlanningError, match="at most"):
        plan_ordered(domain, "sipp", "best")
    with pytest.raises(PlanningError, match="unknown order"):
        plan_ordered(domain, "sipp", "lifo")
    with pytest.raises(PlanningError, match="time limit"):
        plan_ordered(domain, "sipp", "search", time_limit=0)
    with pytest.raises(PlanningError, match="workers"):
        plan_ordered(domain, "sipp", "search", workers=0)
    with pytest.raises(PlanningError, match="unknown planner"):
        plan_ordered(domain, "dijkstra", "fifo")


def test_search_over_ray_is_never_worse_than_fifo() -> None:
    """On a local Ray instance (Ray has no in-process local mode any more)."""
    import ray

    domain = line_factory(3, 1, 6, seed=4)
    fifo = plan_ordered(domain, "sipp", "fifo")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        plan = plan_ordered(domain, "sipp", "search", time_limit=0.3, workers=2, backend="ray")
    finally:
        ray.shutdown()
    assert validate_plan(plan, domain) == []
    assert plan.makespan <= fifo.makespan + 1e-9


def test_ray_backend_without_ray_says_how_to_install_it(monkeypatch: pytest.MonkeyPatch) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "ray", None)
    domain = line_factory(2, 1, 4, seed=0)
    with pytest.raises(PlanningError, match=r"pip install 'mhandling\[ray\]'"):
        plan_ordered(domain, "sipp", "search", time_limit=0.1, workers=2, backend="ray")
    with pytest.raises(PlanningError, match="unknown backend"):
        plan_ordered(domain, "sipp", "search", workers=2, backend="dask")
