"""Issue 15, the arm side (ROS-free): the torque slew limit in the arm module and in
the bridge's driver stand-in, and the grasp hold an arm module falls back to when the
coordinator's commands stop (docs/safety.md)."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import scenario_path
from coord_arm_module.arm_module import COORDINATOR_LOST, DROPPED, STALE, ArmModuleCore, GroupNotice
from coord_common.arm_law import arm_torques, resolved_acceleration
from coord_common.cell import initial_joint_positions
from coord_common.config import ConfigError, load_scenario
from coord_common.slew import SlewLimiter
from coord_common.trajectory import PoseSample
from coord_sim_bridge.driver import DriverStandIn

DT = 1_000_000
F_S = np.array([0.0, 0.0, 40.0, 0.0, 1.0, 0.0])  # the last F_s: most of a 4 kg share, upward


def _core(scn, lockstep=True, **kw):
    return ArmModuleCore(scn, "left", lockstep=lockstep, q_rest=initial_joint_positions(scn, "left"), **kw)


# ---------------------------------------------------------------------- the limiter
def test_the_limiter_passes_the_first_torque_and_bounds_every_later_step():
    s = SlewLimiter(1.0)
    first = np.array([50.0, -30.0, 0.0])
    out, limited = s.limit(first)
    assert out is first and not limited  # from rest: nothing to limit against
    small = first + np.array([0.9, -1.0, 0.3])
    out, limited = s.limit(small)
    assert out is small and not limited  # within the bound: bit for bit what came in
    out, limited = s.limit(small + np.array([5.0, -0.5, -3.0]))
    np.testing.assert_array_equal(out, small + np.array([1.0, -0.5, -1.0]))
    assert limited and s.limited_steps == 1 and s.largest_cut == pytest.approx(4.0)
    for _ in range(11):  # up to 11 N*m away: ramped over 11 steps
        prev = out
        out, _ = s.limit(small + 10.0)
        assert np.max(np.abs(out - prev)) <= 1.0 + 1e-12
    np.testing.assert_allclose(out, small + 10.0)
    with pytest.raises(ValueError):
        SlewLimiter(0.0)
    # A cut step is never past the bound in floating point (what the report measures).
    s = SlewLimiter(1.0)
    rng = np.random.default_rng(1)
    last, _ = s.limit(rng.normal(0.0, 50.0, 1000))
    out, _ = s.limit(last + rng.choice([-5.0, 5.0], 1000))
    assert np.max(np.abs(out - last)) <= 1.0


def test_with_actuator_limits_the_steps_are_those_of_what_is_applied():
    """A command beyond a limit is applied clipped (the cell clips): the step is judged, and
    the next one started, from the clip, so a command that stays saturated is no step."""
    s = SlewLimiter(1.0, limits=np.array([10.0]))
    s.limit(np.array([8.5]))
    out, limited = s.limit(np.array([25.0]))  # 10 applied: 1.5 up
    assert out[0] == pytest.approx(9.5) and limited
    out, limited = s.limit(np.array([25.0]))  # 10 applied: 0.5 up, passed as it came
    assert out[0] == 25.0 and not limited and s.last[0] == 10.0
    out, limited = s.limit(np.array([30.0]))  # still 10 applied: no step
    assert out[0] == 30.0 and not limited and s.limited_steps == 1
    out, _ = s.limit(np.array([0.0]))
    assert out[0] == pytest.approx(9.0)  # one step down from what the actuator applied


def test_the_key_is_validated_and_named(tmp_path):
    with pytest.raises(ConfigError, match=r"fault_response\.torque_slew_Nm"):
        load_scenario(scenario_path("two_arm_transport"), ["fault_response.torque_slew_Nm=0"])
    with pytest.raises(ConfigError, match=r"fault_response\.grasp_hold_kp"):
        load_scenario(scenario_path("two_arm_transport"), ["fault_response.grasp_hold_kp=-1"])
    scn = load_scenario(scenario_path("two_arm_transport"), ["fault_response.torque_slew_Nm=0.25"])
    assert scn.fault_response.torque_slew_Nm == 0.25


# ---------------------------------------------------------------------- the arm module
def test_the_arm_module_limits_what_it_commands(transport):
    core = _core(transport)
    q, v = initial_joint_positions(transport, "left"), np.zeros(7)
    core.on_joint_state(0, q, v)
    first = core.on_command(0, np.zeros(6), np.zeros(6))
    assert not first.slew_limited  # the run's first torque passes as it is
    res = core.on_joint_state(DT, q, v)  # command(0) again: the same torque
    np.testing.assert_array_equal(res.tau, first.tau)
    core.on_command(DT, np.zeros(6), F_S)  # the share appears at once: 40 N at the tool
    res = core.on_joint_state(2 * DT, q, v)
    unlimited = arm_torques(core.model, np.zeros(6), F_S, core.posture)[0]
    assert np.max(np.abs(unlimited - first.tau)) > 5.0
    assert res.slew_limited and np.max(np.abs(res.tau - first.tau)) == pytest.approx(1.0)
    assert core.slew_limited_steps == 1


# ---------------------------------------------------------------------- the grasp hold
def _carrying(scn):
    """A lockstep arm module mid-carry: cooperative, grasping, with F_S last received."""
    core = _core(scn)
    core.slew.max_step = 1e9  # these tests look at the law itself
    q, v = initial_joint_positions(scn, "left"), np.zeros(7)
    core.on_joint_state(0, q, v)
    core.on_command(0, np.zeros(6), F_S)  # answers state 0
    core.on_joint_state(DT, q, v)  # with command(0)
    core.on_command(DT, np.zeros(6), F_S)
    core.on_joint_state(2 * DT, q, v)  # with command(1)
    core.on_joint_state(3 * DT, q, v)  # waits for command(2)
    return core, q, v


def test_a_lost_coordinator_leaves_a_grasping_arm_holding_its_grasp_and_its_share(transport):
    core, q, v = _carrying(transport)
    X0 = core.model.tool_pose.copy()
    assert core.pending is not None  # waiting for command(2)... which never comes
    res = core.on_coordinator_lost()
    assert res.mode == "grasp_hold" and res.reason == COORDINATOR_LOST
    # At the hold pose, at rest: psi = 0, and F_s is the last one received.
    np.testing.assert_allclose(res.tau, arm_torques(core.model, np.zeros(6), F_S, core.posture)[0], atol=1e-9)
    # No more waiting: every state is answered at once, with PD about where the hold began.
    q1 = q + 0.01
    v1 = np.full(7, 0.05)
    res = core.on_joint_state(4 * DT, q1, v1)
    assert res is not None and res.mode == "grasp_hold"
    z = np.zeros(3)
    target = PoseSample(X0.translation, X0.rotation, z, z, z, z)
    psi = resolved_acceleration(core.model, target, 400.0, 40.0)
    assert np.linalg.norm(psi) > 1.0  # moved away: the PD pulls back
    np.testing.assert_allclose(res.tau, arm_torques(core.model, psi, F_S, core.posture)[0], atol=1e-9)
    assert core.grasp_holds == [{"from_s": 0.003, "to_s": None, "steps": 2, "reason": COORDINATOR_LOST}]
    # Commands return: the law (44) again, and the hold is closed.
    core.on_coordinator_alive()
    core.on_command(4 * DT, np.zeros(6), F_S)
    assert core.on_joint_state(5 * DT, q1, v1).mode == "cooperative"  # with command(4)
    assert core.grasp_holds[-1]["to_s"] == pytest.approx(0.005)
    assert core.on_joint_state(6 * DT, q1, v1) is None  # and lockstep waits for command(5) again


def test_the_switch_back_is_ramped_within_the_slew_limit(transport):
    core, q, v = _carrying(transport)
    core.slew.max_step = 1.0
    core.on_coordinator_lost()
    q1 = q + 0.02  # the hold has pulled the arm somewhere else: the law's torque differs there
    held = core.on_joint_state(4 * DT, q1, v)
    assert held.mode == "grasp_hold"
    core.on_coordinator_alive()
    core.on_command(4 * DT, np.full(6, 5.0), 2 * F_S)  # a different psi and share on return
    taus = [held.tau]
    for k in range(5, 40):
        res = core.on_joint_state(k * DT, q1, v)
        if res is None:  # lockstep waits again for command(k-1)
            res = core.on_command((k - 1) * DT, np.full(6, 5.0), 2 * F_S)
        assert res.mode == "cooperative"
        taus.append(res.tau)
    steps = np.max(np.abs(np.diff(np.array(taus), axis=0)), axis=1)
    assert steps.max() <= 1.0 + 1e-9 and core.slew_limited_steps > 0
    assert core.grasp_holds[-1]["to_s"] == pytest.approx(0.005)


def test_an_arm_dropped_as_lost_holds_its_joints_without_its_share_until_it_is_back_in(transport):
    """A module that was stuck (SIGSTOP) and runs again: the coordinator has dropped it and
    put its share on the others. Its grasp hold would push with its old F_s on top of
    theirs; it holds its joints instead, as the driver's brake did, and answers at once."""
    core, q, v = _carrying(transport)
    assert core.pending is not None  # waiting for command(2), which will not come
    res = core.on_group(GroupNotice(3 * DT, "lost", False, "lost: its stamps stopped"))
    assert res.mode == "hold" and res.reason == DROPPED and core.pending is None
    assert not core.can_hold_grasp()
    res = core.on_joint_state(4 * DT, q + 0.01, v)  # lockstep: not waited for
    assert res is not None and res.mode == "hold" and res.reason == DROPPED
    assert core.grasp_holds == []  # never the grasp hold with the old share
    # Back in the group (it asked to join again): commands are waited for and used again.
    core.on_group(GroupNotice(5 * DT, "cooperative", False, ""))
    assert core.on_joint_state(5 * DT, q, v) is None
    assert core.on_command(4 * DT, np.zeros(6), F_S).mode == "cooperative"


def test_an_arm_not_grasping_or_without_a_share_holds_its_joints(transport):
    core, q, v = _carrying(transport)
    core.on_grasp_state(False)
    res = core.on_coordinator_lost()
    assert res.mode == "hold" and core.grasp_holds == []
    # No command ever (the start of a realtime run): the joint hold too.
    rt = _core(transport, lockstep=False, stale_after_s=0.01)
    assert [rt.on_joint_state(k * DT, q, v) for k in range(11)] == [None] * 11  # waits stale_after_s for it
    assert rt.on_joint_state(11 * DT, q, v).mode == "hold"


def test_realtime_stale_commands_hold_the_grasp_and_return(transport):
    core = _core(transport, lockstep=False, stale_after_s=0.005)
    q, v = initial_joint_positions(transport, "left"), np.zeros(7)
    core.on_command(0, np.zeros(6), F_S)
    modes = [core.on_joint_state(k * DT, q, v).mode for k in range(0, 10)]
    assert modes[:6] == ["cooperative"] * 6 and modes[6:] == ["grasp_hold"] * 4
    assert core.grasp_holds[-1]["reason"] == STALE
    core.on_command(9 * DT, np.zeros(6), F_S)
    assert core.on_joint_state(10 * DT, q, v).mode == "cooperative"
    assert core.grasp_holds[-1]["steps"] == 4 and core.grasp_holds[-1]["to_s"] == pytest.approx(0.010)


# ---------------------------------------------------------------------- the bridge
def test_the_bridge_limits_what_it_applies_hold_included(transport):
    driver = DriverStandIn(transport, watchdog_steps=5)
    q, v = initial_joint_positions(transport, "left"), np.zeros(7)
    d = driver.arms["left"]
    d.model.update(q, v)
    g = d.model.gravity_torque(q)
    driver.on_command("left", g + 20.0, 0)
    tau, _ = driver.torque("left", 1, q, v)
    np.testing.assert_array_equal(tau, g + 20.0)  # the first torque of the run passes
    v_moving = np.full(7, 0.5)  # the hold's damping asks for a large step at once
    prev = tau
    for k in range(2, 40):
        tau, what = driver.torque("left", k + 10, q, v_moving)
        assert what.startswith("hold")
        assert np.max(np.abs(tau - prev)) <= transport.fault_response.torque_slew_Nm + 1e-12
        prev = tau
    assert driver.summary()["left"]["slew_limited_steps"] > 10
    driver.on_command("left", g, 50)
    tau, what = driver.torque("left", 51, q, v)  # commands again: ramped from the hold's torque too
    assert what.startswith("command") and np.max(np.abs(tau - prev)) <= 1.0 + 1e-12


# ---------------------------------------------------------------------- the report
def test_the_report_counts_cut_steps_and_holds_per_arm(transport):
    from coord_bringup.direct_run import run

    _, report = run(transport, duration=0.3)
    assert report["torque_slew_Nm"] == 1.0
    assert report["slew_limited_steps"] == {"bridge": {"left": 0, "right": 0}, "arm_modules": {"left": 0, "right": 0}}
    assert report["grasp_holds"]["left"] == {"holds": 0, "steps": 0, "last": None}
    tight = load_scenario(scenario_path("two_arm_transport"), ["fault_response.torque_slew_Nm=0.005"])
    _, report = run(tight, duration=0.3)
    assert report["max_torque_step_Nm"] <= 0.005 + 1e-9
    assert all(n > 0 for n in report["slew_limited_steps"]["arm_modules"].values())
