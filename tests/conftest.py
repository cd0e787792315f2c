"""Shared fixtures: paths to test data and a generator of arbitrary random domains."""

from __future__ import annotations

import os
import tempfile

# MuJoCo picks its OpenGL backend when it is first imported, and test modules are imported
# at collection: choose headless EGL before any of them can import mujoco.
os.environ.setdefault("MUJOCO_GL", "egl")
# Every planner checks its own plan with the validator before returning it, in this process and
# in the command lines the tests start (mhandling.plans.validate.CHECK_ENV): an invalid plan fails
# the test that made it, naming the rule.
os.environ["MHANDLING_CHECK_PLANS"] = "1"
# Motion durations are cached per scene (mhandling.sim.durations): in a folder of this test
# session, shared by its command lines, never the user's cache.
os.environ.setdefault("MHANDLING_CACHE", tempfile.mkdtemp(prefix="mhandling-test-cache-"))

import random
from pathlib import Path

import pytest

from mhandling.planning.domain import Arc, Domain, EndEffector, ObjectSpec, State, Workspace

DATA = Path(__file__).parent / "data"
EXAMPLES = DATA / "examples"


@pytest.fixture
def examples() -> Path:
    return EXAMPLES


def random_domain(seed: int, n_objects: int = 5) -> Domain:
    """An arbitrary factory: random end-effectors, reachability and arcs (not a line).

    Tables (capacity 1 to 3, not movable), arms and mobiles (capacity 1, some with capacity 2,
    movable, with a home and travel times); every object goes between two table states.
    """
    rng = random.Random(seed)
    n_ws = rng.randint(3, 6)
    wss = [f"w{i}" for i in range(n_ws)]
    ees: list[EndEffector] = []
    reach: dict[str, list[str]] = {}
    grasps: dict[str, list[str]] = {}
    for i in range(rng.randint(2, 3)):
        name = f"table{i}"
        reach[name] = rng.sample(wss, rng.randint(1, 2))
        grasps[name] = ["g0"]
        ees.append(EndEffector(name, "table", False, rng.randint(1, 3)))
    for i in range(rng.randint(2, 4)):
        name = f"robot{i}"
        reach[name] = rng.sample(wss, rng.randint(2, min(4, n_ws)))
        grasps[name] = [f"g{k}" for k in range(rng.randint(1, 2))]
        travel = {
            (a, b): round(rng.uniform(0.5, 3.0), 3)
            for a in reach[name]
            for b in reach[name]
            if a != b
        }
        capacity = 2 if rng.random() < 0.2 else 1
        ees.append(EndEffector(name, "robot", True, capacity, rng.choice(reach[name]), travel))
    arcs: list[Arc] = []
    for e in ees:
        if e.movable:
            for g in grasps[e.name]:
                for a in reach[e.name]:
                    for b in reach[e.name]:
                        if a != b and rng.random() < 0.8:
                            arcs.append(
                                Arc(
                                    State(e.name, g, a),
                                    State(e.name, g, b),
                                    round(rng.uniform(0.5, 4), 3),
                                )
                            )
    for w in wss:
        here = [(e, g) for e in ees for g in grasps[e.name] if w in reach[e.name]]
        for ei, ga in here:
            for ej, gb in here:
                if ei.name != ej.name and (ei.movable or ej.movable) and rng.random() < 0.7:
                    arcs.append(
                        Arc(
                            State(ei.name, ga, w),
                            State(ej.name, gb, w),
                            round(rng.uniform(0.5, 3), 3),
                        )
                    )
    tables = [e for e in ees if not e.movable]
    table_states = [State(t.name, "g0", w) for t in tables for w in reach[t.name]]
    objects = []
    for k in range(n_objects):
        init, goal = rng.sample(table_states, 2)
        objects.append(ObjectSpec(f"o{k}", round(rng.uniform(0, 5), 3), init, goal, tuple(arcs)))
    domain = Domain(f"random{seed}", tuple(ees), tuple(Workspace(w) for w in wss), tuple(objects))
    # objects may only start where there is room: keep the queue within initial capacities
    counts: dict[str, int] = {}
    kept = []
    cap = {e.name: e.capacity for e in ees}
    for o in domain.objects:
        if (
            counts.get(o.initial.ee, 0) < cap[o.initial.ee]
            and o.initial in o.states()
            and o.goal in o.states()
        ):
            counts[o.initial.ee] = counts.get(o.initial.ee, 0) + 1
            kept.append(o)
    return domain.with_objects(kept).check()
