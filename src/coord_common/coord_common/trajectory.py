"""Desired object trajectory x_d(t) on SE(3) through waypoints.

Between waypoints i and i+1 the pose moves along the group's straight line,
p(s) = p_i + s (p_{i+1} - p_i) and R(s) = R_i exp(s w) with
w = log(R_i^T R_{i+1}), under a quintic (minimum-jerk) time scaling s(t) that
starts and ends each segment at rest. With a constant body axis w, the world
angular velocity and acceleration are exact: omega = sd R_i w, omegad = sdd R_i w.
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass

import numpy as np

from coord_common.se3 import rotation_exp, rotation_log, rpy_to_matrix


def min_jerk(tau: float) -> tuple[float, float, float]:
    """s, ds/dtau, d2s/dtau2 of the quintic 10 t^3 - 15 t^4 + 6 t^5 on [0, 1]."""
    t = min(max(tau, 0.0), 1.0)
    t2, t3 = t * t, t * t * t
    return (
        10 * t3 - 15 * t2 * t2 + 6 * t3 * t2,
        30 * t2 - 60 * t3 + 30 * t2 * t2,
        60 * t - 180 * t2 + 120 * t3,
    )


@dataclass
class PoseSample:
    """Desired root pose and its world-axes derivatives at one instant."""

    position: np.ndarray
    rotation: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    acceleration: np.ndarray
    angular_acceleration: np.ndarray


class SE3Trajectory:
    """Rest-to-rest segments through timed waypoints; holds the last pose after."""

    def __init__(self, times: list[float], positions: list[np.ndarray], rotations: list[np.ndarray]):
        if not (len(times) == len(positions) == len(rotations)) or not times:
            raise ValueError("times, positions and rotations must be non-empty and of equal length")
        if any(b <= a for a, b in zip(times, times[1:])):
            raise ValueError("waypoint times must increase")
        self.times = np.asarray(times, dtype=float)
        self._times = self.times.tolist()  # for bisect: np.searchsorted's index without its ~3 us
        self.positions = [np.asarray(p, dtype=float) for p in positions]
        self.rotations = [np.asarray(R, dtype=float) for R in rotations]
        self.axes = [rotation_log(a.T @ b) for a, b in zip(self.rotations, self.rotations[1:])]

    @classmethod
    def from_waypoints(cls, waypoints) -> SE3Trajectory:
        return cls(
            [w.time for w in waypoints], [w.position for w in waypoints], [rpy_to_matrix(w.rpy) for w in waypoints]
        )

    def moved(self, offset: np.ndarray) -> SE3Trajectory:
        """The same trajectory moved in the world: positions + offset[:3], rotations
        pre-multiplied by exp(offset[3:])."""
        dR = rotation_exp(offset[3:])
        return SE3Trajectory(
            list(self.times), [p + offset[:3] for p in self.positions], [dR @ R for R in self.rotations]
        )

    @property
    def end_time(self) -> float:
        return float(self.times[-1])

    def sample(self, t: float) -> PoseSample:
        z = np.zeros(3)
        times = self._times  # Python floats: the same numbers as the array's, without numpy scalar arithmetic
        if len(times) == 1 or t >= times[-1]:
            return PoseSample(self.positions[-1], self.rotations[-1], z, z, z, z)
        if t <= times[0]:
            return PoseSample(self.positions[0], self.rotations[0], z, z, z, z)
        i = bisect_right(times, t) - 1
        T = times[i + 1] - times[i]
        s, ds, dds = min_jerk((t - times[i]) / T)
        sd, sdd = ds / T, dds / (T * T)
        dp = self.positions[i + 1] - self.positions[i]
        w_world = self.rotations[i] @ self.axes[i]
        return PoseSample(
            position=self.positions[i] + s * dp,
            rotation=self.rotations[i] @ rotation_exp(s * self.axes[i]),
            velocity=sd * dp,
            angular_velocity=sd * w_world,
            acceleration=sdd * dp,
            angular_acceleration=sdd * w_world,
        )


def pose_error(
    position: np.ndarray, rotation: np.ndarray, velocity: np.ndarray, angular_velocity: np.ndarray, desired: PoseSample
) -> tuple[np.ndarray, np.ndarray]:
    """e = x - x_d and its rate, world axes: [p - p_d; log(R R_d^T)] and [v - v_d; w - w_d]."""
    e = np.concatenate([position - desired.position, rotation_log(rotation @ desired.rotation.T)])
    ed = np.concatenate([velocity - desired.velocity, angular_velocity - desired.angular_velocity])
    return e, ed


@dataclass
class JointSample:
    """Desired object joint coordinates and their rates at one instant."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


class JointTrajectory:
    """The object joints' coordinates x_d(t) beyond the root: each joint moves between
    waypoints on the same rest-to-rest minimum-jerk segments as the root pose (plain
    differences, no group)."""

    def __init__(self, times: list[float], values: np.ndarray):
        values = np.asarray(values, dtype=float)
        if values.ndim != 2 or values.shape[0] != len(times) or not len(times):
            raise ValueError("values must be one row of joint coordinates per waypoint time")
        if any(b <= a for a, b in zip(times, times[1:])):
            raise ValueError("waypoint times must increase")
        self.times = np.asarray(times, dtype=float)
        self.values = values
        self.n = values.shape[1]

    @classmethod
    def from_waypoints(cls, waypoints) -> JointTrajectory:
        return cls([w.time for w in waypoints], np.array([list(w.joints.values()) for w in waypoints], dtype=float))

    def sample(self, t: float) -> JointSample:
        z = np.zeros(self.n)
        if len(self.times) == 1 or t >= self.times[-1]:
            return JointSample(self.values[-1].copy(), z, z.copy())
        if t <= self.times[0]:
            return JointSample(self.values[0].copy(), z, z.copy())
        i = int(np.searchsorted(self.times, t, side="right") - 1)
        T = self.times[i + 1] - self.times[i]
        s, ds, dds = min_jerk((t - self.times[i]) / T)
        dq = self.values[i + 1] - self.values[i]
        return JointSample(self.values[i] + s * dq, ds / T * dq, dds / (T * T) * dq)


def joint_trajectory_of(waypoints) -> JointTrajectory | None:
    """The joints' part of a scenario's path, or None for a rigid object."""
    if not waypoints[0].joints:
        return None
    return JointTrajectory.from_waypoints(waypoints)
