"""Timelines keep their gaps up to date in place as holds are added (no rebuild), and agree
with a rebuild from scratch."""

from __future__ import annotations

import random

import pytest

from mhandling.planning.domain import EndEffector
from mhandling.planning.timeline import INF, Hold, Timeline


def _travel(a: str | None, b: str) -> float:
    return 0.0 if a is None or a == b else 1.5


@pytest.mark.parametrize("seed", range(20))
def test_gaps_split_in_place_equal_a_rebuild(seed: int) -> None:
    rng = random.Random(seed)
    ee = EndEffector("m", "mobile", True, 1, "w0")
    live = Timeline(ee, _travel)
    t = 0.0
    holds = []
    for k in range(30):  # disjoint holds, added in random order
        t += rng.uniform(0.1, 3.0)
        end = t + rng.uniform(0.5, 2.0)
        holds.append(Hold("m", f"o{k}", t, end, f"w{rng.randint(0, 2)}", f"w{rng.randint(0, 2)}"))
        t = end
    holds.append(Hold("m", "last", t + 1.0, INF, "w1", None))
    rng.shuffle(holds)
    for h in holds:
        live.gaps  # noqa: B018 - the cache exists, so the next add splits a gap in place
        live.add(h)
        fresh = Timeline(ee, _travel)
        for g in live.holds:
            fresh.add(g)
        assert live.gaps == fresh.gaps
        assert [live.first_gap_after(x) for x in (0.0, 10.0, t)] == [
            fresh.first_gap_after(x) for x in (0.0, 10.0, t)
        ]


@pytest.mark.parametrize("seed", range(40))
def test_gaps_merged_in_place_equal_a_rebuild(seed: int) -> None:
    """Removing holds (some touching their neighbours, one held from t = 0, objects with two
    holds) joins gaps in place exactly as a rebuild from scratch would leave them."""
    rng = random.Random(seed)
    ee = EndEffector("m", "mobile", True, 1, "w0")
    live = Timeline(ee, _travel)
    t = rng.choice([0.0, 0.5])
    holds = []
    if t == 0.0:
        t = rng.uniform(0.5, 2.0)
        holds.append(Hold("m", "first", 0.0, t, None, "w1", initial=True))
    for _ in range(25):
        t += rng.choice([0.0, 0.0, rng.uniform(0.1, 3.0)])  # a third touch the one before
        end = t + rng.uniform(0.5, 2.0)
        name = f"o{rng.randint(0, 18)}"  # some objects hold it twice
        holds.append(Hold("m", name, t, end, f"w{rng.randint(0, 2)}", f"w{rng.randint(0, 2)}"))
        t = end
    holds.append(Hold("m", "last", t + rng.choice([0.0, 1.0]), INF, "w1", None))
    for h in holds:
        live.add(h)
    names = sorted({h.object for h in holds})
    rng.shuffle(names)
    for name in names:
        live.gaps  # noqa: B018 - the cache exists, so removing merges gaps in place
        live.remove_object(name)
        fresh = Timeline(ee, _travel)
        for g in live.holds:
            fresh.add(g)
        assert live.gaps == fresh.gaps
        assert live.holds == sorted(live.holds, key=lambda h: (h.start, h.end))


def test_a_hold_overlapping_by_a_rounding_step_is_removed_by_a_rebuild() -> None:
    ee = EndEffector("m", "mobile", True, 1, "w0")
    live = Timeline(ee, _travel)
    for h in (
        Hold("m", "a", 1.0, 2.0000000000000004, "w0", "w1"),  # ends a rounding step late
        Hold("m", "b", 2.0, 3.0, "w1", "w2"),
        Hold("m", "b", 4.0, 5.0, "w2", "w0"),  # b holds it twice
        Hold("m", "c", 6.0, INF, "w0", None),
    ):
        live.add(h)
    live.gaps  # noqa: B018
    live.remove_object("b")
    fresh = Timeline(ee, _travel)
    for g in live.holds:
        fresh.add(g)
    assert [h.object for h in live.holds] == ["a", "c"]
    assert live.gaps == fresh.gaps
