"""Rules V0 to V3 on the example plans, on random domains, and on plans built to break them."""

from __future__ import annotations

import dataclasses
import json

import pytest

from mhandling.planning.domain import (
    Arc,
    Domain,
    EndEffector,
    ObjectSpec,
    State,
    Workspace,
    load_domain_json,
)
from mhandling.planning.planner import plan_domain
from mhandling.plans.plan import ObjectPlan, Plan, Status, Step, load_plan_json, plan_from_json
from mhandling.plans.validate import validate_plan
from tests.conftest import EXAMPLES, random_domain

SEEDS = range(40)


def test_example_valid_plan_is_valid() -> None:
    domain = load_domain_json(EXAMPLES / "domain.json")
    assert validate_plan(load_plan_json(EXAMPLES / "plan-valid.json"), domain) == []


def test_example_invalid_plan_breaks_the_documented_rules() -> None:
    domain = load_domain_json(EXAMPLES / "domain.json")
    problems = validate_plan(load_plan_json(EXAMPLES / "plan-invalid.json"), domain)
    assert problems == [
        "arm0: holds 2 objects at t=5.417, capacity 1",
        "arm0: takes object2 at 5.417 in w2, but was free at 8.66 in w2 and needs 0 to get there",
        "arm1: holds 2 objects at t=6.516, capacity 1",
        "arm1: takes object2 at 1.197 in w4, but was free at 0 in w2 and needs 2.56 to get there",
        "arm1: takes object1 at 6.516 in w2, but was free at 7.845 in w2 and needs 0 to get there",
    ]


@pytest.mark.parametrize("planner", ["sipp", "paper"])
@pytest.mark.parametrize("timing", ["late", "early"])
def test_planners_give_valid_plans_on_random_domains(planner: str, timing: str) -> None:
    planned = 0
    for seed in SEEDS:
        domain = random_domain(seed, n_objects=6)
        plan = plan_domain(domain, planner, timing=timing)
        assert validate_plan(plan, domain) == [], f"seed {seed}"
        assert [o.name for o in plan.objects] == [o.name for o in domain.objects]
        for op in plan.skipped:
            assert op.reason
        planned += len(plan.planned)
    assert planned >= 50  # the random domains are not all trivially infeasible


def test_example_plan_round_trips_through_json() -> None:
    domain = load_domain_json(EXAMPLES / "domain.json")
    plan = plan_domain(domain)
    again = plan_from_json(json.loads(json.dumps(plan.to_json())), "<memory>")
    assert validate_plan(again, domain) == []
    assert again.makespan == pytest.approx(plan.makespan, abs=1e-6)
    for a, b in zip(again.objects, plan.objects, strict=True):
        assert [(s.source, s.target) for s in a.steps] == [(s.source, s.target) for s in b.steps]
        assert [s.start for s in a.steps] == pytest.approx([s.start for s in b.steps], abs=1e-6)


# ----------------------------------------------------------------- plans built to break a rule


def _busy_plan(seed_range: range = SEEDS) -> tuple:
    """A random domain and a valid sipp plan in which some object has two or more steps."""
    for seed in seed_range:
        domain = random_domain(seed, n_objects=6)
        plan = plan_domain(domain)
        if len([o for o in plan.planned if len(o.steps) >= 2]) >= 2:
            return domain, plan
    raise AssertionError("no random domain with two multi-step objects")


def _replace(plan: Plan, name: str, steps: tuple[Step, ...] | None = None, **kw: object) -> Plan:
    objects = tuple(
        dataclasses.replace(o, **({"steps": steps} if steps is not None else {}), **kw)
        if o.name == name
        else o
        for o in plan.objects
    )
    return dataclasses.replace(plan, objects=objects)


def _shift(steps: tuple[Step, ...], dt: float) -> tuple[Step, ...]:
    return tuple(dataclasses.replace(s, start=s.start + dt, end=s.end + dt) for s in steps)


def test_v1_wrong_duration() -> None:
    domain, plan = _busy_plan()
    op = next(o for o in plan.planned if o.steps)
    first = op.steps[0]
    steps = (dataclasses.replace(first, end=first.end + 0.5), *_shift(op.steps[1:], 0.5))
    problems = validate_plan(_replace(plan, op.name, steps), domain)
    assert any(f"{op.name}: step 1" in p and "lasts" in p for p in problems)


def test_v1_before_release() -> None:
    domain, plan = _busy_plan()
    op = next(o for o in plan.planned if o.steps and o.steps[0].start > 0.5)
    problems = validate_plan(
        _replace(plan, op.name, _shift(op.steps, -op.steps[0].start - 0.1)), domain
    )
    assert any(f"{op.name}: starts at" in p and "before its release" in p for p in problems)


def test_v1_overlapping_steps_and_broken_chain() -> None:
    domain, plan = _busy_plan()
    op = next(o for o in plan.planned if len(o.steps) >= 2)
    s0, s1 = op.steps[0], op.steps[1]
    early = dataclasses.replace(s1, start=s0.start, end=s0.start + (s1.end - s1.start))
    problems = validate_plan(_replace(plan, op.name, (s0, early, *op.steps[2:])), domain)
    assert any(f"{op.name}: step 2" in p and "before step 1 ends" in p for p in problems)
    problems = validate_plan(_replace(plan, op.name, op.steps[1:]), domain)
    assert any("not at the initial state" in p for p in problems)
    problems = validate_plan(_replace(plan, op.name, op.steps[:-1]), domain)
    assert any("not at the goal state" in p for p in problems)


def test_v1_step_that_is_not_an_arc() -> None:
    domain, plan = _busy_plan()
    op = next(o for o in plan.planned if o.steps)
    s = op.steps[0]
    bogus = dataclasses.replace(s, target=dataclasses.replace(s.target, grasp="no-such-grasp"))
    problems = validate_plan(_replace(plan, op.name, (bogus, *op.steps[1:])), domain)
    assert any("is not an arc of the object's graph" in p for p in problems)


def test_v2_capacity_overflow() -> None:
    """Move every object's steps to start at its release: end-effectors overflow somewhere."""
    found = False
    for seed in SEEDS:
        domain = random_domain(seed, n_objects=6)
        plan = plan_domain(domain)
        crowded = plan
        for op in plan.planned:
            if op.steps:
                release = domain.object(op.name).release
                crowded = _replace(crowded, op.name, _shift(op.steps, release - op.steps[0].start))
        problems = validate_plan(crowded, domain)
        if any("objects at t=" in p for p in problems):
            found = True
            break
    assert found


def _shuttle_domain() -> Domain:
    """A mobile robot (home w0, 5 s to w1) between a table at w0 and a table at w1."""
    travel = {("w0", "w1"): 5.0, ("w1", "w0"): 5.0}
    ees = (
        EndEffector("left", "table", False, 2),
        EndEffector("mobile", "mobile", True, 1, "w0", travel),
        EndEffector("right", "table", False, 2),
    )
    arcs = (
        Arc(State("left", "g", "w0"), State("mobile", "g", "w0"), 1.0),
        Arc(State("right", "g", "w1"), State("mobile", "g", "w1"), 1.0),
        Arc(State("mobile", "g", "w0"), State("mobile", "g", "w1"), 5.0),
        Arc(State("mobile", "g", "w1"), State("mobile", "g", "w0"), 5.0),
        Arc(State("mobile", "g", "w1"), State("right", "g", "w1"), 1.0),
        Arc(State("mobile", "g", "w0"), State("left", "g", "w0"), 1.0),
    )
    objs = (
        ObjectSpec("a", 0.0, State("left", "g", "w0"), State("right", "g", "w1"), arcs),
        ObjectSpec("b", 0.0, State("right", "g", "w1"), State("left", "g", "w0"), arcs),
    )
    return Domain("shuttle", ees, (Workspace("w0"), Workspace("w1")), objs).check()


def test_v3_travel_time_from_home_and_between_objects() -> None:
    domain = _shuttle_domain()
    plan = plan_domain(domain)
    assert validate_plan(plan, domain) == []
    a, b = plan.object("a"), plan.object("b")
    # b is picked up in w1 where the mobile released a: it waits for a, not for travel
    assert b.steps[0].start == pytest.approx(a.steps[-1].end)
    # the mobile cannot take b before it has released a there
    early = dataclasses.replace(b, steps=_shift(b.steps, -1.0))
    problems = validate_plan(dataclasses.replace(plan, objects=(a, early)), domain)
    assert (
        "mobile: takes b at 6 in w1, but was free at 7 in w1 and needs 0 to get there" in problems
    )
    # alone, b must wait for the mobile to drive from its home in w0 (5 s)
    alone = domain.with_objects((domain.object("b"),))
    solo = plan_domain(alone).object("b")
    assert solo.steps[0].start == pytest.approx(5.0)
    rushed = Plan("shuttle", "test", (dataclasses.replace(solo, steps=_shift(solo.steps, -2.0)),))
    assert validate_plan(rushed, alone) == [
        "mobile: takes b at 3 in w1, but was free at 0 in w0 and needs 5 to get there"
    ]


def test_v0_missing_unknown_and_unexplained() -> None:
    domain, plan = _busy_plan()
    first = plan.objects[0]
    missing = dataclasses.replace(plan, objects=plan.objects[1:])
    assert f"{first.name}: missing from the plan (neither planned nor skipped)" in validate_plan(
        missing, domain
    )
    extra = dataclasses.replace(
        plan, objects=(*plan.objects, ObjectPlan("ghost", Status.SKIPPED, (), "x"))
    )
    assert "ghost: not an object of the domain" in validate_plan(extra, domain)
    silent = _replace(plan, first.name, (), status=Status.SKIPPED, reason=None)
    assert f"{first.name}: skipped without a reason" in validate_plan(silent, domain)
    twice = dataclasses.replace(plan, objects=(*plan.objects, plan.objects[0]))
    assert f"{first.name}: appears more than once in the plan" in validate_plan(twice, domain)


def test_declared_makespan_must_match() -> None:
    domain = load_domain_json(EXAMPLES / "domain.json")
    data = json.loads((EXAMPLES / "plan-valid.json").read_text())
    data["makespan"] = 10.0
    problems = validate_plan(plan_from_json(data, "<memory>"), domain)
    assert problems == ["plan: makespan 10 is not the last delivery at 35.201"]


# ----------------------------------------------------------------- skipped objects


def _one_table_goal() -> Domain:
    """Two parts from table A (w0) to table B (w1, capacity 1), carried by robot R straight
    from w0 to w1 or by a second route, through table C at w2."""
    travel = {(a, b): 1.0 for a in ("w0", "w1", "w2") for b in ("w0", "w1", "w2") if a != b}
    ees = (
        EndEffector("A", "table", False, 2),
        EndEffector("R", "robot", True, 1, "w0", travel),
        EndEffector("B", "table", False, 1),
        EndEffector("C", "table", False, 1),
    )
    a, b, c = State("A", "g", "w0"), State("B", "g", "w1"), State("C", "g", "w2")
    r0, r1, r2 = State("R", "g", "w0"), State("R", "g", "w1"), State("R", "g", "w2")
    arcs = (
        Arc(a, r0, 1.0),
        Arc(r0, r1, 2.0),
        Arc(r0, r2, 1.0),
        Arc(r2, c, 1.0),
        Arc(c, r2, 1.0),
        Arc(r2, r1, 1.0),
        Arc(r1, b, 1.0),
    )
    objs = tuple(ObjectSpec(f"p{i}", 0.0, a, b, arcs) for i in range(2))
    return Domain("one_table_goal", ees, tuple(Workspace(w) for w in ("w0", "w1", "w2")), objs)


def _skip_all(plan: Plan, reason: str | None = "x") -> Plan:
    objects = tuple(ObjectPlan(o.name, Status.SKIPPED, (), reason) for o in plan.objects)
    return dataclasses.replace(plan, objects=objects, commands=())


def test_v0_an_object_skipped_although_a_path_delivers_it_is_invalid() -> None:
    domain = load_domain_json(EXAMPLES / "domain.json")
    plan = plan_domain(domain)
    assert not plan.skipped
    problems = validate_plan(_skip_all(plan), domain)
    assert len(problems) == len(domain.objects)  # one per object, naming it
    for obj, p in zip(domain.objects, problems, strict=True):
        assert p.startswith(f"{obj.name}: skipped (x), but a path of ") and str(obj.goal) in p
    # random factories: every object a plan delivers could not have been skipped alone
    domain, plan = _busy_plan()
    for op in plan.planned:
        alone = _replace(plan, op.name, (), status=Status.SKIPPED, reason="no reason")
        assert any(
            p.startswith(f"{op.name}: skipped (no reason), but")
            for p in validate_plan(alone, domain)
        )


def test_v0_an_object_whose_goal_is_full_forever_may_be_skipped() -> None:
    domain = _one_table_goal().check()
    plan = plan_domain(domain)
    assert [o.status for o in plan.objects] == [Status.PLANNED, Status.SKIPPED]
    assert validate_plan(plan, domain) == []  # B holds p0 forever: p1 cannot go
    # the other way round is a valid plan too: p1 first (as a queue may say), p0 blocked
    p0, p1 = plan.objects
    swapped = dataclasses.replace(
        plan,
        objects=(
            dataclasses.replace(p1, status=Status.PLANNED, steps=p0.steps, reason=None),
            dataclasses.replace(p0, status=Status.SKIPPED, steps=(), reason=p1.reason),
        ),
    )
    assert validate_plan(swapped, domain) == []
    # with room for both, skipping p1 is not justified any more
    roomy = Domain(
        domain.scenario,
        tuple(
            dataclasses.replace(e, capacity=2) if e.name == "B" else e for e in domain.end_effectors
        ),
        domain.workspaces,
        domain.objects,
    ).check()
    (problem,) = validate_plan(plan, roomy)
    assert problem.startswith("p1: skipped (every path needs an end-effector")
    assert "from A/g@w0 to B/g@w1" in problem


def test_v0_arcs_rejected_by_the_checker_justify_a_skip_when_named() -> None:
    domain = _one_table_goal().with_objects((_one_table_goal().objects[0],)).check()
    obj = domain.objects[0]
    direct = (State("R", "g", "w0"), State("R", "g", "w1"))
    detour = (State("R", "g", "w2"), State("R", "g", "w1"))

    def reject(o: ObjectSpec, steps: tuple[Step, ...]) -> tuple[State, State] | None:
        return next((s.key for s in steps if s.key in (direct, detour)), None)

    plan = plan_domain(domain, checker=reject)
    (op,) = plan.objects
    assert op.status is Status.SKIPPED and "rejected by the checker are removed" in op.reason
    assert validate_plan(plan, domain) == []  # the reason names the two arcs
    vague = _skip_all(plan, "the kinematic check said no")
    (problem,) = validate_plan(vague, domain)
    assert problem.startswith(f"{obj.name}: skipped (the kinematic check said no), but a path")
    assert validate_plan(vague, domain, {obj.name: [direct, detour]}) == []
    assert validate_plan(vague, domain, {obj.name: [direct]}) != []  # the detour is open


def test_v0_a_robot_that_cannot_travel_back_empty_makes_no_path_certain() -> None:
    """A movable end-effector whose empty travel does not join its workspaces (KL cannot come
    back to the left table) may leave objects that the planner must skip: V0 does not call
    those skips unjustified (found by tests/fuzz), but still does once KL can travel again."""
    from mhandling.io.inputs import load_input

    domain = load_input("two_arms_two_mobiles").domain
    kl = domain.ee("KL")
    one_way = {k: d for k, d in kl.travel.items() if k != ("left_exchange", "left_table")}
    stranded = dataclasses.replace(
        domain,
        end_effectors=tuple(
            dataclasses.replace(e, travel=one_way) if e.name == "KL" else e
            for e in domain.end_effectors
        ),
    ).check()
    plan = plan_domain(stranded)
    assert plan.skipped  # the planner cannot bring KL back to take the objects
    assert validate_plan(plan, stranded) == []
    problems = validate_plan(plan, domain)
    assert problems and all(": skipped (" in p for p in problems)
