"""Timelines keep their gaps up to date in place as holds are added (no rebuild), and agree
with a rebuild from scratch."""

from __future__ import annotations

import random

import pytest

from mhandling.domain import EndEffector
from mhandling.timeline import INF, Hold, Timeline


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
