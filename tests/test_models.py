"""Arm and object models: drift accelerations, grasp map, and agreement of the
Pinocchio models with PyBullet (the matched model the controller relies on)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pybullet as p
import pytest

from conftest import REPO
from coord_common.arm_model import ArmModel
from coord_common.config import ObjectSpec, PoseSpec, box_inertia, load_robots
from coord_common.object_model import (
    ObjectModel,
    estimate_root_state,
    root_acceleration_from_world,
    root_configuration,
    root_pose,
    root_velocity_from_world,
    root_world_velocity,
)
from coord_common.se3 import quat_xyzw_to_matrix
from coord_sim_bridge.sim import load_arm_body


def _jacobian_times_v(arm: ArmModel, q, v):
    arm.update(q, v)
    return arm.J @ v


@pytest.mark.parametrize("robot", ["iiwa14", "ur5e"])
def test_drift_is_the_derivative_of_jacobian_times_velocity(transport, robot, rng):
    """Jd qd (classical acceleration at qdd = 0) = d/dt [J(q(t)) qd] along q(t) = q + t qd."""
    robots = load_robots(f"{REPO}/config/robots/robots.yaml")
    arm = ArmModel(dataclasses.replace(transport.arms["left"], robot=robots[robot]), transport.gravity)
    for _ in range(5):
        q = pin.randomConfiguration(arm.model)
        v = rng.normal(size=arm.n)
        arm.update(q, v)
        drift = arm.Jdot_qdot.copy()
        h = 1e-6
        fd = (_jacobian_times_v(arm, q + h * v, v) - _jacobian_times_v(arm, q - h * v, v)) / (2 * h)
        np.testing.assert_allclose(drift, fd, atol=1e-6 * max(1.0, np.abs(fd).max()))
        # The spatial acceleration differs whenever the tool origin moves and turns.
        pin.forwardKinematics(arm.model, arm.data, q, v, np.zeros(arm.n))
        spatial = pin.getFrameAcceleration(arm.model, arm.data, arm.tool_id, pin.LOCAL_WORLD_ALIGNED).vector
        assert np.linalg.norm(spatial - drift) > 1e-3


def _box(grasps, com=(0.0, 0.0, 0.0)):
    m, size = 4.0, np.array([0.4, 0.2, 0.2])
    return ObjectSpec(m, size, np.array(com), box_inertia(m, size), PoseSpec(np.zeros(3), np.zeros(3)), grasps)


def test_grasp_map_gives_contact_twists_and_drift(rng):
    grasps = {
        "a": PoseSpec(np.array([-0.2, 0, 0]), np.array([0, 1.57, 0])),
        "b": PoseSpec(np.array([0.2, 0.05, 0]), np.array([0.3, -1.2, 2.0])),
    }
    obj = ObjectModel.from_spec(_box(grasps, com=(0.01, 0.0, -0.02)), np.array([0, 0, -9.81]))
    q = root_configuration(rng.normal(size=3), pin.exp3(rng.normal(size=3)))
    v = rng.normal(size=6)
    obj.update(q, v)
    G = obj.grasp_map().copy()
    assert G.shape == (6, 12)
    h = 1e-6
    poses0 = [X.copy() for X in obj.grasp_poses()]
    obj.update(pin.integrate(obj.model, q, h * v), v)
    for i, (X0, X1) in enumerate(zip(poses0, obj.grasp_poses())):
        lin = (X1.translation - X0.translation) / h
        ang = pin.log3(X1.rotation @ X0.rotation.T) / h
        np.testing.assert_allclose(G[:, 6 * i : 6 * i + 6].T @ v, np.concatenate([lin, ang]), atol=1e-4)
    # Drift: d/dt (G^T v) at constant v, central difference along the motion.
    obj.update(q, v)
    drift = obj.grasp_drift().copy()
    obj.update(pin.integrate(obj.model, q, h * v), v)
    Gp = obj.grasp_map().copy()
    obj.update(pin.integrate(obj.model, q, -h * v), v)
    Gm = obj.grasp_map().copy()
    np.testing.assert_allclose((Gp.T @ v - Gm.T @ v) / (2 * h), drift, atol=1e-5)


def test_object_dynamics_match_newton_euler(rng):
    """M_o vdot + N_o = G F for a free box: compare with Newton-Euler at the CoM."""
    grasps = {"a": PoseSpec(np.array([-0.2, 0, 0]), np.zeros(3)), "b": PoseSpec(np.array([0.2, 0, 0]), np.zeros(3))}
    spec = _box(grasps)
    obj = ObjectModel.from_spec(spec, np.array([0, 0, -9.81]))
    R = pin.exp3(rng.normal(size=3))
    q = root_configuration(np.zeros(3), R)
    w_world = rng.normal(size=3)
    v = root_velocity_from_world(R, rng.normal(size=3), w_world)
    obj.update(q, v)
    F = rng.normal(size=12)
    vdot = np.linalg.solve(obj.mass_matrix(), obj.grasp_map() @ F - obj.nonlinear_effects())
    # World-frame Newton-Euler with the wrenches moved to the CoM (= origin here).
    f = F[0:3] + F[6:9]
    poses = obj.grasp_poses()
    m_o = F[3:6] + F[9:12] + np.cross(poses[0].translation, F[0:3]) + np.cross(poses[1].translation, F[6:9])
    I_w = R @ spec.inertia @ R.T
    acc = f / spec.mass + np.array([0, 0, -9.81])
    alpha = np.linalg.solve(I_w, m_o - np.cross(w_world, I_w @ w_world))
    expect = root_acceleration_from_world(R, v, acc, alpha)
    np.testing.assert_allclose(vdot, expect, atol=1e-9)


def test_parts_matching_object_with_a_prismatic_joint(rng):
    """A second part on a slider is one more joint: G is (7 x 6k) and still maps
    generalized velocity to the contact twists (the model is not nv = 6 only)."""
    model = pin.Model()
    root = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root")
    model.appendBodyToJoint(root, pin.Inertia(3.0, np.zeros(3), np.eye(3) * 0.02), pin.SE3.Identity())
    slide = model.addJoint(root, pin.JointModelPX(), pin.SE3(np.eye(3), np.array([0.1, 0, 0])), "nut")
    model.appendBodyToJoint(slide, pin.Inertia(0.5, np.zeros(3), np.eye(3) * 0.001), pin.SE3.Identity())
    model.addFrame(pin.Frame("g_bolt", root, 0, pin.SE3(np.eye(3), np.array([-0.2, 0, 0])), pin.FrameType.OP_FRAME))
    model.addFrame(
        pin.Frame("g_nut", slide, 0, pin.SE3(pin.exp3(np.array([0, 1.0, 0])), np.zeros(3)), pin.FrameType.OP_FRAME)
    )
    obj = ObjectModel(model, ["g_bolt", "g_nut"])
    q = pin.randomConfiguration(model, -np.ones(8), np.ones(8))
    v = rng.normal(size=7)
    obj.update(q, v)
    G = obj.grasp_map().copy()
    assert G.shape == (7, 12) and np.linalg.matrix_rank(G) == 7
    h = 1e-6
    X0 = [X.copy() for X in obj.grasp_poses()]
    obj.update(pin.integrate(model, q, h * v), v)
    tw = np.concatenate(
        [
            np.concatenate([(X1.translation - A.translation) / h, pin.log3(X1.rotation @ A.rotation.T) / h])
            for A, X1 in zip(X0, obj.grasp_poses())
        ]
    )
    np.testing.assert_allclose(G.T @ v, tw, atol=1e-4)
    assert obj.mass_matrix().shape == (7, 7)


def test_root_state_estimate_from_tool_frames(rng):
    grasps = {
        "a": PoseSpec(np.array([-0.2, 0, 0]), np.array([0, 1.57, 0])),
        "b": PoseSpec(np.array([0.2, 0, 0]), np.array([0, 1.57, 3.14])),
    }
    obj = ObjectModel.from_spec(_box(grasps), np.array([0, 0, -9.81]))
    q = root_configuration(rng.normal(size=3), pin.exp3(rng.normal(size=3)))
    v = rng.normal(size=6)
    obj.update(q, v)
    tools = [X.copy() for X in obj.grasp_poses()]
    twists = [obj.grasp_map()[:, 6 * i : 6 * i + 6].T @ v for i in range(2)]
    q_est, v_est = estimate_root_state(tools, twists, obj.grasp_placements())
    p, R = root_pose(q)
    pe, Re = root_pose(q_est)
    np.testing.assert_allclose(pe, p, atol=1e-12)
    np.testing.assert_allclose(Re, R, atol=1e-12)
    np.testing.assert_allclose(v_est, v, atol=1e-12)
    np.testing.assert_allclose(root_world_velocity(R, v)[1], R @ v[3:])


@pytest.mark.parametrize("arm_name, robot", [("left", "iiwa14"), ("right", "iiwa14"), ("right", "ur5e")])
def test_pinocchio_arm_matches_pybullet(transport, arm_name, robot, rng):
    """Same URDF, same base placement: mass matrix, bias torques and tool pose agree."""
    robots = load_robots(f"{REPO}/config/robots/robots.yaml")
    spec = dataclasses.replace(transport.arms[arm_name], robot=robots[robot])
    arm = ArmModel(spec, transport.gravity)
    c = p.connect(p.DIRECT)
    try:
        body, joints, link_of = load_arm_body(spec, c)
        p.setGravity(0, 0, -9.81, physicsClientId=c)
        assert [p.getJointInfo(body, j, physicsClientId=c)[1].decode() for j in joints] == arm.joint_names
        tool_link = link_of[spec.robot.tool_link]
        for _ in range(5):
            q = pin.randomConfiguration(arm.model)
            v = rng.normal(size=arm.n)
            arm.update(q, v)
            for j, qj, vj in zip(joints, q, v):
                p.resetJointState(body, j, qj, vj, physicsClientId=c)
            Mb = np.array(p.calculateMassMatrix(body, q.tolist(), physicsClientId=c))
            Nb = np.array(p.calculateInverseDynamics(body, q.tolist(), v.tolist(), [0.0] * arm.n, physicsClientId=c))
            np.testing.assert_allclose(arm.M, Mb, atol=1e-6)
            np.testing.assert_allclose(arm.N, Nb, atol=1e-6)
            ls = p.getLinkState(body, tool_link, computeForwardKinematics=True, physicsClientId=c)
            X_bullet = pin.SE3(quat_xyzw_to_matrix(ls[5]), np.array(ls[4])) * spec.robot.tool_offset.se3()
            X = arm.forward_tool_pose(q)
            np.testing.assert_allclose(X.translation, X_bullet.translation, atol=1e-6)
            np.testing.assert_allclose(X.rotation, X_bullet.rotation, atol=1e-6)
    finally:
        p.disconnect(c)
