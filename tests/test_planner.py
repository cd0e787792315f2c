"""The time-varying planners on the bundled scenarios, the paper's Fig. 8 commands, backtracking
and skipped objects."""

from __future__ import annotations

import dataclasses
import itertools

import pytest

from mhandling.errors import PlanningError
from mhandling.io.inputs import load_input
from mhandling.io.resources import bundled_scenarios
from mhandling.planning.domain import Arc, Domain, EndEffector, ObjectSpec, State, Workspace
from mhandling.planning.generate import line_factory
from mhandling.planning.graph import SearchGraph
from mhandling.planning.planner import plan_domain, shift_late
from mhandling.planning.search import paper_search, sipp_search
from mhandling.planning.timeline import INF, Hold, build_timelines
from mhandling.plans.plan import Status, Step
from mhandling.plans.validate import validate_plan
from tests.conftest import random_domain

SCENARIOS = sorted(bundled_scenarios())


def test_bundled_scenarios_are_the_six_of_the_issue() -> None:
    assert SCENARIOS == [
        "assembly",
        "assembly_chain",
        "dual_arm_table",
        "simple_factory",
        "two_arms_one_mobile",
        "two_arms_two_mobiles",
    ]


@pytest.mark.parametrize("name", SCENARIOS)
@pytest.mark.parametrize("planner", ["sipp", "paper"])
def test_every_bundled_scenario_plans_to_a_valid_plan(name: str, planner: str) -> None:
    domain = load_input(name).domain
    plan = plan_domain(domain, planner)
    assert validate_plan(plan, domain) == []
    assert plan.skipped == ()
    assert plan.makespan > 0
    assert plan.commands


# The paper's list of 19 commands for Fig. 8 (section VI), as (type, end-effector, object) per
# numbered entry. Moves of the tables are implicit in the paper: they are not movable.
FIG8 = [
    {("move", "KL", "object1")},
    {("grasp", "KL", "object1")},
    {("move", "M1", "object1"), ("move", "KL", "object1")},
    {("grasp", "M1", "object1"), ("ungrasp", "KL", "object1")},
    {("move", "KL", "object2")},
    {("grasp", "KL", "object2")},
    {
        ("move", "M2", "object2"),
        ("move", "KL", "object2"),
        ("move", "M1", "object1"),
        ("move", "KR", "object1"),
    },
    {
        ("grasp", "M2", "object2"),
        ("ungrasp", "KL", "object2"),
        ("grasp", "KR", "object1"),
        ("ungrasp", "M1", "object1"),
    },
    {("move", "KR", "object1")},
    {("ungrasp", "KR", "object1"), ("move", "KL", "object3")},
    {("grasp", "KL", "object3")},
    {
        ("move", "M2", "object2"),
        ("move", "KR", "object2"),
        ("move", "M1", "object3"),
        ("move", "KL", "object3"),
    },
    {
        ("grasp", "M1", "object3"),
        ("ungrasp", "KL", "object3"),
        ("grasp", "KR", "object2"),
        ("ungrasp", "M2", "object2"),
    },
    {("move", "KR", "object2")},
    {("ungrasp", "KR", "object2")},
    {("move", "M1", "object3"), ("move", "KR", "object3")},
    {("grasp", "KR", "object3"), ("ungrasp", "M1", "object3")},
    {("move", "KR", "object3")},
    {("ungrasp", "KR", "object3")},
]


@pytest.mark.parametrize("planner", ["sipp", "paper"])
def test_fig8_commands_are_the_papers_19(planner: str) -> None:
    domain = load_input("two_arms_two_mobiles").domain
    plan = plan_domain(domain, planner)
    got = [{(a.type.value, a.ee, a.object) for a in c.actions} for c in plan.commands]
    assert got == FIG8
    assert [c.index for c in plan.commands] == list(range(1, 20))
    # loaded moves carry their object, empty moves go towards it
    moves = {
        (a.ee, a.object, a.loaded)
        for c in plan.commands
        for a in c.actions
        if a.type.value == "move"
    }
    assert ("KR", "object1", True) in moves and ("KL", "object3", False) in moves


def test_second_mobile_robot_shortens_the_makespan() -> None:
    one = plan_domain(load_input("two_arms_one_mobile").domain)
    two = plan_domain(load_input("two_arms_two_mobiles").domain)
    assert two.makespan < one.makespan
    assert (one.makespan, two.makespan) == (pytest.approx(37.0), pytest.approx(25.0))
    # with one robot, M1 carries all three cylinders; with two, M2 takes the second
    carriers = {o.name: {s.target.ee for s in o.steps} & {"M1", "M2"} for o in two.objects}
    assert carriers == {"object1": {"M1"}, "object2": {"M2"}, "object3": {"M1"}}


def test_kr_never_works_on_two_cylinders_at_once() -> None:
    domain = load_input("two_arms_two_mobiles").domain
    plan = plan_domain(domain)
    from mhandling.plans.plan import holds_of

    holds = [
        h for o in plan.planned for h in holds_of("table_left", o.name, o.steps) if h.ee == "KR"
    ]
    holds.sort(key=lambda h: h.start)
    assert len(holds) == 3
    assert all(a.end <= b.start + 1e-9 for a, b in itertools.pairwise(holds))


def test_assembly_parts_are_reoriented() -> None:
    domain = load_input("assembly").domain
    plan = plan_domain(domain)
    for name, start, goal in (("socket", "lying", "upright"), ("peg", "lying", "upright")):
        op = plan.object(name)
        assert op.steps[0].source.grasp == start and op.steps[-1].target.grasp == goal
    assert plan.object("peg").delivered_at > plan.object("socket").delivered_at


def test_the_ball_rides_the_belt_in_the_assembly_chain() -> None:
    plan = plan_domain(load_input("assembly_chain").domain)
    ball = plan.object("ball2")
    assert "conveyor" in {s.target.ee for s in ball.steps}


@pytest.mark.parametrize("seed", range(30))
def test_sipp_is_never_later_than_the_paper_search(seed: int) -> None:
    """Both search the same timelines; sipp is exact, the paper's A* is not."""
    domain = random_domain(seed, n_objects=4)
    plan = plan_domain(domain, "sipp", timing="early")
    timelines = build_timelines(domain.end_effectors, domain.travel_time)
    from mhandling.plans.plan import holds_of

    for op in plan.objects[:-1]:
        obj = domain.object(op.name)
        for h in (
            holds_of(obj.initial.ee, obj.name, op.steps) if op.status is Status.PLANNED else []
        ):
            timelines[h.ee].add(h)
    last = domain.objects[-1]
    for o in domain.objects[:-1]:
        if plan.object(o.name).status is Status.SKIPPED:
            timelines[o.initial.ee].add(Hold(o.initial.ee, o.name, 0.0, INF, None, None, True))
    graph = SearchGraph(last)
    exact = sipp_search(last, graph, timelines)
    paper = paper_search(last, graph, timelines)
    if paper is not None:
        assert exact is not None
        arrive = lambda p: p[-1][1] + p[-1][0].duration if p else last.release  # noqa: E731
        assert arrive(exact.path) <= arrive(paper.path) + 1e-9


@pytest.mark.parametrize("seed", range(20))
def test_late_timing_keeps_every_arrival(seed: int) -> None:
    domain = random_domain(seed, n_objects=5)
    early = plan_domain(domain, timing="early")
    late = plan_domain(domain, timing="late")
    for e, lt in zip(early.objects, late.objects, strict=True):
        assert e.status == lt.status
        if e.status is Status.PLANNED:
            assert lt.delivered_at == pytest.approx(e.delivered_at)
    # the first object sees the same timelines in both: its steps only move later
    first_e, first_l = early.objects[0], late.objects[0]
    assert all(b.start >= a.start - 1e-9 for a, b in zip(first_e.steps, first_l.steps, strict=True))


def test_late_timing_falls_back_to_the_early_plan_shifted_in_place() -> None:
    """Shifted as they were planned, object5 onwards of this factory would arrive 0.39 s later
    than early (a shifted object holds an arm later): the plan is the early one, each object
    shifted late among all the others, with the early arrivals."""
    domain = line_factory(2, 1, 8, seed=16)
    early = plan_domain(domain, timing="early")
    late = plan_domain(domain, timing="late")
    assert validate_plan(late, domain) == []
    assert [o.delivered_at for o in late.objects] == [o.delivered_at for o in early.objects]
    assert late.objects != early.objects  # something waits on a table instead of in a hand


def test_late_timing_keeps_the_late_pass_when_no_object_arrives_later() -> None:
    """In the assembly chain, objects shifted as they are planned leave the arms free sooner:
    59.6 s instead of 79.2 s, every object no later than early."""
    domain = load_input("assembly_chain").domain
    early = plan_domain(domain, timing="early")
    late = plan_domain(domain, timing="late")
    assert early.makespan == pytest.approx(79.211, abs=1e-3)
    assert late.makespan == pytest.approx(59.611, abs=1e-3)
    for e, lt in zip(early.objects, late.objects, strict=True):
        assert lt.delivered_at is not None and e.delivered_at is not None
        assert lt.delivered_at <= e.delivered_at + 1e-9


# ----------------------------------------------------------------- backtracking and skipping


def _two_routes() -> Domain:
    """An object can go from table A to table B through a fast arm or a slow arm."""
    ees = (
        EndEffector("A", "table", False, 2),
        EndEffector("fast", "arm", True, 1, "w0", {("w0", "w1"): 1.0, ("w1", "w0"): 1.0}),
        EndEffector("slow", "arm", True, 1, "w0", {("w0", "w1"): 3.0, ("w1", "w0"): 3.0}),
        EndEffector("B", "table", False, 2),
    )
    arcs = []
    for arm, move in (("fast", 1.0), ("slow", 3.0)):
        arcs += [
            Arc(State("A", "g", "w0"), State(arm, "g", "w0"), 1.0),
            Arc(State(arm, "g", "w0"), State(arm, "g", "w1"), move),
            Arc(State(arm, "g", "w1"), State("B", "g", "w1"), 1.0),
        ]
    obj = ObjectSpec("part", 0.0, State("A", "g", "w0"), State("B", "g", "w1"), tuple(arcs))
    return Domain("two_routes", ees, (Workspace("w0"), Workspace("w1")), (obj,)).check()


def test_backtracking_removes_the_rejected_arc_and_goes_around_it() -> None:
    domain = _two_routes()
    assert {s.target.ee for s in plan_domain(domain).object("part").steps} >= {"fast"}
    seen: list[tuple[Step, ...]] = []

    def checker(obj: ObjectSpec, steps: tuple[Step, ...]) -> tuple[State, State] | None:
        seen.append(steps)
        for s in steps:
            if s.source.ee == "fast" and s.target.ee == "fast":
                return s.key  # the fast arm cannot realise its displacement
        return None

    plan = plan_domain(domain, checker=checker)
    part = plan.object("part")
    assert part.status is Status.PLANNED
    assert "fast" not in {s.target.ee for s in part.steps}
    assert "slow" in {s.target.ee for s in part.steps}
    # the path through the fast arm, then the one around it (the late pass, which runs beside
    # the early one, searches the graph the early pass pruned and shows the checker that path)
    assert len({tuple(s.key for s in steps) for steps in seen}) == 2
    assert validate_plan(plan, domain) == []
    assert plan.makespan == pytest.approx(5.0)


def test_an_object_whose_every_route_is_rejected_is_skipped_with_its_reason() -> None:
    domain = _two_routes()

    def reject_moves(obj: ObjectSpec, steps: tuple[Step, ...]) -> tuple[State, State] | None:
        return next((s.key for s in steps if not s.is_transition), None)

    plan = plan_domain(domain, checker=reject_moves)
    part = plan.object("part")
    assert part.status is Status.SKIPPED
    assert "cannot be reached" in part.reason and "rejected by the checker" in part.reason
    assert validate_plan(plan, domain) == []


def test_a_checker_naming_a_foreign_arc_is_an_error() -> None:
    domain = _two_routes()
    with pytest.raises(PlanningError, match="not an arc of part"):
        plan_domain(domain, checker=lambda o, s: (State("B", "g", "w1"), State("A", "g", "w0")))


def test_unreachable_goal_and_goal_full_forever_are_skipped_with_reasons() -> None:
    domain = _two_routes()
    part = domain.object("part")
    nowhere = dataclasses.replace(
        part, name="stuck", arcs=tuple(a for a in part.arcs if a.target.ee != "B")
    )
    blocked = [dataclasses.replace(part, name=f"p{i}") for i in range(3)]  # B holds two at most
    # the queue starts two objects on A (its capacity)
    plan = plan_domain(domain.with_objects((blocked[0], nowhere)))
    assert plan.object("stuck").status is Status.SKIPPED
    assert "cannot be reached from the initial state" in plan.object("stuck").reason
    full = domain.with_objects(blocked[:2])
    full = Domain(
        full.scenario,
        (*full.end_effectors[:3], EndEffector("B", "table", False, 1)),
        full.workspaces,
        full.objects,
    ).check()
    plan = plan_domain(full)
    assert plan.object("p0").status is Status.PLANNED
    assert plan.object("p1").status is Status.SKIPPED
    assert (
        "occupy forever" in plan.object("p1").reason
        and "B (held forever by p0)" in plan.object("p1").reason
    )
    assert validate_plan(plan, full) == []


def test_initial_states_over_capacity_are_refused() -> None:
    domain = _two_routes()
    part = domain.object("part")
    crowded = domain.with_objects(tuple(dataclasses.replace(part, name=f"p{i}") for i in range(3)))
    with pytest.raises(PlanningError, match="A holds 3 objects at t=0"):
        plan_domain(crowded)


def test_unknown_planner_is_refused() -> None:
    with pytest.raises(PlanningError, match="unknown planner 'astar'"):
        plan_domain(_two_routes(), "astar")


def test_shift_late_keeps_a_single_object_plan_valid() -> None:
    domain = _two_routes()
    timelines = build_timelines(domain.end_effectors, domain.travel_time)
    obj = domain.objects[0]
    found = sipp_search(obj, SearchGraph(obj), timelines)
    assert found is not None
    assert shift_late(found, timelines) == found.path  # nothing to wait for


@pytest.mark.parametrize(("arms", "mobiles", "objects", "seed"), [(4, 2, 25, 4), (2, 2, 30, 8)])
@pytest.mark.parametrize("planner", ["sipp", "paper"])
def test_late_timing_keeps_each_hold_in_its_gap(
    arms: int, mobiles: int, objects: int, seed: int, planner: str
) -> None:
    """Issue 13: on these factories a hand-over's start fell one rounding step before the
    taker's gap, the shift found no gap for the hold and moved its release past the next
    object's take (a capacity-1 robot holding two objects; a take before release + travel)."""
    domain = line_factory(arms, mobiles, objects, seed)
    for timing in ("late", "early"):
        assert validate_plan(plan_domain(domain, planner, timing=timing), domain) == []


def _table_hand_over() -> Domain:
    """Arm ``giver`` puts the part on the table in w1; arm ``taker``, waiting in w0, takes it
    there and puts it on table B in w0."""
    ees = (
        EndEffector("A", "table", False, 1),
        EndEffector("giver", "arm", True, 1, "w0", {("w0", "w1"): 2.0, ("w1", "w0"): 2.0}),
        EndEffector("T", "table", False, 1),
        EndEffector("taker", "arm", True, 1, "w0", {("w0", "w1"): 1.5, ("w1", "w0"): 1.5}),
        EndEffector("B", "table", False, 1),
    )
    arcs = (
        Arc(State("A", "g", "w0"), State("giver", "g", "w0"), 1.0),
        Arc(State("giver", "g", "w0"), State("giver", "g", "w1"), 2.0),
        Arc(State("giver", "g", "w1"), State("T", "g", "w1"), 1.0),
        Arc(State("T", "g", "w1"), State("taker", "g", "w1"), 1.0),
        Arc(State("taker", "g", "w1"), State("taker", "g", "w0"), 1.5),
        Arc(State("taker", "g", "w0"), State("B", "g", "w0"), 1.0),
    )
    obj = ObjectSpec("part", 0.0, State("A", "g", "w0"), State("B", "g", "w0"), arcs)
    return Domain("table_hand_over", ees, (Workspace("w0"), Workspace("w1")), (obj,)).check()


@pytest.mark.parametrize("timing", ["early", "late"])
@pytest.mark.parametrize("planner", ["sipp", "paper"])
def test_an_arm_drawing_back_is_followed_by_the_taker_only_once_it_let_go(
    planner: str, timing: str
) -> None:
    """Nominal domains let the taker travel in while the giver still lets go: it takes the
    part when it is down (t = 4 s). With the arms drawing back (motion durations), the taker
    travels there (1.5 s) only once the giver's transition is over: it takes it at 5.5 s, the
    plan stays valid, and every later step moves by the same 1.5 s."""
    nominal = _table_hand_over()
    drawing = nominal.drawing_back("arm")
    assert [e.draws_back for e in drawing.end_effectors] == [False, True, False, True, False]
    take = State("T", "g", "w1")
    before = plan_domain(nominal, planner, timing=timing)
    after = plan_domain(drawing, planner, timing=timing)
    start = {
        name: next(s.start for s in p.object("part").steps if s.source == take)
        for name, p in (("before", before), ("after", after))
    }
    assert start == pytest.approx({"before": 4.0, "after": 5.5})
    assert after.makespan == pytest.approx(before.makespan + 1.5)
    assert validate_plan(after, drawing) == []


def test_drawing_back_is_kept_in_the_domain_json() -> None:
    from mhandling.planning.domain import domain_from_json

    drawing = _table_hand_over().drawing_back("arm")
    again = domain_from_json(drawing.to_json(), "<test>")
    assert again.ee("taker").draws_back and not again.ee("T").draws_back
