"""Generated factories for tests and benchmarks: a line of arms with mobile robots beside it.

:func:`line_factory` lays ``2 * n_arms + 1`` workspaces along x, with arms, mobile robots,
benches and optional conveyor belts, and a queue of objects between ``table_in`` and
``table_out``. Durations [s] come from positions; all randomness from ``seed``. See
docs/scenarios.md#generated-factories.
"""

from __future__ import annotations

import math
import random
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass

from mhandling.planning.domain import Arc, Domain, EndEffector, ObjectSpec, State, Workspace

SPACING = 0.5  #: distance [m] between neighbouring workspaces along x
ARM_SPEED = 0.4  #: empty and loaded speed of an arm's end-effector [m/s]
MOBILE_SPEED = 0.5  #: speed of a mobile robot [m/s]
BELT_SPEED = 0.4  #: speed of a conveyor's pallet [m/s]
LOAD_SETTLE = 0.2  #: extra time [s] of a displacement with an object over the empty travel
HANDOVER = (1.0, 2.5)  #: range [s] of grasp-transition durations
RELEASE_GAP = (0.5, 3.0)  #: range [s] between the releases of consecutive objects


@dataclass(frozen=True)
class _Reach:
    """One end-effector as the generator sees it: its reachable workspaces (indices)."""

    ee: EndEffector
    workspaces: tuple[int, ...]
    speed: float  # [m/s]; 0 for a non-movable end-effector


def handover_pairs(
    reaches: Iterable[tuple[EndEffector, Sequence[int]]], n_ws: int, grasps: Sequence[str]
) -> Iterator[tuple[int, EndEffector, str, EndEffector, str]]:
    """The grasp transitions of a line, in a fixed order: ``(w, giver, grasp, taker, grasp)``
    for every workspace index ``w`` and every two different end-effectors that reach it, at
    least one of them movable, and every pair of grasps."""
    reaches = list(reaches)
    for w in range(n_ws):
        here = [ee for ee, reach in reaches if w in reach]
        for ei in here:
            for ej in here:
                if ei is ej or not (ei.movable or ej.movable):
                    continue
                for ga in grasps:
                    for gb in grasps:
                        yield w, ei, ga, ej, gb


def line_factory(
    n_arms: int,
    n_mobiles: int,
    n_objects: int,
    seed: int = 0,
    *,
    grasps_per_ee: int = 2,
    n_conveyors: int = 0,
) -> Domain:
    """A generated line factory with its queue of objects (see
    docs/scenarios.md#generated-factories). The same arguments give the same domain.

    Args:
        n_arms: Arms along the line (at least one); the line has ``2 * n_arms + 1`` workspaces.
        n_mobiles: Mobile robots (capacity one) across the middle of the line.
        n_objects: Objects in the queue, each from ``table_in`` to ``table_out`` or back.
        seed: Seed of every random draw.
        grasps_per_ee: Grasps of each end-effector, named ``g0``, ``g1``, ...
        n_conveyors: Conveyor belts, spread evenly along the line (each spans two arms, so a
            line needs at least two arms per conveyor). Without them the factory is the same
            as before they existed, draw for draw.

    Raises:
        ValueError: When a count is out of range.
    """
    if n_arms < 1:
        raise ValueError(f"n_arms must be at least 1, got {n_arms}")
    if n_mobiles < 0 or n_objects < 0:
        raise ValueError(
            f"n_mobiles and n_objects must be non-negative, got {n_mobiles} and {n_objects}"
        )
    if grasps_per_ee < 1:
        raise ValueError(f"grasps_per_ee must be at least 1, got {grasps_per_ee}")
    if n_conveyors < 0 or (n_conveyors and 2 * n_conveyors > n_arms):
        raise ValueError(
            f"n_conveyors must be between 0 and n_arms / 2 = {n_arms // 2}, got {n_conveyors}"
        )
    rng = random.Random(f"mhandling.line_factory/{seed}/factory")
    n_ws = 2 * n_arms + 1
    last = n_ws - 1
    centres = [(SPACING * i, rng.uniform(-0.1, 0.1), 0.8) for i in range(n_ws)]
    workspaces = tuple(
        Workspace(
            f"w{i}",
            ((x - 0.2, y - 0.2, z - 0.15), (x + 0.2, y + 0.2, z + 0.15)),
        )
        for i, (x, y, z) in enumerate(centres)
    )

    def dist(a: int, b: int) -> float:
        return math.dist(centres[a], centres[b])

    def travel(reach: tuple[int, ...], speed: float) -> dict[tuple[str, str], float]:
        return {
            (f"w{a}", f"w{b}"): round(dist(a, b) / speed, 3) for a in reach for b in reach if a != b
        }

    capacity = max(8, n_objects)
    reaches: list[_Reach] = [
        _Reach(EndEffector("table_in", "table", False, capacity), (0,), 0.0),
        _Reach(EndEffector("table_out", "table", False, capacity), (last,), 0.0),
    ]
    for k in range(n_arms):
        arm = (2 * k, 2 * k + 1, 2 * k + 2)
        ee = EndEffector(f"arm{k}", "arm", True, 1, f"w{2 * k + 1}", travel(arm, ARM_SPEED))
        reaches.append(_Reach(ee, arm, ARM_SPEED))
    for j, reach in enumerate(_mobile_reaches(n_mobiles, last, rng)):
        home = f"w{reach[len(reach) // 2]}"
        ee = EndEffector(f"mobile{j}", "mobile", True, 1, home, travel(reach, MOBILE_SPEED))
        reaches.append(_Reach(ee, reach, MOBILE_SPEED))
    reaches += _benches(reaches, last, rng)
    belts = []
    for c in range(n_conveyors):  # belt starts spread over the even workspaces 0 .. last - 4
        step = (n_arms - 2) / (n_conveyors - 1) if n_conveyors > 1 else 0.0
        a = 2 * round(c * step) if n_conveyors > 1 else 2 * ((n_arms - 2) // 2)
        stops = (a, a + 2, a + 4)
        ee = EndEffector(f"conveyor{c}", "conveyor", True, 1, f"w{a}", travel(stops, BELT_SPEED))
        belts.append(_Reach(ee, stops, BELT_SPEED))

    grasps = [f"g{i}" for i in range(grasps_per_ee)]
    states: dict[tuple[str, str, int], State] = {}

    def state(ee: str, grasp: str, w: int) -> State:
        """One instance per state: dictionary look-ups in the planner then match by identity."""
        return states.setdefault((ee, grasp, w), State(ee, grasp, f"w{w}"))

    arcs: list[Arc] = []
    for r in reaches + belts:  # displacements between adjacent workspaces (belts: forward)
        if not r.ee.movable:
            continue
        for g in grasps:
            for a, b in zip(r.workspaces, r.workspaces[1:], strict=False):
                d = round(dist(a, b) / r.speed + LOAD_SETTLE, 3)
                arcs.append(Arc(state(r.ee.name, g, a), state(r.ee.name, g, b), d))
                if r.ee.kind != "conveyor":
                    arcs.append(Arc(state(r.ee.name, g, b), state(r.ee.name, g, a), d))
    handover: dict[tuple[str, str, str, str], float] = {}
    for w, ei, ga, ej, gb in handover_pairs(((r.ee, r.workspaces) for r in reaches), n_ws, grasps):
        key = (ei.name, ga, ej.name, gb)
        if key not in handover:
            handover[key] = round(rng.uniform(*HANDOVER), 3)
        arcs.append(Arc(state(ei.name, ga, w), state(ej.name, gb, w), handover[key]))
    brng = random.Random(f"mhandling.line_factory/{seed}/conveyors")
    for belt in belts:  # hand-overs between a pallet and whoever meets it at a stop
        for w in belt.workspaces:
            for other in (r.ee for r in reaches if w in r.workspaces):
                for ga in grasps:
                    for gb in grasps:
                        d = round(brng.uniform(*HANDOVER), 3)
                        arcs.append(Arc(state(other.name, ga, w), state(belt.ee.name, gb, w), d))
                        d = round(brng.uniform(*HANDOVER), 3)
                        arcs.append(Arc(state(belt.ee.name, gb, w), state(other.name, ga, w), d))
    shared_arcs = tuple(arcs)

    orng = random.Random(f"mhandling.line_factory/{seed}/objects")
    objects = []
    release = 0.0
    for i in range(n_objects):
        release += orng.uniform(*RELEASE_GAP)
        ends = [
            state("table_in", orng.choice(grasps), 0),
            state("table_out", orng.choice(grasps), last),
        ]
        if orng.random() < 0.5:
            ends.reverse()
        objects.append(
            ObjectSpec(f"object{i + 1}", round(release, 3), ends[0], ends[1], shared_arcs, "part")
        )
    belt_name = f"-{n_conveyors}conveyors" if n_conveyors else ""
    scenario = f"line-{n_arms}arms-{n_mobiles}mobiles{belt_name}-{n_objects}objects-seed{seed}"
    return Domain(
        scenario,
        tuple(r.ee for r in reaches + belts),
        workspaces,
        tuple(objects),
    ).check(scenario)


def _mobile_reaches(n_mobiles: int, last: int, rng: random.Random) -> list[tuple[int, ...]]:
    """Consecutive workspaces of each mobile robot: three to five, spread over the middle."""
    lo, hi = (1, last - 1) if last >= 4 else (0, last)  # keep off the tables when there is room
    out = []
    for j in range(n_mobiles):
        if n_mobiles == 1:
            centre = 0.5 * (lo + hi)
        else:  # spread the centres over the middle half of the line
            quarter = 0.25 * (hi - lo)
            centre = lo + quarter + j * (hi - lo - 2 * quarter) / (n_mobiles - 1)
        half = rng.randint(1, 2)
        c = round(centre)
        a, b = max(lo, c - half), min(hi, c + half)
        out.append(tuple(range(a, b + 1)))
    return out


def _benches(reaches: list[_Reach], last: int, rng: random.Random) -> list[_Reach]:
    """Benches on about a third of the inner workspaces that two movable end-effectors share."""
    shared = [
        w
        for w in range(1, last)
        if sum(1 for r in reaches if r.ee.movable and w in r.workspaces) >= 2
    ]
    if not shared:
        return []
    chosen = sorted(rng.sample(shared, max(1, len(shared) // 3)))
    return [
        _Reach(EndEffector(f"bench{w}", "table", False, rng.randint(1, 2)), (w,), 0.0)
        for w in chosen
    ]
