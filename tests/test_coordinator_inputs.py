"""The coordinator's per-step logic: it computes once every arm has reported a
stamp, and rejects stale, out-of-order or malformed input."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from geometry_msgs.msg import Pose

from coord_common.cell import initial_grasp_pose, initial_joint_positions
from coord_coordinator.coordinator import CoordinatorCore
from coord_ros.ros_io import msg_to_pose, pose_to_msg


def test_computes_when_every_arm_has_reported(transport):
    core = CoordinatorCore(transport)
    X = {a: initial_grasp_pose(transport, a) for a in transport.arms}
    assert core.on_contact("left", 0, X["left"], np.zeros(6)) is None
    out = core.on_contact("right", 0, X["right"], np.zeros(6))
    assert out is not None
    np.testing.assert_allclose(out.error, 0.0, atol=1e-9)  # estimate = initial pose = x_d(0)
    # Static hold: the arms carry the weight, and squeeze with 20 N.
    assert out.f_s[2] + out.f_s[8] == pytest.approx(transport.object.mass * 9.81)
    assert np.linalg.norm(out.f_internal[:3]) == pytest.approx(20.0)


def test_rejects_old_and_unknown_input(transport):
    core = CoordinatorCore(transport)
    X = {a: initial_grasp_pose(transport, a) for a in transport.arms}
    core.on_contact("left", 5, X["left"], np.zeros(6))
    core.on_contact("right", 5, X["right"], np.zeros(6))
    with pytest.raises(ValueError, match="not newer"):
        core.on_contact("left", 5, X["left"], np.zeros(6))
    with pytest.raises(ValueError, match="unknown arm"):
        core.on_contact("thumb", 6, X["left"], np.zeros(6))
    with pytest.raises(ValueError, match="state_source"):
        CoordinatorCore(transport, "guess")


def test_a_bad_quaternion_is_rejected():
    m = Pose()
    pose_to_msg(pin.SE3.Identity(), m)
    assert np.allclose(msg_to_pose(m).rotation, np.eye(3))
    m.orientation.w = 0.5
    with pytest.raises(ValueError, match="norm"):
        msg_to_pose(m)
    m.orientation.w = float("nan")
    with pytest.raises(ValueError, match="norm"):
        msg_to_pose(m)


def test_capacity_weights_shift_the_load_to_the_stronger_arm(transport):
    """(32)-(33): P = diag(1/alpha) times the configured factors, once every arm has
    reported; the arm with three times the capacity takes the larger share."""
    scn = dataclasses.replace(transport, distribution=dataclasses.replace(transport.distribution, weights="capacity"))
    core = CoordinatorCore(scn)
    X = {a: initial_grasp_pose(scn, a) for a in scn.arms}
    assert not core.on_capacity("left", np.full(6, 300.0))  # P waits for every arm
    assert core.on_capacity("right", np.full(6, 100.0))
    np.testing.assert_allclose(core.weights, np.r_[np.full(6, 1 / 300), np.full(6, 1 / 100)])
    core.on_contact("left", 0, X["left"], np.zeros(6))
    out = core.on_contact("right", 0, X["right"], np.zeros(6))
    lift_left, lift_right = out.f_s[2], out.f_s[8]
    assert lift_left + lift_right == pytest.approx(scn.object.mass * 9.81)
    assert lift_left > 2.0 * lift_right
    with pytest.raises(ValueError, match="6 finite"):
        core.on_capacity("left", np.array([1.0, np.nan, 1, 1, 1, 1]))
    # With weights from the config, capacities are ignored.
    assert not CoordinatorCore(transport).on_capacity("left", np.full(6, 1.0))


def test_a_stamped_capacity_is_used_from_that_arms_step_two_later(transport):
    """Lockstep is the same every run whatever order a capacity and the next states arrive
    in: a capacity stamped s changes P from the arm's step stamped s + 2 dt on."""
    scn = dataclasses.replace(transport, distribution=dataclasses.replace(transport.distribution, weights="capacity"))
    core = CoordinatorCore(scn)
    X = {a: initial_grasp_pose(scn, a) for a in scn.arms}
    dt = core.clock.dt_ns
    for a, alpha in (("left", 300.0), ("right", 100.0)):
        assert not core.on_capacity(a, np.full(6, alpha), stamp=0)  # due at 2 dt: P unchanged
    base = core.weights.copy()
    for k in range(3):
        core.on_contact("left", k * dt, X["left"], np.zeros(6))
        core.on_contact("right", k * dt, X["right"], np.zeros(6))
        assert core.weights_changed == (k == 2), k
        expected = base if k < 2 else np.r_[np.full(6, 1 / 300), np.full(6, 1 / 100)]
        np.testing.assert_allclose(core.weights, expected)


def test_infeasible_qp_falls_back_to_the_weighted_pseudo_inverse(transport):
    scn = dataclasses.replace(transport, distribution=dataclasses.replace(transport.distribution, method="qp"))
    core = CoordinatorCore(scn)
    for a in scn.arms:
        core.on_joint_state(a, initial_joint_positions(scn, a), np.zeros(7))
        core.split.arm_states.models[a].torque_limits = np.full(7, 1e-3)  # nothing is admissible
    X = {a: initial_grasp_pose(scn, a) for a in scn.arms}
    core.on_contact("left", 0, X["left"], np.zeros(6))
    out = core.on_contact("right", 0, X["right"], np.zeros(6))
    assert core.qp_fallbacks == 1
    assert out.f_s[2] + out.f_s[8] == pytest.approx(scn.object.mass * 9.81)


def test_object_odometry_as_the_state_source(transport):
    """state_source = object_odom: the step waits for the external estimate of the same
    stamp as well as the contact states, and uses it instead of the grasps."""
    core = CoordinatorCore(transport, "object_odom")
    X = {a: initial_grasp_pose(transport, a) for a in transport.arms}
    assert core.on_contact("left", 0, X["left"], np.zeros(6)) is None
    assert core.on_contact("right", 0, X["right"], np.zeros(6)) is None  # the odometry is missing
    X_obj = transport.object.initial_pose.se3() * pin.SE3(np.eye(3), np.array([0.002, 0.0, -0.001]))
    out = core.on_object_odom(0, X_obj, np.zeros(6))
    assert out is not None
    np.testing.assert_allclose(out.error[:3], [0.002, 0.0, -0.001], atol=1e-12)  # the odometry's, not the grasps'
    with pytest.raises(ValueError, match="contact states"):
        CoordinatorCore(transport).on_object_odom(0, X_obj, np.zeros(6))


def test_capacity_complement_weights(transport):
    """Remark (2) of (33): P = q - alpha (q = 1.1 max alpha unless given), times the factors."""
    scn = dataclasses.replace(
        transport, distribution=dataclasses.replace(transport.distribution, weights="capacity_complement")
    )
    core = CoordinatorCore(scn)
    core.on_capacity("left", np.full(6, 300.0))
    assert core.on_capacity("right", np.full(6, 100.0))
    np.testing.assert_allclose(core.weights, np.r_[np.full(6, 330.0 - 300.0), np.full(6, 330.0 - 100.0)])
    scn_q = dataclasses.replace(scn, distribution=dataclasses.replace(scn.distribution, complement_q=500.0))
    core = CoordinatorCore(scn_q)
    core.on_capacity("left", np.full(6, 300.0))
    core.on_capacity("right", np.full(6, 100.0))
    np.testing.assert_allclose(core.weights, np.r_[np.full(6, 200.0), np.full(6, 400.0)])
    X = {a: initial_grasp_pose(scn, a) for a in scn.arms}
    core.on_contact("left", 0, X["left"], np.zeros(6))
    out = core.on_contact("right", 0, X["right"], np.zeros(6))
    assert out.f_s[2] > out.f_s[8]  # the left arm, with more capacity, weighs less in P: it carries more


def _step(core, scn, ns, X, twist=None, only=None):
    out = None
    for a in scn.arms:
        if only is None or a in only:
            out = core.on_contact(a, ns, X[a], np.zeros(6) if twist is None else twist) or out
    return out


def test_two_future_stamps_never_become_the_reference(transport):
    """Two contact states stamped +1000 s are held, not taken; the step goes on."""
    core = CoordinatorCore(transport)
    X = {a: initial_grasp_pose(transport, a) for a in transport.arms}
    dt = core.clock.dt_ns
    assert _step(core, transport, 0, X) is not None
    for _ in range(2):
        with pytest.raises(ValueError, match="max_ahead_steps"):
            core.on_contact("left", 1000 * 10**9, X["left"], np.zeros(6))
    for k in range(1, 4):
        assert _step(core, transport, k * dt, X) is not None
    assert core.sync.origin["left"] == 0 and core.contact_stamps["left"].rejected == 2


def test_an_implausible_contact_state_is_replaced_by_its_prediction(transport):
    """A contact state at 1e12 m (or one that jumped) is not used: the step is formed
    with that arm's state carried on from its last plausible one."""
    core = CoordinatorCore(transport)
    X = {a: initial_grasp_pose(transport, a) for a in transport.arms}
    dt = core.clock.dt_ns
    ref = _step(core, transport, 0, X)
    far = dict(X, left=pin.SE3(X["left"].rotation, np.array([1e12, 0.0, 0.0])))
    out = _step(core, transport, dt, far)
    assert out is not None and core.rejected_contacts == {"left": 1}
    assert core.input_rejections[0][0] == "left/contact_state" and "reach" in core.input_rejections[0][1]
    np.testing.assert_allclose(out.f_s, ref.f_s, atol=1e-6)  # as if the left state had been X again
    jumped = dict(X, left=pin.SE3(X["left"].rotation, X["left"].translation + np.array([0.0, 0.0, 0.05])))
    _step(core, transport, 2 * dt, jumped)
    assert core.rejected_contacts == {"left": 2} and "last accepted position" in core.input_rejections[-1][1]
    fast = np.array([10.0, 0, 0, 0, 0, 0])
    _step(core, transport, 3 * dt, X, fast, only=["left"])
    assert core.rejected_contacts == {"left": 3} and "moving at" in core.input_rejections[-1][1]
