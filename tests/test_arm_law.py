"""The arm module's law near singularities, and the independent mode (45)-(46)
driving one PyBullet arm along its own tool trajectory."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from coord_common.arm_law import PostureGains, arm_torque, generalized_inverse, resolved_acceleration
from coord_common.arm_model import ArmModel
from coord_common.cell import initial_joint_positions
from coord_common.trajectory import SE3Trajectory
from coord_sim_bridge.sim import PyBulletCell


def test_damped_inverse_stays_bounded_at_a_singularity(transport):
    arm = ArmModel(transport.arms["left"], transport.gravity)
    arm.update(np.zeros(arm.n), np.zeros(arm.n))  # iiwa stretched straight up: singular
    assert arm.manipulability() < 1e-6
    Jd = generalized_inverse(arm, damping=1e-2)
    assert np.all(np.isfinite(Jd)) and np.abs(Jd).max() < 1e3
    tau = arm_torque(arm, np.ones(6), np.zeros(6), PostureGains(np.zeros(arm.n), 25.0, 10.0, 1e-2))
    assert np.all(np.isfinite(tau))


def test_generalized_inverse_is_a_right_inverse_away_from_singularities(transport, rng):
    arm = ArmModel(transport.arms["left"], transport.gravity)
    arm.update(pin.randomConfiguration(arm.model), rng.normal(size=arm.n))
    np.testing.assert_allclose(arm.J @ generalized_inverse(arm, 0.0), np.eye(6), atol=1e-9)
    assert arm.manipulability() > 1e-3


def test_independent_mode_tracks_its_own_tool_target(transport):
    """Resolved-acceleration control (46): F_s = 0, psi from the tool frame's own
    error; PyBullet arm with no grasp follows a 5 cm, 0.2 rad move."""
    name = "left"
    arm = ArmModel(transport.arms[name], transport.gravity)
    q0 = initial_joint_positions(transport, name, arm)
    cell = PyBulletCell(transport, {a: initial_joint_positions(transport, a) for a in transport.arms})
    try:
        X0 = arm.forward_tool_pose(q0)
        X1 = pin.SE3(pin.exp3(np.array([0.0, 0.2, 0.0])) @ X0.rotation, X0.translation + [0.03, 0.02, 0.03])
        traj = SE3Trajectory([0.0, 1.0], [X0.translation, X1.translation], [X0.rotation, X1.rotation])
        posture = PostureGains(q0.copy(), 25.0, 10.0, 1e-6)
        kp, kv = np.full(6, 400.0), np.full(6, 40.0)
        worst = 0.0
        for k in range(1500):
            q, v, _ = cell.joint_state(name)
            arm.update(q, v)
            worst = max(worst, np.linalg.norm(arm.tool_pose.translation - traj.sample(k * transport.dt).position))
            psi = resolved_acceleration(arm, traj.sample(k * transport.dt), kp, kv)
            cell.apply_torques(name, arm_torque(arm, psi, np.zeros(6), posture))
            cell.step()
        X = cell.tool_pose(name)
        assert np.linalg.norm(X.translation - X1.translation) < 1e-4
        assert np.linalg.norm(pin.log3(X.rotation @ X1.rotation.T)) < 1e-3
        assert worst < 5e-4
    finally:
        cell.close()
