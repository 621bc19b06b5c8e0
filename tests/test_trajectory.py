"""x_d(t) on SE(3): waypoints reached at rest, derivatives consistent."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from coord_common.se3 import rpy_to_matrix
from coord_common.trajectory import SE3Trajectory, min_jerk, pose_error


def make():
    return SE3Trajectory(
        [0.0, 1.0, 2.5],
        [np.zeros(3), np.array([0.1, 0.2, 0.3]), np.array([0.0, 0.4, 0.3])],
        [np.eye(3), rpy_to_matrix([0.2, -0.1, 0.5]), rpy_to_matrix([0.0, 0.0, -0.5])],
    )


def test_min_jerk_boundary_conditions():
    assert min_jerk(0.0) == (0.0, 0.0, 0.0)
    s, ds, dds = min_jerk(1.0)
    assert (s, ds, dds) == (1.0, 0.0, 0.0)
    assert min_jerk(0.5)[0] == 0.5


def test_waypoints_are_reached_at_rest():
    tr = make()
    for t, p, R in zip(tr.times, tr.positions, tr.rotations):
        d = tr.sample(float(t))
        np.testing.assert_allclose(d.position, p, atol=1e-12)
        np.testing.assert_allclose(d.rotation, R, atol=1e-12)
        for v in (d.velocity, d.angular_velocity, d.acceleration, d.angular_acceleration):
            np.testing.assert_allclose(v, 0.0, atol=1e-12)
    d = tr.sample(10.0)  # holds the last pose
    np.testing.assert_allclose(d.position, tr.positions[-1])


def test_derivatives_match_finite_differences():
    tr = make()
    h = 1e-6
    for t in np.linspace(0.05, 2.45, 17):
        a, b, c = tr.sample(t - h), tr.sample(t), tr.sample(t + h)
        np.testing.assert_allclose((c.position - a.position) / (2 * h), b.velocity, atol=1e-6)
        np.testing.assert_allclose(pin.log3(c.rotation @ a.rotation.T) / (2 * h), b.angular_velocity, atol=1e-6)
        np.testing.assert_allclose((c.velocity - a.velocity) / (2 * h), b.acceleration, atol=1e-5)
        np.testing.assert_allclose(
            (c.angular_velocity - a.angular_velocity) / (2 * h), b.angular_acceleration, atol=1e-5
        )


def test_pose_error_is_zero_on_the_trajectory_and_signed():
    tr = make()
    d = tr.sample(1.3)
    e, ed = pose_error(d.position, d.rotation, d.velocity, d.angular_velocity, d)
    np.testing.assert_allclose(e, 0.0, atol=1e-12)
    np.testing.assert_allclose(ed, 0.0, atol=1e-12)
    e, _ = pose_error(
        d.position + [0.01, 0, 0], pin.exp3(np.array([0, 0, 0.02])) @ d.rotation, d.velocity, d.angular_velocity, d
    )
    np.testing.assert_allclose(e, [0.01, 0, 0, 0, 0, 0.02], atol=1e-12)  # e = x - x_d
