"""Floor planning of mobile robots: :func:`plan_base` in SE(2) on an occupancy grid.

A robot's rectangular :class:`Footprint` is tested against the
:class:`~mhandling.sim.motion.grid.OccupancyGrid` of the band it occupies (the floor to its
height plus :data:`BASE_HEADROOM`); the straight motion first, else OMPL's RRT-Connect,
simplified and shortcut. The robots are holonomic. Units: metres, radians, seconds.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
import ompl.base as ob

from mhandling.sim.collision import subtree_mask
from mhandling.sim.motion.errors import MotionError
from mhandling.sim.motion.grid import OccupancyGrid, geom_corners
from mhandling.sim.motion.paths import JointPath
from mhandling.sim.motion.sampling import (
    RETRIES,
    bisection_order,
    ompl_quiet,
    seed_ompl,
    shortcut,
    solve_path,
)
from mhandling.sim.motion.validity import body_id, kinematics_copy
from mhandling.sim.scene import names
from mhandling.sim.scene.builder import Scene

#: clearance [m] above a mobile robot's own height in the band :func:`plan_base` uses
BASE_HEADROOM = 0.03


@dataclass(frozen=True, eq=False)
class Footprint:
    """A mobile robot's rectangle in the plane, in its base frame.

    Attributes:
        lo: ``(x, y)`` of the rectangle's lower corner [m].
        hi: ``(x, y)`` of its upper corner [m].
        points: Test points covering the rectangle (boundary included), spaced so that no cell
            of the grid fits between them, shape ``(m, 2)`` [m].
        height: Top of the robot's collision geometry above the floor [m].
    """

    lo: tuple[float, float]
    hi: tuple[float, float]
    points: np.ndarray
    height: float = 0.0

    @property
    def radius(self) -> float:
        """Largest distance of a point of the rectangle from the base origin [m]."""
        return float(np.max(np.linalg.norm(self.points, axis=1)))

    def corners(self, poses: np.ndarray, grow: float = 0.0) -> np.ndarray:
        """The rectangle's corners in the world, grown by ``grow`` [m] on every side, for
        each base pose ``(x, y, yaw)`` of ``poses`` (shape ``(n, 3)``): shape ``(n, 4, 2)``."""
        lo, hi = np.array(self.lo) - grow, np.array(self.hi) + grow
        local = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
        c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        x = poses[:, None, 0] + c[:, None] * local[None, :, 0] - s[:, None] * local[None, :, 1]
        y = poses[:, None, 1] + s[:, None] * local[None, :, 0] + c[:, None] * local[None, :, 1]
        return np.stack((x, y), axis=-1)

    def at(self, x: float, y: float, yaw: float) -> np.ndarray:
        """The test points in the world with the base at ``(x, y, yaw)`` [m, rad]."""
        c, s = math.cos(yaw), math.sin(yaw)
        p = self.points
        return np.column_stack((x + c * p[:, 0] - s * p[:, 1], y + s * p[:, 0] + c * p[:, 1]))


def base_footprint(scene: Scene, data: mujoco.MjData, ee: str, *, spacing: float) -> Footprint:
    """The rectangle that holds the collision geoms of mobile robot ``ee`` (their bounding
    boxes) in its base frame, with test points every ``spacing`` [m] at most, and the robot's
    height."""
    model = scene.model
    info = scene.end_effectors[ee]
    probe = kinematics_copy(model, data)
    root = body_id(model, info.root_body)
    own = subtree_mask(model, root)[model.geom_bodyid]
    collides = (model.geom_contype | model.geom_conaffinity) != 0
    geoms = [
        g
        for g in np.flatnonzero(own & collides)
        if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_PLANE
    ]
    if not geoms:
        raise MotionError(ee, "the robot has no collision geometry")
    world = np.vstack([geom_corners(model, probe, int(g)) for g in geoms])
    rot = probe.xmat[root].reshape(3, 3)
    local = (world - probe.xpos[root]) @ rot
    lo, hi = local[:, :2].min(axis=0), local[:, :2].max(axis=0)
    nx = max(1, math.ceil((hi[0] - lo[0]) / spacing))
    ny = max(1, math.ceil((hi[1] - lo[1]) / spacing))
    gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], nx + 1), np.linspace(lo[1], hi[1], ny + 1))
    points = np.column_stack((gx.ravel(), gy.ravel()))
    return Footprint(
        (float(lo[0]), float(lo[1])),
        (float(hi[0]), float(hi[1])),
        points,
        float(world[:, 2].max()),
    )


def rectangles_overlap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Whether the rectangles ``a[k]`` and ``b[k]`` (corners in order, shape ``(n, 4, 2)``
    each, as :meth:`Footprint.corners` gives them) overlap, per ``k``: shape ``(n,)``
    (separating axis test on the four edge directions)."""
    axes = np.concatenate(
        (a[:, 1:3] - a[:, 0:2], b[:, 1:3] - b[:, 0:2]), axis=1
    )  # (n, 4, 2): two edge directions of each
    pa = np.einsum("ncd,nkd->nkc", a, axes)
    pb = np.einsum("ncd,nkd->nkc", b, axes)
    apart = (pa.max(axis=2) < pb.min(axis=2)) | (pb.max(axis=2) < pa.min(axis=2))
    return np.asarray(~apart.any(axis=1))


def _wrap(angle: float) -> float:
    """``angle`` [rad] brought into ``[-pi, pi)``."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


class BaseValidity:
    """Collision check of a mobile robot's footprint on the occupancy grid of everything else:
    :meth:`pose_ok` for one pose, :meth:`segment_ok` for a straight motion (tested every half
    cell of travel), as :func:`plan_base` plans with. The arguments are those of
    :func:`plan_base`."""

    def __init__(
        self,
        scene: Scene,
        data: mujoco.MjData,
        ee: str,
        *,
        resolution: float = 0.05,
        exclude: Sequence[str] = (),
        inflate: float = 0.0,
        z_band: tuple[float, float] | None = None,
        grid: OccupancyGrid | None = None,
        grow: Mapping[str, float] | None = None,
    ) -> None:
        if grid is None:
            spacing = resolution / math.sqrt(2)
            height = base_footprint(scene, data, ee, spacing=spacing).height
            grid = OccupancyGrid.from_scene(
                scene,
                data,
                resolution=resolution,
                exclude=(ee, *exclude),
                inflate=inflate,
                z_band=z_band if z_band is not None else (0.0, height + BASE_HEADROOM),
                grow=grow,
            )
        self.grid = grid
        self.footprint = base_footprint(scene, data, ee, spacing=grid.resolution / math.sqrt(2))
        #: poses tested so far (one element, shared with the planner's count)
        self.calls = [0]
        self.step_xy = 0.5 * grid.resolution
        self.step_yaw = self.step_xy / max(self.footprint.radius, 1e-3)

    def pose_ok(self, x: float, y: float, yaw: float) -> bool:
        """Whether the footprint at ``(x [m], y [m], yaw [rad])`` is on free cells only."""
        self.calls[0] += 1
        return self.grid.free(self.footprint.at(x, y, yaw))

    def segment_ok(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Whether the straight motion from pose ``a`` to ``b`` (heading the short way) is
        free, tested every half cell of travel."""
        dyaw = _wrap(float(b[2] - a[2]))
        n = max(
            1,
            math.ceil(
                max(float(np.hypot(*(b[:2] - a[:2]))) / self.step_xy, abs(dyaw) / self.step_yaw)
            ),
        )
        for k in bisection_order(n):
            s = k / n
            if not self.pose_ok(
                a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]), a[2] + s * dyaw
            ):
                return False
        return True


def plan_base(
    scene: Scene,
    data: mujoco.MjData,
    ee: str,
    goal_xyyaw: Sequence[float] | np.ndarray,
    *,
    timeout: float = 1.0,
    seed: int = 0,
    resolution: float = 0.05,
    exclude: Sequence[str] = (),
    inflate: float = 0.0,
    z_band: tuple[float, float] | None = None,
    grid: OccupancyGrid | None = None,
    grow: Mapping[str, float] | None = None,
) -> JointPath:
    """A collision-free path of mobile robot ``ee`` to ``goal_xyyaw`` = (x [m], y [m], yaw
    [rad]) over its joints ``E/base_x``, ``E/base_y``, ``E/base_yaw``.

    The robot's footprint (:func:`base_footprint`) is tested against an
    :class:`OccupancyGrid` of everything else; the straight motion is tried first, then OMPL's
    RRT-Connect in :class:`ompl.base.SE2StateSpace` bounded by the grid, OMPL's simplifier and
    a greedy shortcutting pass, every segment re-checked at half a cell of travel. Headings
    turn the short way on each segment; the yaw values of the path are unwrapped from the
    start's, so the last one equals the goal's up to a multiple of 2π.

    Args:
        scene: The scene.
        data: Where everything stands; the robot's start is its joint values there.
        ee: A mobile robot of the scene.
        goal_xyyaw: Goal pose of the base (the joint values).
        timeout: Time given to the OMPL planner [s].
        seed: Seed of OMPL's random numbers.
        resolution: Cell side of the grid [m] (when ``grid`` is not given).
        exclude: More entities to leave out of the grid (objects the robot carries, robots
            that will have moved away).
        inflate: Safety distance added around the obstacles [m].
        z_band: Heights [m] of the geometry that counts; by default from the floor to the
            robot's height plus :data:`BASE_HEADROOM`, so that an arm holding its gripper
            above the tray is no obstacle. Give a taller band for a robot carrying a tall load
            (``(0.0, 1.0)`` covers a tray at 0.75 m with a 0.25 m object).
        grid: A grid made before (the robot itself must be left out of it; ``resolution``,
            ``exclude``, ``inflate``, ``z_band`` and ``grow`` are then not used).
        grow: Per entity, a safety distance [m] added around it alone (other mobile robots).

    Raises:
        MotionError: Not a mobile robot, start or goal overlapping obstacles (named) or
            outside the grid, or no path within ``timeout``.
    """
    started = time.perf_counter()
    if ee not in scene.end_effectors:
        raise MotionError(ee, "no such end-effector in the scene")
    model = scene.model
    joints = tuple(names.base_joints(ee))
    ids = [int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j)) for j in joints]
    if any(i < 0 for i in ids):
        raise MotionError(ee, f"not a mobile robot (no joints {', '.join(joints)})")
    adr = [int(model.jnt_qposadr[i]) for i in ids]
    check = BaseValidity(
        scene,
        data,
        ee,
        resolution=resolution,
        exclude=exclude,
        inflate=inflate,
        z_band=z_band,
        grid=grid,
        grow=grow,
    )
    grid, footprint, pose_ok, segment_ok = (
        check.grid,
        check.footprint,
        check.pose_ok,
        check.segment_ok,
    )
    start = np.array([data.qpos[a] for a in adr], dtype=float)
    goal = np.array(goal_xyyaw, dtype=float)
    if goal.shape != (3,):
        raise MotionError(ee, f"the goal must be (x, y, yaw), not shape {goal.shape}")
    calls = check.calls

    for what, q in (("start", start), ("goal", goal)):
        if not pose_ok(*q):
            raise MotionError(
                ee,
                f"the {what} pose ({q[0]:.2f} m, {q[1]:.2f} m, {math.degrees(q[2]):.0f}°) "
                "overlaps obstacles",
                grid.obstacles(footprint.at(*q)),
            )

    def finish(points: Sequence[np.ndarray], how: str) -> JointPath:
        w = np.array(points, dtype=float)
        w[0] = start
        for k in range(1, len(w)):  # unwrap: each segment turns the short way
            w[k, 2] = w[k - 1, 2] + _wrap(float(w[k, 2] - w[k - 1, 2]))
        turn = _wrap(float(goal[2] - start[2]))
        if abs(w[-1, 2] - (start[2] + turn)) > 1e-9:  # wound by a full turn or more
            # the heading turned the short way in proportion to the distance driven, if free
            # (a yaw actuator's range is finite, in dynamics)
            length = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(w[:, :2], axis=0).T))))
            frac = length / length[-1] if length[-1] > 0 else np.linspace(0.0, 1.0, len(w))
            even = w.copy()
            even[:, 2] = start[2] + frac * turn
            if all(segment_ok(even[k - 1], even[k]) for k in range(1, len(even))):
                w = even
        return JointPath(joints, w, how, time.perf_counter() - started, calls[0])

    if segment_ok(start, goal):
        return finish([start, goal], "direct")

    space = ob.SE2StateSpace()
    bounds = ob.RealVectorBounds(2)
    x_min, y_min, x_max, y_max = grid.bounds
    bounds.setLow(0, x_min)
    bounds.setHigh(0, x_max)
    bounds.setLow(1, y_min)
    bounds.setHigh(1, y_max)
    space.setBounds(bounds)
    fraction = check.step_xy / space.getMaximumExtent()

    def valid(state: ob.State) -> bool:
        return pose_ok(state.getX(), state.getY(), state.getYaw())

    for attempt in range(RETRIES + 1):
        with ompl_quiet():
            seed_ompl(seed + attempt)
            s, g = space.allocState(), space.allocState()
            s.setXY(float(start[0]), float(start[1]))
            s.setYaw(_wrap(float(start[2])))
            g.setXY(float(goal[0]), float(goal[1]))
            g.setYaw(_wrap(float(goal[2])))
            path = solve_path(
                space,
                valid,
                s,
                g,
                planner="rrtconnect",
                timeout=timeout,
                resolution=fraction / 4**attempt,
                simplify="full",
            )
        if path is None:
            raise MotionError(ee, f"no path found within {timeout:g} s ({calls[0]} checks)")
        points = []
        for k in range(path.getStateCount()):
            st = path.getState(k)
            points.append(np.array([st.getX(), st.getY(), st.getYaw()]))
        points[0], points[-1] = start, goal
        kept = shortcut(points, segment_ok)
        if kept is not None:
            return finish(kept, "rrtconnect")
    raise MotionError(
        ee, f"every path found crossed obstacles between OMPL's checks ({RETRIES + 1} attempts)"
    )
