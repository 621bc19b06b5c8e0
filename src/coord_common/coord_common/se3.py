"""SE(3)/SO(3) helpers shared by every package.

Conventions (REP 103): metres, radians, right-handed frames. Quaternions are
(x, y, z, w) as in ROS messages and PyBullet. Twists and wrenches are
6-vectors [linear; angular] with world-aligned axes at a stated point.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pinocchio as pin


def norm(x: np.ndarray) -> float:
    """|x| of a real vector: np.linalg.norm's very number (it computes sqrt(x . x) too),
    without its ~4 us of argument handling."""
    return math.sqrt(x.dot(x))


@functools.lru_cache(maxsize=64)
def scaled_identity(n: int, scale: float = 1.0) -> np.ndarray:
    """scale * np.eye(n), made once (read-only): the per-step laws add it to small matrices."""
    a = scale * np.eye(n)
    a.flags.writeable = False
    return a


def all_finite(x: np.ndarray) -> bool:
    """Whether every entry is finite: np.all(np.isfinite(x)) without np.all's ~2 us wrapper."""
    return bool(np.isfinite(x).all())


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for 3-vectors; np.cross costs ~15 us per call, this ~1 us."""
    a0, a1, a2 = a[0], a[1], a[2]
    b0, b1, b2 = b[0], b[1], b[2]
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def rotation_log(R: np.ndarray) -> np.ndarray:
    """log map SO(3) -> R^3 (rotation vector)."""
    return np.asarray(pin.log3(np.asarray(R, dtype=float)))


def rotation_exp(w: np.ndarray) -> np.ndarray:
    """exp map R^3 -> SO(3)."""
    return np.asarray(pin.exp3(np.asarray(w, dtype=float)))


def rpy_to_matrix(rpy: np.ndarray) -> np.ndarray:
    """Fixed-axis roll-pitch-yaw (URDF convention) to a rotation matrix."""
    return np.asarray(pin.rpy.rpyToMatrix(*np.asarray(rpy, dtype=float)))


def quat_xyzw_to_matrix(q: np.ndarray) -> np.ndarray:
    x, y, z, w = (float(c) for c in q)
    return pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()


def matrix_to_quat_xyzw(R: np.ndarray) -> np.ndarray:
    q = pin.Quaternion(np.asarray(R, dtype=float))
    q.normalize()
    return np.array([q.x, q.y, q.z, q.w])


def pose_to_wire(X: pin.SE3) -> tuple[np.ndarray, np.ndarray]:
    """A pose as messages carry it: position and unit quaternion (x, y, z, w)."""
    q = pin.Quaternion(X.rotation)
    return X.translation.copy(), np.array([q.x, q.y, q.z, q.w])


def pose_from_wire(position, quat_xyzw) -> pin.SE3:
    """The pose of `pose_to_wire`'s form; ValueError unless the quaternion is finite
    and of norm 1 within 1e-3 (it is then normalized)."""
    x, y, z, w = map(float, quat_xyzw)
    q = pin.Quaternion(w, x, y, z)
    n = q.norm()
    if not (math.isfinite(n) and abs(n - 1.0) < 1e-3):
        raise ValueError(f"orientation quaternion has norm {n:.6g}, expected 1")
    q.normalize()
    return pin.SE3(q.toRotationMatrix(), np.array(position, dtype=float))


def wire_roundtrip(X: pin.SE3) -> pin.SE3:
    """X as a subscriber receives it (what a runner without middleware applies where
    the graph sends a pose, so that both compute the same numbers)."""
    return pose_from_wire(*pose_to_wire(X))


def make_pose(position: np.ndarray, rotation: np.ndarray) -> pin.SE3:
    return pin.SE3(np.asarray(rotation, dtype=float), np.asarray(position, dtype=float))


def pose_from_xyz_rpy(xyz: np.ndarray, rpy: np.ndarray) -> pin.SE3:
    return make_pose(np.asarray(xyz, dtype=float), rpy_to_matrix(rpy))
