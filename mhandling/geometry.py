"""Axis-aligned boxes and the derivation of workspaces from reachable regions (pure math).

:class:`Box`, :func:`distance`, and :func:`derive_regions`, which cuts the reach cuboids of
the end-effectors into the regions covered by at least two of them (the paper's Fig. 3 and 4).
Lengths in metres. See docs/scenarios.md#scenario-files.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Box:
    """An axis-aligned box ``[lo, hi]`` [m]."""

    lo: Vec3
    hi: Vec3

    @property
    def centre(self) -> Vec3:
        return (
            0.5 * (self.lo[0] + self.hi[0]),
            0.5 * (self.lo[1] + self.hi[1]),
            0.5 * (self.lo[2] + self.hi[2]),
        )

    @property
    def size(self) -> Vec3:
        return (self.hi[0] - self.lo[0], self.hi[1] - self.lo[1], self.hi[2] - self.lo[2])

    @property
    def volume(self) -> float:
        sx, sy, sz = self.size
        return sx * sy * sz

    def contains(self, p: Sequence[float], tol: float = 1e-9) -> bool:
        return all(self.lo[i] - tol <= p[i] <= self.hi[i] + tol for i in range(3))

    def contains_box(self, other: Box, tol: float = 1e-9) -> bool:
        return all(
            self.lo[i] - tol <= other.lo[i] and other.hi[i] <= self.hi[i] + tol for i in range(3)
        )

    def grown(self, margin: float) -> Box:
        """The box enlarged by ``margin`` [m] on every side."""
        lo, hi = self.lo, self.hi
        return Box(
            (lo[0] - margin, lo[1] - margin, lo[2] - margin),
            (hi[0] + margin, hi[1] + margin, hi[2] + margin),
        )

    def intersection(self, other: Box) -> Box | None:
        lo = tuple(max(a, b) for a, b in zip(self.lo, other.lo, strict=True))
        hi = tuple(min(a, b) for a, b in zip(self.hi, other.hi, strict=True))
        if any(lo[i] >= hi[i] for i in range(3)):
            return None
        return Box((lo[0], lo[1], lo[2]), (hi[0], hi[1], hi[2]))

    @staticmethod
    def hull(boxes: Iterable[Box]) -> Box:
        boxes = list(boxes)
        lo = tuple(min(b.lo[i] for b in boxes) for i in range(3))
        hi = tuple(max(b.hi[i] for b in boxes) for i in range(3))
        return Box((lo[0], lo[1], lo[2]), (hi[0], hi[1], hi[2]))


def distance(a: Sequence[float], b: Sequence[float], *, planar: bool = False) -> float:
    """Euclidean distance [m]; ``planar`` ignores z (floor robots)."""
    dims = 2 if planar else 3
    return math.sqrt(sum((a[i] - b[i]) ** 2 for i in range(dims)))


@dataclass(frozen=True)
class Region:
    """A derived workspace region: its box and the end-effectors that reach all of it."""

    box: Box
    reached_by: frozenset[str]


def derive_regions(
    reach: Mapping[str, Sequence[Box]], min_cover: int = 2, active: Iterable[str] | None = None
) -> list[Region]:
    """Regions covered by at least ``min_cover`` end-effectors, one per connected set of cells
    with the same covering end-effectors, ordered by centre (x, then y, then z).

    With ``active`` given, a region must also be covered by one of those end-effectors (two
    passive ones, a table and a tray, cannot hand an object over). A connected set of cells
    that is not a box is approximated by its bounding box.
    """
    must = None if active is None else frozenset(active)
    boxes = [(ee, b) for ee, bs in reach.items() for b in bs]
    cuts = [sorted({c for _, b in boxes for c in (b.lo[i], b.hi[i])}) for i in range(3)]
    cells: dict[tuple[int, int, int], frozenset[str]] = {}
    for ix, iy, iz in itertools.product(*(range(len(c) - 1) for c in cuts)):
        mid = (
            0.5 * (cuts[0][ix] + cuts[0][ix + 1]),
            0.5 * (cuts[1][iy] + cuts[1][iy + 1]),
            0.5 * (cuts[2][iz] + cuts[2][iz + 1]),
        )
        cover = frozenset(ee for ee, b in boxes if b.contains(mid, tol=0.0))
        if len(cover) >= min_cover and (must is None or cover & must):
            cells[(ix, iy, iz)] = cover
    regions: list[Region] = []
    seen: set[tuple[int, int, int]] = set()
    for start, cover in sorted(cells.items()):
        if start in seen:
            continue
        component = []
        stack = [start]
        seen.add(start)
        while stack:
            cell = stack.pop()
            component.append(cell)
            for axis in range(3):
                for step in (-1, 1):
                    nb = list(cell)
                    nb[axis] += step
                    key = (nb[0], nb[1], nb[2])
                    if key not in seen and cells.get(key) == cover:
                        seen.add(key)
                        stack.append(key)
        box = Box.hull(
            Box(
                (cuts[0][c[0]], cuts[1][c[1]], cuts[2][c[2]]),
                (cuts[0][c[0] + 1], cuts[1][c[1] + 1], cuts[2][c[2] + 1]),
            )
            for c in component
        )
        regions.append(Region(box, cover))
    regions.sort(
        key=lambda r: (
            round(r.box.centre[0], 6),
            round(r.box.centre[1], 6),
            round(r.box.centre[2], 6),
        )
    )
    return regions
