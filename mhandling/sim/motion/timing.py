"""Time-optimal timing of a joint path through its waypoints, with toppra.

:func:`time_optimal` densifies a piecewise-linear path, fits a cubic spline through the dense
points (parameterised by arc length) and lets toppra find the fastest timing along it within
the joints' speed and acceleration limits (:func:`~mhandling.sim.motion.paths.default_limits`;
the planar pair of a mobile base is bounded by the norm of its velocity and acceleration, as
:func:`~mhandling.sim.motion.paths.time_parameterize` does). Unlike the trapezoids that stop at
every waypoint, the motion rounds the corners of the path slightly. So the result is sampled
and kept only when it stays within :data:`DEVIATION` of the checked path (and, when a
``valid`` test is given, the straight motions between consecutive samples pass it);
otherwise the trapezoids are returned. A :class:`SmoothTrajectory` has the interface of
:class:`~mhandling.sim.motion.paths.Trajectory` (``sample``, ``velocity``, ``sample_many``,
``duration``, ``joints``). Units: metres, radians, seconds.
"""

from __future__ import annotations

import itertools
import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from mhandling.sim.motion.paths import (
    JointPath,
    Trajectory,
    _planar_groups,
    default_limits,
    time_parameterize,
)

#: largest joint change [rad or m] between two consecutive points of the densified path
DENSE_STEP = 0.02
#: largest distance [rad or m, per joint] the timed motion may keep from the checked path
DEVIATION = 0.01
#: share of the deviation that the corner blends take (the spline through them adds a little)
BLEND_SHARE = 0.8
#: time step [s] at which the timed motion is sampled for the deviation and validity tests
CHECK_DT = 0.01
#: directions of the polygon that bounds a planar acceleration (a 16-gon: at most 2% over)
PLANAR_DIRECTIONS = 8
#: the limits may be exceeded by this fraction between toppra's grid points, before the
#: motion is slowed down uniformly to keep within them
LIMIT_SLACK = 0.01


@dataclass(frozen=True, eq=False)
class SmoothTrajectory(Trajectory):
    """Joint positions over time along a cubic Hermite spline through toppra's timing.

    ``times`` and ``positions`` (and the velocities given to the spline) are toppra's, every
    :data:`CHECK_DT` at most; the joints do not stop at the knots. ``profile`` is ``None``.

    Attributes:
        spline: ``scipy.interpolate.CubicHermiteSpline`` of time [s] to joint values.
    """

    spline: Any = None

    def sample(self, t: float) -> np.ndarray:
        """Joint values at time ``t`` [s] (held at the ends outside ``[0, duration]``)."""
        if t <= 0.0:
            return np.array(self.positions[0], dtype=float)
        if t >= self.duration:
            return np.array(self.positions[-1], dtype=float)
        return np.asarray(self.spline(float(t)), dtype=float)

    def velocity(self, t: float) -> np.ndarray:
        """Joint velocities at time ``t`` [rad/s or m/s] (zero outside ``[0, duration]``)."""
        if t <= 0.0 or t >= self.duration:
            return np.zeros(len(self.joints))
        return np.asarray(self.spline(float(t), 1), dtype=float)


def time_optimal(
    path: JointPath,
    vmax: np.ndarray | Sequence[float] | None = None,
    amax: np.ndarray | Sequence[float] | None = None,
    *,
    valid: Callable[[np.ndarray, np.ndarray], bool] | None = None,
    step: float = DENSE_STEP,
    deviation: float = DEVIATION,
) -> Trajectory:
    """The fastest timing of ``path`` that toppra finds within the limits, or the trapezoids
    of :func:`~mhandling.sim.motion.paths.time_parameterize` when it fails, leaves the path
    by more than ``deviation`` or meets an invalid sample.

    Args:
        path: The checked, piecewise-linear path.
        vmax: Speed limits [rad/s or m/s] per joint; :func:`default_limits` when ``None``.
        amax: Acceleration limits [rad/s² or m/s²] per joint, likewise.
        valid: Tests the straight motion between two configurations (rows of joint values,
            in the order of ``path.joints``); the motion between every two consecutive samples
            taken every :data:`CHECK_DT` must pass, else the trapezoids are used.
        step: Densification step [rad or m] of the path before the spline is fitted.
        deviation: Largest joint distance [rad or m] from the path that a sample may have.
    """
    n = len(path.joints)
    dv, da = default_limits(path.joints)
    v = dv if vmax is None else np.broadcast_to(np.asarray(vmax, dtype=float), (n,)).copy()
    a = da if amax is None else np.broadcast_to(np.asarray(amax, dtype=float), (n,)).copy()
    fallback = time_parameterize(path, v, a)
    points = _distinct(path.waypoints)
    if len(points) < 2:
        return fallback
    if len(points) == 2:  # a straight segment: the trapezoid is time-optimal already
        return fallback
    smooth = _toppra(path.joints, points, v, a, step, deviation)
    if smooth is None or smooth.duration >= fallback.duration:
        return fallback
    ts = np.arange(0.0, smooth.duration, CHECK_DT)
    samples = np.vstack([smooth.spline(ts), smooth.positions[-1:]])
    if _distance_to_polyline(samples, points) > deviation:
        return fallback
    if valid is not None and not all(valid(a, b) for a, b in itertools.pairwise(samples)):
        return fallback
    return smooth


def _distinct(w: np.ndarray) -> np.ndarray:
    """The waypoints without repeated ones."""
    keep = [w[0]]
    for q in w[1:]:
        if float(np.max(np.abs(q - keep[-1]))) > 1e-9:
            keep.append(q)
    return np.array(keep)


def _units(joints: Sequence[str]) -> list[list[int]]:
    """Joint index groups limited together: the planar base pairs, and every other joint."""
    grouped = _planar_groups(joints)
    inside = {i for g in grouped for i in g}
    return [[i] for i in range(len(joints)) if i not in inside] + grouped


def blended(points: np.ndarray, deviation: float, step: float) -> np.ndarray:
    """Dense points along the polyline through ``points`` whose corners are rounded by
    quadratic Bézier blends that keep within ``deviation`` [rad or m, per joint] of the
    corner: a blend starts and ends ``r`` before and after the corner along the two segments,
    with ``r = 4 deviation / max|u2 - u1|`` (``u`` the unit directions; the blend's midpoint
    lies ``r (u2 - u1) / 4`` from the corner), at most half of either segment. Straight parts
    are sampled every ``step`` at most, blends every quarter of ``r`` at most."""
    k = len(points)
    seg = np.diff(points, axis=0)
    lengths = np.linalg.norm(seg, axis=1)
    units = seg / lengths[:, None]
    radius = np.zeros(k)
    for i in range(1, k - 1):
        turn = float(np.max(np.abs(units[i] - units[i - 1])))
        cap = 4.0 * deviation / turn if turn > 1e-12 else math.inf
        radius[i] = min(cap, 0.5 * float(lengths[i - 1]), 0.5 * float(lengths[i]))
    rows = [points[:1]]
    for i in range(k - 1):  # the straight part of segment i, then the blend at its end
        a = points[i] + radius[i] * units[i]
        b = points[i + 1] - radius[i + 1] * units[i]
        n = max(1, math.ceil(float(np.max(np.abs(b - a))) / step))
        s = np.arange(1, n + 1)[:, None] / n
        line = a + s * (b - a)
        rows.append(line if radius[i] == 0 or i == 0 else np.vstack([a[None, :], line]))
        if i + 1 < k - 1 and radius[i + 1] > 0:
            r = float(radius[i + 1])
            p0, p1, p2 = b, points[i + 1], points[i + 1] + r * units[i + 1]
            m = max(4, math.ceil(8.0 * r / max(r / 4.0, 1e-9) / 8.0) * 8)
            u = np.arange(1, m)[:, None] / m
            rows.append((1 - u) ** 2 * p0 + 2 * (1 - u) * u * p1 + u**2 * p2)
    out = np.vstack(rows)
    out[-1] = points[-1]
    keep = np.concatenate([[True], np.max(np.abs(np.diff(out, axis=0)), axis=1) > 1e-12])
    return out[keep]


def _toppra(
    joints: tuple[str, ...],
    points: np.ndarray,
    v: np.ndarray,
    a: np.ndarray,
    step: float,
    deviation: float,
) -> SmoothTrajectory | None:
    """toppra's timing of the spline through the blended ``points``, None when it fails."""
    import toppra
    import toppra.algorithm
    from scipy.interpolate import CubicHermiteSpline

    dense = blended(points, BLEND_SHARE * deviation, step)
    ss = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
    units = _units(joints)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            spline_path = toppra.SplineInterpolator(ss, dense)
            grid = np.union1d(
                ss, np.concatenate([ss[:-1] + f * np.diff(ss) for f in (0.25, 0.5, 0.75)])
            )
            instance = toppra.algorithm.TOPPRA(
                [_Limits(units, v, a)],
                spline_path,
                gridpoints=grid,
                parametrizer="ParametrizeConstAccel",
            )
            result = instance.compute_trajectory(0.0, 0.0)
            if result is None or not math.isfinite(result.duration) or result.duration <= 0:
                return None
            duration = float(result.duration)
            fine = np.linspace(0.0, duration, max(200, math.ceil(duration / 0.002)))
            scale = _overshoot(result(fine, 1), result(fine, 2), units, v, a)
            ts = np.linspace(0.0, duration, max(20, math.ceil(duration / CHECK_DT) + 1))
            qs = np.asarray(result(ts), dtype=float)
            dqs = np.asarray(result(ts, 1), dtype=float)
    except Exception:  # toppra's solvers raise assorted errors on degenerate paths
        return None
    qs[0], qs[-1] = points[0], points[-1]
    dqs[0], dqs[-1] = 0.0, 0.0
    if scale > 1.0 + LIMIT_SLACK:  # slow down uniformly: speeds / scale, accelerations / scale²
        ts, dqs, duration = ts * scale, dqs / scale, duration * scale
    ts[-1] = duration
    spline = CubicHermiteSpline(ts, qs, dqs, axis=0)
    return SmoothTrajectory(joints, ts, qs, duration, None, spline)


def _overshoot(
    dq: np.ndarray, ddq: np.ndarray, units: list[list[int]], v: np.ndarray, a: np.ndarray
) -> float:
    """By how much time must be stretched so that velocities ``dq`` and accelerations ``ddq``
    (rows: samples) keep within the limits of the joint groups ``units``."""
    worst = 1.0
    for unit in units:
        speed = float(np.max(np.linalg.norm(dq[:, unit], axis=1))) / float(v[unit[0]])
        accel = float(np.max(np.linalg.norm(ddq[:, unit], axis=1))) / float(a[unit[0]])
        worst = max(worst, speed, math.sqrt(accel))
    return worst


def _distance_to_polyline(samples: np.ndarray, points: np.ndarray) -> float:
    """Largest over ``samples`` of the per-joint (max-norm) distance to the nearest point of
    the polyline through ``points``, approximated by the Euclidean projection."""
    a, b = points[:-1], points[1:]
    d = b - a
    dd = np.maximum(np.einsum("ij,ij->i", d, d), 1e-18)
    worst = 0.0
    for q in samples:
        s = np.clip(np.einsum("ij,ij->i", q - a, d) / dd, 0.0, 1.0)
        near = a + s[:, None] * d
        worst = max(worst, float(np.min(np.max(np.abs(q - near), axis=1))))
    return worst


class _Limits:
    """toppra's second-order constraint for the speed and acceleration limits of joint
    groups: a group's velocity norm bounds the squared path speed at every grid point
    (``xbound``); its acceleration must lie in a polygon around its limit (a single joint: the
    interval)."""

    def __new__(cls, units: list[list[int]], v: np.ndarray, a: np.ndarray) -> Any:
        from toppra.constraint import DiscretizationType, LinearConstraint

        class Limits(LinearConstraint):
            def __init__(self) -> None:
                super().__init__()
                self.set_discretization_type(DiscretizationType.Collocation)
                self.identical = True
                rows, bounds = [], []
                n = len(v)
                for unit in units:
                    if len(unit) == 1:
                        for sign in (1.0, -1.0):
                            r = np.zeros(n)
                            r[unit[0]] = sign
                            rows.append(r)
                            bounds.append(float(a[unit[0]]))
                        continue
                    for k in range(2 * PLANAR_DIRECTIONS):
                        ang = math.pi * k / PLANAR_DIRECTIONS
                        r = np.zeros(n)
                        r[unit[0]], r[unit[1]] = math.cos(ang), math.sin(ang)
                        rows.append(r)
                        bounds.append(float(a[unit[0]]))
                self.F = np.array(rows)
                self.g = np.array(bounds)
                self.dof = n

            def compute_constraint_params(
                self, path: Any, gridpoints: np.ndarray, *args: Any, **kwargs: Any
            ) -> tuple[Any, ...]:
                ps = np.asarray(path(gridpoints, 1)).reshape(-1, self.dof)
                pss = np.asarray(path(gridpoints, 2)).reshape(-1, self.dof)
                xmax = np.full(len(gridpoints), np.inf)
                for unit in units:
                    norm2 = np.sum(ps[:, unit] ** 2, axis=1)
                    with np.errstate(divide="ignore"):
                        xmax = np.minimum(
                            xmax, np.where(norm2 > 1e-18, v[unit[0]] ** 2 / norm2, np.inf)
                        )
                xmax = np.minimum(xmax, 1e8)
                xbound = np.column_stack([np.zeros(len(gridpoints)), xmax])
                return ps, pss, np.zeros_like(ps), self.F, self.g, None, xbound

        return Limits()
