"""Time-optimal timing through waypoints (mhandling.sim.motion.timing, toppra)."""

from __future__ import annotations

import itertools

import numpy as np

from mhandling.sim.motion.paths import JointPath, Trajectory, default_limits, time_parameterize
from mhandling.sim.motion.timing import DEVIATION, SmoothTrajectory, blended, time_optimal

BASE = ("M1/base_x", "M1/base_y", "M1/base_yaw")
ARM = tuple(f"KL/joint{i}" for i in range(1, 8))


def _distance(q: np.ndarray, points: np.ndarray) -> float:
    """Per-joint (max-norm) distance of ``q`` to the polyline through ``points``."""
    best = np.inf
    for a, b in itertools.pairwise(points):
        d = b - a
        s = float(np.clip(np.dot(q - a, d) / np.dot(d, d), 0.0, 1.0))
        best = min(best, float(np.max(np.abs(q - (a + s * d)))))
    return best


def _check_limits(traj: SmoothTrajectory, path: JointPath) -> None:
    v, a = default_limits(path.joints)
    dt = 0.002
    ts = np.arange(0.0, traj.duration + dt, dt)
    vel = np.array([traj.velocity(t) for t in ts])
    planar = np.linalg.norm(vel[:, :2], axis=1) if path.joints == BASE else None
    assert np.all(np.abs(vel) <= v * 1.02 + 1e-9)
    if planar is not None:
        assert planar.max() <= v[0] * 1.02
    acc = np.diff(vel, axis=0) / dt
    assert np.all(np.abs(acc) <= a * 1.05 + 1e-6)
    for t in ts:
        assert _distance(traj.sample(t), path.waypoints) <= DEVIATION + 1e-6


def test_a_base_path_with_corners_is_faster_and_stays_on_the_path() -> None:
    path = JointPath(BASE, np.array([[0, 0, 0], [1.0, 0, 0], [2.0, 0.1, 0.0], [2.5, 1.0, 0.5]]))
    smooth = time_optimal(path)
    trapezoids = time_parameterize(path)
    assert isinstance(smooth, SmoothTrajectory)
    assert smooth.duration < 0.95 * trapezoids.duration
    np.testing.assert_allclose(smooth.sample(0.0), path.start)
    np.testing.assert_array_equal(smooth.sample(smooth.duration), path.goal)
    np.testing.assert_array_equal(smooth.velocity(smooth.duration), np.zeros(3))
    _check_limits(smooth, path)


def test_a_straight_segment_keeps_its_trapezoid() -> None:
    path = JointPath(ARM, np.array([np.zeros(7), np.full(7, 0.5)]))
    traj = time_optimal(path)
    assert isinstance(traj, Trajectory)
    assert traj.duration == time_parameterize(path).duration


def test_an_invalid_timed_motion_falls_back_to_the_trapezoids() -> None:
    path = JointPath(BASE, np.array([[0, 0, 0], [1.0, 0, 0], [2.0, 0.5, 0.0]]))
    calls = []

    def never(a: np.ndarray, b: np.ndarray) -> bool:
        calls.append(1)
        return False

    traj = time_optimal(path, valid=never)
    assert isinstance(traj, Trajectory) and calls
    assert traj.duration == time_parameterize(path).duration


def test_blends_keep_within_the_deviation() -> None:
    rng = np.random.default_rng(3)
    points = rng.uniform(-1.5, 1.5, (5, 7))
    dense = blended(points, 0.01, 0.02)
    np.testing.assert_array_equal(dense[0], points[0])
    np.testing.assert_array_equal(dense[-1], points[-1])
    assert max(_distance(q, points) for q in dense) <= 0.01 + 1e-9
