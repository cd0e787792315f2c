"""The occupancy grid of a factory floor (:class:`OccupancyGrid`).

The part of a scene's collision geometry within a z band, projected onto the floor (exact for
boxes and spheres, disks for capsules and vertical cylinders, bounding boxes otherwise) and
rasterised into cells, each with the entity that occupies it. Units: metres.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from mhandling.sim.motion.validity import kinematics_copy
from mhandling.sim.scene import names
from mhandling.sim.scene.builder import Scene, geom_entity

#: default z band [m] of an occupancy grid: the height a mobile robot and its load occupy
BASE_Z_BAND: tuple[float, float] = (0.0, 1.0)


#: free floor [m] added around the scene's geometry on every side of an occupancy grid
GRID_MARGIN = 1.0
#: fraction of a cell by which a point on a cell boundary is taken into the upper cell (floating
#: point: the same point then lies in the same cell for every origin on the lattice)
ON_BOUNDARY = 1e-9


def geom_corners(model: mujoco.MjModel, data: mujoco.MjData, geom: int) -> np.ndarray:
    """The 8 corners [m] of a geom's bounding box (in its own frame), in the world frame."""
    centre, half = model.geom_aabb[geom, :3], model.geom_aabb[geom, 3:]
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    local = centre + signs * half
    rot = data.geom_xmat[geom].reshape(3, 3)
    return np.asarray(data.geom_xpos[geom] + local @ rot.T)


def _convex_hull(points: np.ndarray) -> np.ndarray:
    """Vertices of the convex hull of 2D points, counter-clockwise (monotone chain)."""
    pts = sorted({(round(float(x), 12), round(float(y), 12)) for x, y in points})
    if len(pts) <= 2:
        return np.array(pts)

    def cross(o: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, float]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[tuple[float, float]] = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def _inside_convex(hull: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Whether each point (x, y) lies in the counter-clockwise convex polygon ``hull``
    (boundary included)."""
    inside = np.ones(x.shape, dtype=bool)
    for k in range(len(hull)):
        ax, ay = hull[k]
        bx, by = hull[(k + 1) % len(hull)]
        inside &= (bx - ax) * (y - ay) - (by - ay) * (x - ax) >= -1e-12
    return inside


def _cap_radius(radius: float, z: float, z_band: tuple[float, float]) -> float:
    """Horizontal radius [m] of the part of a sphere (centre height ``z``) within the band."""
    below, above = z_band[0] - z, z - z_band[1]
    off = max(below, above, 0.0)
    return math.sqrt(radius * radius - off * off) if off < radius else 0.0


def _slab_polygon(corners: np.ndarray, z_band: tuple[float, float]) -> np.ndarray | None:
    """The floor projection (convex hull, 2D) of the part of a box (its 8 corners, ordered
    by the bits of (x, y, z) sign) between the band's heights, or ``None`` when it lies
    outside the band."""
    lo, hi = z_band
    z = corners[:, 2]
    pts = [corners[(z >= lo) & (z <= hi), :2]]
    for i in range(8):
        for bit in (1, 2, 4):
            j = i ^ bit
            if j < i:
                continue
            zi, zj = z[i], z[j]
            for level in (lo, hi):
                if (zi - level) * (zj - level) < 0:
                    t = (level - zi) / (zj - zi)
                    pts.append((corners[i, :2] + t * (corners[j, :2] - corners[i, :2]))[None])
    flat = np.vstack(pts)
    return flat if len(flat) else None


#: a geom's floor projection: ("polygon", points whose hull it is) or ("disks", centres
#: (k, 2), radii (k,))
FloorShape = tuple[str, np.ndarray, np.ndarray | None]


def _floor_shape(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    geom: int,
    z_band: tuple[float, float],
    spacing: float,
) -> FloorShape | None:
    """The projection on the floor of the part of ``geom`` within ``z_band``: exact for
    boxes and spheres, for capsules a union of disks covering it (sampled along the axis every
    ``spacing`` at most, radii grown by half of it), for vertical cylinders a disk, for other
    shapes the projection of the geom's bounding box. ``None`` outside the band."""
    gtype = int(model.geom_type[geom])
    size = model.geom_size[geom]
    centre = np.array(data.geom_xpos[geom])
    rot = data.geom_xmat[geom].reshape(3, 3)
    if gtype == mujoco.mjtGeom.mjGEOM_SPHERE:
        cap = _cap_radius(float(size[0]), float(centre[2]), z_band)
        return ("disks", centre[None, :2], np.array([cap])) if cap > 0 else None
    if gtype == mujoco.mjtGeom.mjGEOM_CAPSULE:
        r, half = float(size[0]), float(size[1])
        axis = rot[:, 2]
        n = max(2, math.ceil(2 * half / spacing) + 1)
        ts = np.linspace(-half, half, n)
        pts = centre + ts[:, None] * axis
        rho = np.array([_cap_radius(r, float(p[2]), z_band) for p in pts])
        padded = np.maximum(rho, np.maximum(np.roll(rho, 1), np.roll(rho, -1)))
        padded[0], padded[-1] = max(rho[0], rho[1]), max(rho[-1], rho[-2])
        keep = padded > 0
        if not keep.any():
            return None
        step = 2 * half / (n - 1)
        return ("disks", pts[keep, :2], padded[keep] + 0.5 * step)
    if gtype == mujoco.mjtGeom.mjGEOM_CYLINDER and abs(rot[2, 2]) > 0.999:
        r, half = float(size[0]), float(size[1])
        if centre[2] + half < z_band[0] or centre[2] - half > z_band[1]:
            return None
        return ("disks", centre[None, :2], np.array([r]))
    corners = geom_corners(model, data, geom)
    poly = _slab_polygon(corners, z_band)
    return None if poly is None else ("polygon", poly, None)


def _floor_shapes(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    skip: np.ndarray,
    z_band: tuple[float, float],
    spacing: float,
) -> Iterator[tuple[int, FloorShape]]:
    """(geom, its floor shape) for every collision geom that is not a plane, not skipped, and
    reaches into the z band."""
    collides = (model.geom_contype | model.geom_conaffinity) != 0
    for g in range(model.ngeom):
        if not collides[g] or skip[g] or model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE:
            continue
        shape = _floor_shape(model, data, g, z_band, spacing)
        if shape is not None:
            yield g, shape


def _shape_extent(shape: FloorShape) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper (x, y) corners [m] of a floor shape's bounding box."""
    kind, pts, radii = shape
    if kind == "disks" and radii is not None:
        return (pts - radii[:, None]).min(axis=0), (pts + radii[:, None]).max(axis=0)
    return pts.min(axis=0), pts.max(axis=0)


def _rasterise(shape: FloorShape, gx: np.ndarray, gy: np.ndarray, half: float) -> np.ndarray:
    """Which cells (centres ``gx``, ``gy``, half side ``half``) a floor shape touches."""
    kind, pts, radii = shape
    if kind == "polygon":
        # a cell meets the polygon when its centre lies in the polygon grown by the cell
        offsets = np.array([[-half, -half], [-half, half], [half, -half], [half, half]])
        hull = _convex_hull((pts[:, None, :] + offsets[None, :, :]).reshape(-1, 2))
        if len(hull) < 3:
            return np.zeros(gx.shape, dtype=bool)
        return _inside_convex(hull, gx, gy)
    assert radii is not None
    hit = np.zeros(gx.shape, dtype=bool)
    for (px, py), rho in zip(pts, radii, strict=True):
        # distance from the disk's centre to each cell square
        dx = np.maximum(np.abs(gx - px) - half, 0.0)
        dy = np.maximum(np.abs(gy - py) - half, 0.0)
        hit |= dx * dx + dy * dy <= rho * rho
    return hit


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """A 2D grid of the factory floor: which cells the standing geometry covers.

    Cell ``(i, j)`` covers ``x`` in ``[x0 + i r, x0 + (i + 1) r)`` and ``y`` likewise, with
    ``(x0, y0) = origin`` and ``r = resolution``. A cell is occupied when the projection on the
    floor of a geom's bounding box touches it (conservative).

    Attributes:
        origin: World ``(x, y)`` of the corner of cell ``(0, 0)`` [m].
        resolution: Side of a cell [m].
        occupied: Boolean array, shape ``(nx, ny)``.
        owner: Which entity occupies each cell: 0 for none, ``k`` for ``entities[k - 1]``
            (the first one rasterised), shape ``(nx, ny)``.
        entities: Names of the scenario entities (or bodies) that occupy cells.
        z_band: The heights [m] taken into account.
    """

    origin: tuple[float, float]
    resolution: float
    occupied: np.ndarray
    owner: np.ndarray
    entities: tuple[str, ...]
    z_band: tuple[float, float] = BASE_Z_BAND

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self.occupied.shape[0]), int(self.occupied.shape[1]))

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(x_min, y_min, x_max, y_max)`` of the grid [m]."""
        x0, y0 = self.origin
        nx, ny = self.shape
        return (x0, y0, x0 + nx * self.resolution, y0 + ny * self.resolution)

    @classmethod
    def from_scene(
        cls,
        scene: Scene,
        data: mujoco.MjData,
        *,
        resolution: float = 0.05,
        exclude: Sequence[str] = (),
        inflate: float = 0.0,
        z_band: tuple[float, float] = BASE_Z_BAND,
        margin: float = GRID_MARGIN,
        grow: Mapping[str, float] | None = None,
    ) -> OccupancyGrid:
        """The grid of ``scene`` with everything where ``data`` puts it.

        Args:
            scene: The scene.
            data: Where the robots and objects stand (its kinematics are recomputed on a copy).
            resolution: Cell side [m].
            exclude: Scenario entities (end-effectors, objects) left out: the robot that will
                move, objects it carries, robots that will have left.
            inflate: Grow the occupied cells by this distance [m].
            z_band: Heights [m] a geom must reach into to count (the band the robot occupies).
            margin: Free floor [m] around the geometry on every side.
            grow: Per entity, a distance [m] its cells are grown by besides ``inflate``
                (other robots kept at a distance, the rest of the floor not).
        """
        if resolution <= 0:
            raise ValueError("resolution must be positive")
        model = scene.model
        probe = kinematics_copy(model, data)
        excluded = set(exclude)
        entity = [geom_entity(model, g) for g in range(model.ngeom)]
        skip = np.array([e in excluded for e in entity], dtype=bool)
        shapes = list(_floor_shapes(model, probe, skip, z_band, 0.25 * resolution))

        # extent: the geometry, every mobile robot and workspace, plus the margin
        pts = [np.vstack(_shape_extent(shape)) for _, shape in shapes]
        for info in scene.end_effectors.values():
            if info.model in names.BASE_MODELS:
                pts.append(probe.body(info.root_body).xpos[None, :2])
        pts += [probe.site_xpos[s][None, :2] for s in range(model.nsite)]
        allpts = np.vstack(pts) if pts else np.zeros((1, 2))
        lo = np.floor((allpts.min(axis=0) - margin) / resolution) * resolution
        hi = np.ceil((allpts.max(axis=0) + margin) / resolution) * resolution
        nx, ny = (round(float(v)) for v in (hi - lo) / resolution)
        occupied = np.zeros((nx, ny), dtype=bool)
        owner = np.zeros((nx, ny), dtype=np.int32)
        entities: list[str] = []
        half = 0.5 * resolution
        for g, shape in shapes:
            low, high = _shape_extent(shape)
            i0, j0 = np.floor((low - half - lo) / resolution).astype(int)
            i1, j1 = np.ceil((high + half - lo) / resolution).astype(int)
            i0, j0 = max(i0, 0), max(j0, 0)
            i1, j1 = min(i1, nx), min(j1, ny)
            if i0 >= i1 or j0 >= j1:
                continue
            xs = lo[0] + (np.arange(i0, i1) + 0.5) * resolution
            ys = lo[1] + (np.arange(j0, j1) + 0.5) * resolution
            gx, gy = np.meshgrid(xs, ys, indexing="ij")
            hit = _rasterise(shape, gx, gy, half)
            if not hit.any():
                continue
            name = entity[g]
            if name not in entities:
                entities.append(name)
            k = entities.index(name) + 1
            own = owner[i0:i1, j0:j1]
            own[hit & (own == 0)] = k
            occupied[i0:i1, j0:j1] |= hit
        for name, distance in (grow or {}).items():
            if name not in entities or distance <= 0:
                continue
            mine = owner == entities.index(name) + 1
            grown, _ = _dilate(mine, np.where(mine, owner, 0), distance / resolution)
            owner[grown & (owner == 0)] = entities.index(name) + 1
            occupied |= grown
        if inflate > 0:
            occupied, owner = _dilate(occupied, owner, inflate / resolution)
        return cls((float(lo[0]), float(lo[1])), float(resolution), occupied, owner,
                   tuple(entities), (float(z_band[0]), float(z_band[1])))  # fmt: skip

    def cells(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cell indices ``(i, j)`` of points ``xy`` (shape ``(m, 2)``) [m] and whether each
        lies inside the grid. A point on a cell boundary (to :data:`ON_BOUNDARY` of a cell)
        belongs to the upper cell, whatever the grid's origin: where other robots stand, which
        sets the grid's extent, does not change which cells a footprint covers."""
        ij = np.floor((xy - np.asarray(self.origin)) / self.resolution + ON_BOUNDARY).astype(int)
        i, j = ij[:, 0], ij[:, 1]
        nx, ny = self.shape
        inside = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
        return np.clip(i, 0, nx - 1), np.clip(j, 0, ny - 1), inside

    def free(self, xy: np.ndarray) -> bool:
        """Whether all points ``xy`` [m] lie in free cells inside the grid."""
        i, j, inside = self.cells(np.atleast_2d(xy))
        return bool(inside.all() and not self.occupied[i, j].any())

    def obstacles(self, xy: np.ndarray) -> list[str]:
        """The entities occupying the cells of points ``xy`` [m] (``"outside the grid"`` for
        points beyond it)."""
        i, j, inside = self.cells(np.atleast_2d(xy))
        found = sorted({self.entities[k - 1] for k in self.owner[i[inside], j[inside]] if k})
        if not inside.all():
            found.append("outside the grid")
        if not found and self.occupied[i[inside], j[inside]].any():
            found.append("occupied cells")
        return found


def _dilate(
    occupied: np.ndarray, owner: np.ndarray, radius: float
) -> tuple[np.ndarray, np.ndarray]:
    """Grow the occupied cells by a disk of ``radius`` cells (owners spread with them)."""
    r = math.ceil(radius)
    occ, own = occupied.copy(), owner.copy()
    nx, ny = occupied.shape
    for di in range(-r, r + 1):
        for dj in range(-r, r + 1):
            if (di == 0 and dj == 0) or di * di + dj * dj > radius * radius:
                continue
            src_i = slice(max(0, -di), min(nx, nx - di))
            dst_i = slice(max(0, di), min(nx, nx + di))
            src_j = slice(max(0, -dj), min(ny, ny - dj))
            dst_j = slice(max(0, dj), min(ny, ny + dj))
            moved = occupied[src_i, src_j]
            target_own = own[dst_i, dst_j]
            fresh = moved & (target_own == 0)
            target_own[fresh] = owner[src_i, src_j][fresh]
            occ[dst_i, dst_j] |= moved
    return occ, own
