"""Closed loop without middleware: coordinator law + arm laws drive PyBullet,
whose rigid grasp constraints close the chain. Checked against the simulator's
own state: the error obeys edd + K_v ed + K_p e = 0 (22), and the measured
internal force equals the commanded F_Ic (23)."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import scenario_path
from coord_bringup.direct_run import run
from coord_common.config import load_scenario
from coord_eval.report import squeeze_magnitude

pytestmark = pytest.mark.slow

HOLD = "trajectory.waypoints=[{time: 0.0, position: [0.0, -0.15, 0.45], rpy: [0.0, 0.0, 0.0]}]"


def hold_scenario(*extra):
    return load_scenario(scenario_path("two_arm_transport"), [HOLD, *extra])


def predicted_error(e0: np.ndarray, t: np.ndarray, kp: float, kv: float) -> np.ndarray:
    """Solution of edd + kv ed + kp e = 0 from e(0) = e0, ed(0) = 0."""
    disc = kv * kv - 4 * kp
    assert abs(disc) < 1e-9, "this helper handles critical damping"
    w = kv / 2
    return e0[None, :] * ((1 + w * t) * np.exp(-w * t))[:, None]


@pytest.fixture(scope="module")
def offset_run():
    scn = hold_scenario()
    offset = np.array([0.004, -0.003, 0.005, 0.01, -0.008, 0.012])
    # No transport delay: (22) is the law's own closed loop.
    log, report = run(scn, duration=0.6, initial_offset=offset, command_delay_steps=0)
    return scn, offset, log.arrays(), report


def test_error_decays_as_the_closed_loop_equation_predicts(offset_run):
    scn, offset, A, _ = offset_run
    kp, kv = scn.controller.kp[0], scn.controller.kv[0]
    t = A["t"]
    e = np.hstack([A["pos_err"], A["rot_err"]])
    e0 = -offset  # the object starts where the offset trajectory is not
    pred = predicted_error(e0, t, kp, kv)
    dev = np.abs(e - pred).max(axis=0)
    # Translation: exact but for the time step (seen: 0.3 % of e0; gains 10 % off give 2 %).
    assert np.all(dev[:3] < 0.006 * np.abs(e0).max()), dev
    # Rotation: log coordinates make (22) hold to first order in the angle (seen: 0.6 %).
    assert np.all(dev[3:] < 0.012 * np.abs(e0).max()), dev
    assert np.abs(e[-1]).max() < 0.02 * np.abs(e0).max()


def test_measured_internal_force_equals_the_command(offset_run):
    scn, _, A, report = offset_run
    assert report["internal_force_commanded_N"] == pytest.approx(20.0)
    measured = squeeze_magnitude(A["internal_meas"], 2)
    # After the transient the squeeze felt is the commanded one (23), within 1 %.
    late = A["t"] > 0.3
    assert np.abs(measured[late] - 20.0).max() < 0.2
    err = A["internal_meas"][late] - A["internal_cmd"][late]
    assert np.abs(err).max() < 0.2


def test_no_squeeze_commanded_means_none_measured():
    log, report = run(hold_scenario("controller.squeeze=[]"), duration=0.3)
    A = log.arrays()
    assert report["internal_force_commanded_N"] == 0.0
    assert np.abs(A["internal_meas"]).max() < 0.1


def test_measured_grasp_wrenches_hold_the_object_up():
    """The constraint wrenches on the object balance its weight (static hold):
    checks the sign and frame conventions of the simulator's grasp wrench."""
    scn = hold_scenario()
    log, _ = run(scn, duration=0.2)
    W = log.arrays()["wrench_meas"][-1]
    total_force = W[0:3] + W[6:9]
    np.testing.assert_allclose(total_force, [0.0, 0.0, scn.object.mass * 9.81], atol=0.05)


def test_transport_tracks_the_trajectory_closely():
    """A 2 s piece of the transport (lift): sub-millimetre tracking, no saturation."""
    log, report = run(load_scenario(scenario_path("two_arm_transport")), duration=2.0)
    assert report["rms_position_error_m"] < 1e-4
    assert report["rms_orientation_error_rad"] < 1e-3
    assert report["torque_saturation_fraction"] == 0.0


def test_ur5e_transport_tracks_through_the_lift_and_the_carry():
    """Two UR5e (6 joints, exact inverse): the lift and the start of the carry with
    its turn, tracked as the iiwa pair is, no saturation, the squeeze as commanded."""
    _, r = run(load_scenario(scenario_path("two_arm_transport_ur5e")), duration=3.0)
    assert r["rms_position_error_m"] < 1e-4 and r["max_position_error_m"] < 1e-4
    assert r["rms_orientation_error_rad"] < 1e-3
    assert r["torque_saturation_fraction"] == 0.0 and r["missed_steps"] == 0
    assert abs(r["internal_force_measured_N"] - 20.0) < 0.2


def test_measured_load_share_follows_P_and_a_weighted_P_squeezes():
    """Report fields of the load distribution: with P = diag(I, 3 I) the left arm
    carries about 3/4 of the weight, measured as commanded; and the algebraic
    F_I = 0 still squeezes the object (READING-NOTES 6), while P = I does not."""
    _, r = run(hold_scenario("controller.squeeze=[]", "controller.weights.right=3.0"), duration=0.5)
    assert r["load_share_commanded"][0] > 0.7
    assert r["load_share_error_max"] < 0.01
    np.testing.assert_allclose(r["load_share_measured"], r["load_share_commanded"], atol=0.01)
    assert r["internal_force_measured_rms_N"] > 5.0
    _, r_eye = run(hold_scenario("controller.squeeze=[]"), duration=0.5)
    assert r_eye["internal_force_measured_rms_N"] < 0.1
    np.testing.assert_allclose(r_eye["load_share_measured"], [0.5, 0.5], atol=0.01)
    assert 0.0 < r_eye["torque_limit_margin_min"] < 1.0


def test_joint_space_distribution_tracks_and_changes_the_torques():
    """(34)-(35) selectable: the same motion, other joint torques (and, being
    weighted in joint space, a physical squeeze the Euclidean F_I = 0 does not show)."""
    _, r_w = run(load_scenario(scenario_path("two_arm_transport"), ["controller.squeeze=[]"]), duration=2.0)
    _, r_j = run(
        load_scenario(scenario_path("two_arm_transport"), ["controller.squeeze=[]", "distribution.method=joint_space"]),
        duration=2.0,
    )
    assert r_j["rms_position_error_m"] < 1e-4
    assert r_j["torque_limit_margin_min"] != pytest.approx(r_w["torque_limit_margin_min"], abs=1e-4)
    assert r_j["internal_force_measured_rms_N"] > 1.0 > r_w["internal_force_measured_rms_N"]


def test_squeeze_margin_keeps_every_contact_in_compression():
    """Memo 3.3, solution (3): a feed-forward margin of the path's peak inertial
    force keeps the measured normal force at each grasp positive."""
    tiny = "controller.squeeze=[{between: [left, right], force: 0.01}]"
    _, r0 = run(load_scenario(scenario_path("two_arm_transport"), [tiny]), duration=3.5)
    _, r1 = run(
        load_scenario(scenario_path("two_arm_transport"), [tiny, "controller.squeeze_margin=1.0"]), duration=3.5
    )
    assert r0["grasp_normal_force_min_N"] < 0.0  # pulled on during the accelerations
    assert r1["grasp_normal_force_min_N"] > 1.0
    assert r1["internal_force_commanded_N"] == pytest.approx(0.01 + 4.0 * 0.5131, rel=0.01)


def test_capacity_weights_spare_the_weaker_arm():
    """three_arm_load_sharing: with an even split (P = I) the UR5e saturates; with
    P from the arms' capacities (32)-(33) it carries less and nothing saturates."""
    path = scenario_path("three_arm_load_sharing")
    # Through the sideways carry, where the UR5e reaches furthest (seen: even split
    # saturates 5 % of arm-steps by 4.5 s; capacity weights keep a 24 % margin).
    _, even = run(load_scenario(path), duration=4.5)
    # P from capacities steps F_s at each update (by up to 14 N·m at a joint); the default
    # torque slew limit (1 N·m per step) spreads each step over ~14 steps, and the shares
    # then follow within 0.045 (docs/distribution.md). Measured here is the law (33) itself.
    _, cap = run(
        load_scenario(path, ["distribution.weights=capacity", "fault_response.torque_slew_Nm=20.0"]), duration=4.5
    )
    assert even["torque_saturation_fraction"] > 0.0
    assert cap["torque_saturation_fraction"] == 0.0 and cap["torque_limit_margin_min"] > 0.1
    assert cap["load_share_measured"][2] < 0.25 < even["load_share_measured"][2]
    assert cap["load_share_error_max"] < 0.01
    assert cap["rms_position_error_m"] < 1e-4


def test_torque_limited_qp_keeps_every_joint_inside_its_limits():
    """distribution.method=qp (quadprog): min F^T P F with the joint limits as
    constraints; where the even split saturates the UR5e, the QP does not."""
    _, r = run(load_scenario(scenario_path("three_arm_load_sharing"), ["distribution.method=qp"]), duration=4.5)
    assert r["torque_saturation_fraction"] == 0.0
    assert r["torque_limit_margin_min"] >= 0.04  # the QP's 5 % headroom, less rounding
    assert r["distribution_method"] == "qp"
    assert r["rms_position_error_m"] < 1e-4


def test_squeeze_free_split_does_not_squeeze_and_a_weighted_one_does():
    """With F_Ic = 0: P = diag(I, 3I) squeezes the box (the memo's F_I = 0 is
    algebraic only); the squeeze-free (Moore-Penrose) split does not."""
    path = scenario_path("two_arm_transport")
    none = "controller.squeeze=[]"
    _, weighted = run(load_scenario(path, [none, "controller.weights.right=3.0"]), duration=2.5)
    _, free = run(
        load_scenario(path, [none, "controller.weights.right=3.0", "distribution.method=squeeze_free"]), duration=2.5
    )
    assert weighted["internal_force_measured_rms_N"] > 5.0
    assert free["internal_force_measured_rms_N"] < 0.1
    assert free["load_share_commanded"] == pytest.approx([0.5, 0.5], abs=1e-6)  # geometry, not P, sets it


def test_qp_friction_cones_hold_in_physics():
    """distribution.method=qp with friction_mu: the measured grasp forces stay in
    their cones (tangential / normal <= mu) and above the normal minimum."""
    _, r = run(
        load_scenario(
            scenario_path("two_arm_transport"),
            [
                "controller.squeeze=[]",
                "distribution.method=qp",
                "distribution.friction_mu=0.5",
                "distribution.min_normal_force=2.0",
            ],
        ),
        duration=3.5,
    )
    assert r["grasp_friction_ratio_max"] <= 0.5
    assert r["grasp_normal_force_min_N"] >= 2.0
    assert r["rms_position_error_m"] < 1e-4
