"""Geometric paths, trajectories and their time parameterisation.

:class:`JointPath` (straight segments between waypoints in joint space), :class:`Trajectory`
(joint values over time, stopping at every knot), the speed and acceleration limits of arms and
mobile bases, and :func:`time_parameterize`: one shared trapezoidal (or triangular) profile per
segment within per-joint limits. Units: metres, radians, seconds.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from mhandling.sim.scene import names

#: commonly cited maximum joint speeds of the KUKA LWR 4+, joints 1 to 7 [deg/s]
LWR4_MAX_SPEED_DEG: tuple[float, ...] = (110.0, 110.0, 128.0, 128.0, 204.0, 184.0, 184.0)


#: fraction of the maximum joint speeds used for planned motions
ARM_SPEED_FRACTION = 0.7


#: joint speed limits of planned arm motions [rad/s]
ARM_VMAX: tuple[float, ...] = tuple(
    ARM_SPEED_FRACTION * math.radians(v) for v in LWR4_MAX_SPEED_DEG
)


#: seconds an arm joint takes to reach its speed limit from rest [s]
ARM_RAMP_TIME = 0.5


#: joint acceleration limits of planned arm motions [rad/s²]
ARM_AMAX: tuple[float, ...] = tuple(v / ARM_RAMP_TIME for v in ARM_VMAX)


#: mobile base limits for (x [m/s], y [m/s], yaw [rad/s]); x and y together bound the speed
#: in the plane (see :func:`time_parameterize`)
BASE_VMAX: tuple[float, float, float] = (0.5, 0.5, 1.0)


#: mobile base acceleration limits (x, y [m/s²], yaw [rad/s²])
BASE_AMAX: tuple[float, float, float] = (0.5, 0.5, 1.0)


@dataclass(frozen=True, eq=False)
class JointPath:
    """A geometric path: straight segments in joint space between waypoints.

    Attributes:
        joints: Names of the joints, in the order of the columns of ``waypoints``.
        waypoints: Shape ``(k, len(joints))`` (``k >= 2`` from the planners); joint values
            [rad or m]; the first row is the start, the last the goal.
        planner: What produced it (``"direct"`` when the straight segment was free,
            ``"rrtconnect"``, ``"rrtstar"``).
        planning_time: Wall-clock time of the whole planning call [s].
        validity_checks: Collision checks made while planning.
    """

    joints: tuple[str, ...]
    waypoints: np.ndarray
    planner: str = ""
    planning_time: float = 0.0
    validity_checks: int = 0

    def __post_init__(self) -> None:
        w = np.array(self.waypoints, dtype=float)
        if w.ndim != 2 or w.shape[1] != len(self.joints) or w.shape[0] < 1:
            raise ValueError(
                f"waypoints must have shape (k, {len(self.joints)}), not {np.shape(self.waypoints)}"
            )
        w.setflags(write=False)
        object.__setattr__(self, "waypoints", w)
        object.__setattr__(self, "joints", tuple(self.joints))

    @property
    def start(self) -> np.ndarray:
        return self.waypoints[0]

    @property
    def goal(self) -> np.ndarray:
        return self.waypoints[-1]

    @property
    def length(self) -> float:
        """Sum of the Euclidean lengths of the segments in joint space [rad or m]."""
        return float(np.linalg.norm(np.diff(self.waypoints, axis=0), axis=1).sum())

    def dense(self, step: float) -> np.ndarray:
        """Configurations along the path, no joint changing by more than ``step`` between two
        consecutive ones (waypoints included), shape ``(m, len(joints))``."""
        rows = [self.waypoints[:1]]
        for a, b in itertools.pairwise(self.waypoints):
            n = max(1, math.ceil(float(np.max(np.abs(b - a))) / step))
            s = np.arange(1, n + 1)[:, None] / n
            rows.append(a + s * (b - a))
        return np.vstack(rows)


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Joint positions over time, stopping at every knot.

    Between two knots the joints follow the straight segment with one shared profile: a
    trapezoidal (or triangular) speed profile when ``profile`` is given, else a constant
    speed.

    Attributes:
        joints: Joint names, as the columns of ``positions``.
        times: Knot times [s], shape ``(k,)``, starting at 0, non-decreasing.
        positions: Joint values at the knots [rad or m], shape ``(k, len(joints))``.
        duration: ``times[-1]`` [s].
        profile: Per segment ``(t_ramp [s], accel)``: the time to reach the cruise speed, and
            the acceleration of the path parameter ``s`` (0 to 1 along the segment) [1/s²];
            shape ``(k - 1, 2)``.
    """

    joints: tuple[str, ...]
    times: np.ndarray
    positions: np.ndarray
    duration: float
    profile: np.ndarray | None = field(default=None)

    def _segment(self, t: float) -> tuple[int, float, float]:
        """Segment index, time into it and its duration at time ``t`` (clamped)."""
        times = self.times
        if len(times) < 2:
            return 0, 0.0, 0.0
        t = min(max(float(t), 0.0), self.duration)
        k = int(np.searchsorted(times, t, side="right")) - 1
        k = min(max(k, 0), len(times) - 2)
        return k, t - float(times[k]), float(times[k + 1] - times[k])

    def _s(self, k: int, tau: float, length: float) -> tuple[float, float]:
        """Path parameter and its rate [1/s] on segment ``k`` at time ``tau`` into it."""
        if length <= 0.0:
            return 1.0, 0.0
        if self.profile is None:
            return tau / length, 1.0 / length
        ramp, acc = (float(x) for x in self.profile[k])
        if tau < ramp:
            return 0.5 * acc * tau * tau, acc * tau
        if tau <= length - ramp:
            return 0.5 * acc * ramp * ramp + acc * ramp * (tau - ramp), acc * ramp
        rest = max(length - tau, 0.0)
        return 1.0 - 0.5 * acc * rest * rest, acc * rest

    def sample(self, t: float) -> np.ndarray:
        """Joint values at time ``t`` [s] (held at the ends outside ``[0, duration]``)."""
        if len(self.times) < 2:
            return np.array(self.positions[0], dtype=float)
        k, tau, length = self._segment(t)
        s, _ = self._s(k, tau, length)
        a, b = self.positions[k], self.positions[k + 1]
        return np.asarray(a + s * (b - a), dtype=float)

    def velocity(self, t: float) -> np.ndarray:
        """Joint velocities at time ``t`` [rad/s or m/s] (zero outside ``[0, duration]``)."""
        if len(self.times) < 2 or t <= 0.0 or t >= self.duration:
            return np.zeros(len(self.joints))
        k, tau, length = self._segment(t)
        _, rate = self._s(k, tau, length)
        return np.asarray(rate * (self.positions[k + 1] - self.positions[k]), dtype=float)

    def sample_many(self, ts: Sequence[float] | np.ndarray) -> np.ndarray:
        """:meth:`sample` at each time of ``ts``, shape ``(len(ts), len(joints))``."""
        return np.array([self.sample(float(t)) for t in ts])


def default_limits(joints: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """Speed and acceleration limits of joints by their names: arm joints ``*/jointN`` get
    :data:`ARM_VMAX` / :data:`ARM_AMAX`, mobile base joints :data:`BASE_VMAX` /
    :data:`BASE_AMAX`; other joints (a conveyor's pallet, fingers) 0.5 m/s and 0.5 m/s²."""
    v, a = [], []
    base = {"base_x": 0, "base_y": 1, "base_yaw": 2}
    for name in joints:
        last = name.rsplit(names.SEP, 1)[-1]
        if last in base:
            v.append(BASE_VMAX[base[last]])
            a.append(BASE_AMAX[base[last]])
        elif last.startswith("joint") and last[5:].isdigit() and 1 <= int(last[5:]) <= 7:
            v.append(ARM_VMAX[int(last[5:]) - 1])
            a.append(ARM_AMAX[int(last[5:]) - 1])
        else:
            v.append(0.5)
            a.append(0.5)
    return np.array(v), np.array(a)


def _planar_groups(joints: Sequence[str]) -> list[list[int]]:
    """Index pairs of ``E/base_x`` and ``E/base_y`` of the same robot."""
    index = {j: i for i, j in enumerate(joints)}
    groups = []
    for j, i in index.items():
        if j.endswith(f"{names.SEP}base_x") or j == "base_x":
            other = j[: -len("base_x")] + "base_y"
            if other in index:
                groups.append([i, index[other]])
    return groups


def time_parameterize(
    path: JointPath,
    vmax: np.ndarray | Sequence[float] | float | None = None,
    amax: np.ndarray | Sequence[float] | float | None = None,
    *,
    groups: Sequence[Sequence[int]] | None = None,
) -> Trajectory:
    """Time the path: on each segment all joints follow one trapezoidal speed profile (a
    triangular one when the segment is too short to reach the cruise speed), stopping at every
    waypoint.

    The profile's cruise speed and acceleration along the segment are the largest that keep
    every joint within its limits, so the joint with the least margin (the slowest) sets the
    segment's duration. Joints in one group (by default the ``base_x``, ``base_y`` pair of a
    mobile robot) are limited together: the Euclidean norm of their velocity and of their
    acceleration stays within the first member's limits, which bounds a robot's speed in the
    plane rather than along each axis.

    Args:
        path: The path.
        vmax: Speed limits [rad/s or m/s], one per joint or one for all;
            :func:`default_limits` when ``None``.
        amax: Acceleration limits [rad/s² or m/s²], likewise.
        groups: Joint index groups limited together; ``None`` for the planar base pairs.

    Returns:
        The trajectory, with a knot at every waypoint.
    """
    n = len(path.joints)
    dv, da = default_limits(path.joints)
    v = dv if vmax is None else np.broadcast_to(np.asarray(vmax, dtype=float), (n,)).copy()
    a = da if amax is None else np.broadcast_to(np.asarray(amax, dtype=float), (n,)).copy()
    if np.any(v <= 0) or np.any(a <= 0):
        raise ValueError("speed and acceleration limits must be positive")
    grouped = [list(g) for g in (_planar_groups(path.joints) if groups is None else groups)]
    in_group = {i for g in grouped for i in g}
    units = [[i] for i in range(n) if i not in in_group] + grouped

    w = path.waypoints
    times = [0.0]
    profile = []
    for q0, q1 in itertools.pairwise(w):
        d = q1 - q0
        speed = math.inf  # of the path parameter s [1/s]
        accel = math.inf  # [1/s²]
        for unit in units:
            dist = float(np.linalg.norm(d[unit]))
            if dist > 1e-12:
                speed = min(speed, float(v[unit[0]]) / dist)
                accel = min(accel, float(a[unit[0]]) / dist)
        if math.isinf(speed):  # a repeated waypoint
            times.append(times[-1])
            profile.append((0.0, 0.0))
            continue
        if speed * speed / accel >= 1.0:  # triangular: never reaches the cruise speed
            ramp = math.sqrt(1.0 / accel)
            duration = 2.0 * ramp
        else:
            ramp = speed / accel
            duration = 1.0 / speed + ramp
        times.append(times[-1] + duration)
        profile.append((ramp, accel))
    t = np.array(times)
    prof = np.array(profile, dtype=float).reshape(-1, 2)
    return Trajectory(path.joints, t, np.array(w), float(t[-1]), prof)
