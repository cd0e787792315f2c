"""Properties of every plan, on random factories of several shapes (seeded, no hypothesis).

For each factory, with ``sipp`` and ``paper`` and both timings (issue 13):

* every plan is valid (rules V0 to V3; the session's self-check raises first, naming the rule);
* in FIFO order, ``late`` timing delivers no object later than ``early`` (nor skips one that
  ``early`` delivers), so its makespan is no longer when both deliver the same objects;
* ``best`` (every order) keeps that for its best plan, and ``search`` (a short time limit) is
  never worse than FIFO with the same timing;
* on the smallest factories, ``cpsat`` is valid and no worse than the plan it starts from.

Shapes: the arbitrary random domains of :func:`tests.conftest.random_domain` (tables of
capacity 1 to 3, robots of capacity 1 or 2, random reachability), line factories
(:func:`mhandling.planning.generate.line_factory`) with arms and mobile robots, with conveyors,
crowded
(many objects, one grasp), and line factories in which some objects start in a robot's hand.
:data:`CASES` factories in the default run, :data:`SLOW_CASES` more marked slow.
"""

from __future__ import annotations

import dataclasses
import random

import pytest

from mhandling.options import QUEUE_PLANNERS
from mhandling.planning.cpsat import plan_cpsat
from mhandling.planning.domain import Domain
from mhandling.planning.generate import line_factory
from mhandling.planning.order import BEST_MAX, better, plan_ordered
from mhandling.planning.planner import plan_domain
from mhandling.plans.plan import Plan
from mhandling.plans.validate import validate_plan
from tests.conftest import random_domain

CASES = 200  #: factories of the default run (each planned 4 to 14 times)
SLOW_CASES = 1500  #: factories of the slow run
TOL = 1e-9  #: [s]
BEST_OBJECTS = 5  #: ``best`` on factories of at most this many objects
SEARCH_SECONDS = 0.03  #: time limit of ``search`` [s]


def factory(case: int) -> Domain:
    """The factory of ``case``: one of five shapes, every draw from the case number."""
    rng = random.Random(f"mhandling.test_plan_properties/{case}")
    shape = case % 5
    seed = rng.randrange(10**6)
    if shape == 0:
        return random_domain(seed, n_objects=rng.randint(3, 7))
    if shape == 1:  # arms and mobile robots
        return line_factory(
            rng.randint(1, 3),
            rng.randint(0, 2),
            rng.randint(2, 8),
            seed,
            grasps_per_ee=rng.randint(1, 2),
        )
    if shape == 2:  # conveyors beside the line
        arms = rng.randint(2, 4)
        return line_factory(
            arms,
            rng.randint(0, 2),
            rng.randint(2, 8),
            seed,
            grasps_per_ee=rng.randint(1, 2),
            n_conveyors=rng.randint(1, arms // 2),
        )
    if shape == 3:  # crowded: many objects on few robots
        return line_factory(
            rng.randint(2, 3), rng.randint(1, 3), rng.randint(8, 14), seed, grasps_per_ee=1
        )
    return _in_hands(
        line_factory(rng.randint(1, 3), rng.randint(1, 2), rng.randint(3, 7), seed), rng
    )


def _in_hands(domain: Domain, rng: random.Random) -> Domain:
    """The same factory with some objects starting in a robot's hand (one per robot)."""
    robots = [e.name for e in domain.end_effectors if e.movable and e.capacity == 1]
    rng.shuffle(robots)
    objects = list(domain.objects)
    for k, robot in enumerate(robots[: rng.randint(1, max(1, len(objects) // 2))]):
        held = sorted((s for s in objects[k].states() if s.ee == robot), key=str)
        if held:
            objects[k] = dataclasses.replace(objects[k], initial=rng.choice(held))
    return domain.with_objects(objects).check()


def _delivered(plan: Plan) -> dict[str, float]:
    return {o.name: o.delivered_at for o in plan.objects if o.delivered_at is not None}


def _no_later(late: Plan, early: Plan) -> None:
    """``late`` delivers every object that ``early`` delivers, no later."""
    lt, er = _delivered(late), _delivered(early)
    for name, t in er.items():
        assert name in lt, f"{name}: delivered at {t} early, skipped late"
        assert lt[name] <= t + TOL, f"{name}: delivered at {lt[name]} late, {t} early"
    if lt.keys() == er.keys():
        assert late.makespan <= early.makespan + TOL


def _valid(plan: Plan, domain: Domain) -> Plan:
    assert validate_plan(plan, domain) == [], (plan.planner, domain.scenario)
    return plan


def _key(plan: Plan) -> tuple[int, float, float]:
    times = _delivered(plan).values()
    return (len(plan.skipped), max(times, default=0.0), sum(times))


def check_factory(case: int) -> None:
    domain = factory(case)
    n = len(domain.objects)
    for planner in QUEUE_PLANNERS:
        fifo = {
            t: _valid(plan_domain(domain, planner, timing=t), domain) for t in ("late", "early")
        }
        _no_later(fifo["late"], fifo["early"])
        if n <= BEST_OBJECTS and case % 2 == 0:
            best = {
                t: _valid(plan_ordered(domain, planner, "best", timing=t), domain)
                for t in ("late", "early")
            }
            late_key, early_key = _key(best["late"]), _key(best["early"])
            assert late_key[0] <= early_key[0]
            if late_key[0] == early_key[0]:
                assert late_key[1] <= early_key[1] + 1e-5  # best is exact up to 1 µs ties
            for t in ("late", "early"):
                assert not better(_key(fifo[t]), _key(best[t]))
        if case % 3 == 0:
            for t in ("late", "early"):
                plan = plan_ordered(
                    domain, planner, "search", timing=t, time_limit=SEARCH_SECONDS, seed=case
                )
                assert not better(_key(fifo[t]), _key(_valid(plan, domain)))
    if n <= 3 and case % 5 in (1, 2):  # cpsat on the smallest line factories
        incumbent = plan_domain(domain, "sipp")
        plan = _valid(plan_cpsat(domain, time_limit=0.3, incumbent=incumbent), domain)
        assert (len(plan.skipped), plan.makespan) <= (
            len(incumbent.skipped),
            incumbent.makespan + 1e-6,
        )


def test_the_default_run_covers_every_shape() -> None:
    domains = list(enumerate(factory(c) for c in range(CASES)))
    ees = [e for _, d in domains for e in d.end_effectors]
    assert any(e.kind == "conveyor" for e in ees)
    assert any(e.movable and e.capacity == 2 for e in ees)  # random domains
    held = [o for _, d in domains for o in d.objects if o.initial.ee.startswith(("arm", "mob"))]
    assert len(held) >= CASES // 10
    assert max(len(d.objects) for _, d in domains) >= 12
    assert any(len(d.objects) <= BEST_OBJECTS and c % 2 == 0 for c, d in domains)
    assert any(len(d.objects) <= 3 and c % 5 in (1, 2) for c, d in domains)  # cpsat
    assert BEST_OBJECTS <= BEST_MAX


@pytest.mark.parametrize("case", range(CASES))
def test_plans_are_valid_and_late_never_delivers_later(case: int) -> None:
    check_factory(case)


@pytest.mark.slow
@pytest.mark.parametrize("case", range(CASES, CASES + SLOW_CASES))
def test_plans_are_valid_and_late_never_delivers_later_slow(case: int) -> None:
    check_factory(case)
