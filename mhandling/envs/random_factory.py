"""The superset domain of generated line factories (:func:`line_universe`), which keeps the
spaces of ``RandomFactory-v0`` fixed while every reset draws a new factory.

It has every end-effector, displacement and grasp transition that
:func:`mhandling.planning.generate.line_factory` can make for the given counts, with 0 s
durations; each drawn factory is bound to it (:meth:`mhandling.envs.decision.Tables.bind`)
and the actions of the arcs it lacks are never allowed.
"""

from __future__ import annotations

import itertools

from mhandling.planning.domain import Arc, Domain, EndEffector, ObjectSpec, State, Workspace
from mhandling.planning.generate import handover_pairs


def line_universe(n_arms: int, n_mobiles: int, n_objects: int, grasps_per_ee: int = 2) -> Domain:
    """The superset domain of :func:`~mhandling.planning.generate.line_factory` for these counts."""
    n_ws = 2 * n_arms + 1
    last = n_ws - 1
    every = tuple(range(n_ws))
    reaches: list[tuple[EndEffector, tuple[int, ...]]] = [
        (EndEffector("table_in", "table", False, max(8, n_objects)), (0,)),
        (EndEffector("table_out", "table", False, max(8, n_objects)), (last,)),
    ]
    reaches += [
        (EndEffector(f"arm{k}", "arm", True, 1), (2 * k, 2 * k + 1, 2 * k + 2))
        for k in range(n_arms)
    ]
    reaches += [(EndEffector(f"mobile{j}", "mobile", True, 1), every) for j in range(n_mobiles)]
    reaches += [(EndEffector(f"bench{w}", "table", False, 2), (w,)) for w in range(1, last)]
    grasps = [f"g{i}" for i in range(grasps_per_ee)]
    arcs: list[Arc] = []
    for ee, reach in reaches:
        if not ee.movable:
            continue
        for g in grasps:
            for a, b in itertools.pairwise(reach):
                arcs.append(Arc(State(ee.name, g, f"w{a}"), State(ee.name, g, f"w{b}"), 0.0))
                arcs.append(Arc(State(ee.name, g, f"w{b}"), State(ee.name, g, f"w{a}"), 0.0))
    for w, ei, ga, ej, gb in handover_pairs(reaches, n_ws, grasps):
        arcs.append(Arc(State(ei.name, ga, f"w{w}"), State(ej.name, gb, f"w{w}"), 0.0))
    shared = tuple(arcs)
    start = State("table_in", grasps[0], "w0")
    objects = tuple(
        ObjectSpec(f"object{i + 1}", 0.0, start, start, shared, "part") for i in range(n_objects)
    )
    workspaces = tuple(Workspace(f"w{i}") for i in every)
    return Domain(
        f"line-universe-{n_arms}arms-{n_mobiles}mobiles-{n_objects}objects",
        tuple(ee for ee, _ in reaches),
        workspaces,
        objects,
    )
