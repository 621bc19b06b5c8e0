"""A lost arm (docs/modes.md, "A lost arm"): the step grouping forgets it and says how
far each source lags, the group drops it at once (status `lost`), and the coordinator
carries on without it, or holds the path while the lost arm still grasps the object
(its driver holds it where it is) or the rest cannot carry the load; the path resumes
when the lost arm lets go or joins again. The node hears of a lost arm module from the
liveliness of its contact_state, and exits when the driver stops."""

from __future__ import annotations

import time
from contextlib import nullcontext

import numpy as np
import pytest

from conftest import scenario_path
from coord_common.cell import initial_grasp_pose
from coord_common.config import load_scenario
from coord_common.modes import COOPERATIVE, JOINING, LOST, OUT
from coord_coordinator.coordinator import RESUME_RAMP_S, CoordinatorCore
from coord_coordinator.coordinator_law import coordinator_from_scenario
from coord_coordinator.sync import StepSync

DT = 1_000_000
STATIC = (
    "trajectory.waypoints=[{time: 0.0, position: [0.0, -0.15, 0.45], rpy: [0.0, 0.0, 0.0]},"
    " {time: 1.0, position: [0.0, -0.15, 0.45], rpy: [0.0, 0.0, 0.0]}]"
)


# ---------------------------------------------------------------------- the step grouping
def test_a_forgotten_source_is_not_waited_for_and_its_lag_is_measured():
    s = StepSync(tolerance_ns=DT // 2)
    for k in range(3):
        s.add("left", k * DT, f"L{k}", needed=True)
        s.add("right", k * DT, f"R{k}", needed=True)
        assert s.next_step(["left", "right"])["left"] == (k * DT, f"L{k}")
    s.add("left", 3 * DT, "L3", needed=True)  # its last state: the module dies
    for k in range(3, 10):
        s.add("right", k * DT, f"R{k}", needed=True)
    assert s.next_step(["left", "right"])["right"] == (3 * DT, "R3")  # the last step both have
    assert s.lag_ns(["left", "right"]) == {"left": 6 * DT, "right": 0}
    assert s.lag_ns(["right"]) == {}  # alone: nothing to compare with
    s.forget("left")
    assert s.next_step(["left", "right"]) is None  # still needed: waited for, its states gone
    assert s.next_step(["right"]) == {"right": (9 * DT, "R9")}  # no longer needed: the newest, at once
    assert s.dropped == {"right": 5}
    assert s.lag_ns(["front", "right"]) == {"front": 9 * DT, "right": 0}  # never heard of: from the start


# ---------------------------------------------------------------------- the core
def _core(*overrides, lost_after_steps=5, stall_after_steps=0, scenario="two_arm_transport"):
    scn = load_scenario(scenario_path(scenario), list(overrides))
    core = CoordinatorCore(scn, lost_after_steps=lost_after_steps, stall_after_steps=stall_after_steps)
    for a in scn.arm_names:
        core.on_capacity(a, np.full(6, 200.0))
    return scn, core


def _feed(core, scn, arms, steps):
    X = {a: initial_grasp_pose(scn, a) for a in scn.arm_names}
    out = None
    for k in steps:
        for a in arms:
            out = core.on_contact(a, k * DT, X[a], np.zeros(6)) or out
    return out


def test_a_member_whose_stamps_stop_is_lost_and_the_path_held_while_it_still_grasps():
    scn, core = _core()
    _feed(core, scn, ["left", "right"], range(0, 100))
    assert core.members == ["left", "right"] and core.path.running
    _feed(core, scn, ["right"], range(100, 105))  # left stopped at 99: a lag of 5 steps is not yet lost
    assert core.group.status["left"] == COOPERATIVE and core.last_stamp == 99 * DT
    out = _feed(core, scn, ["right"], [105])
    assert core.group.status["left"] == LOST and core.members == ["right"]
    assert out is not None and out.psi.shape == (6,)  # computed at once for the rest, from right's newest
    assert core.last_stamp == 105 * DT and core.group.needed() == ["right"]
    line, held = core.fault_log
    assert "left lost at t = 0.099 s" in line and "lags the other members' by 6 steps" in line
    assert "holding the object where it is" in line and "left still grasps the object" in line
    assert core.path.mode == "hold" and core.lost["left"]["time"] == pytest.approx(0.099)
    assert "the path is held at t = 0.099 s, the nearest point of it to the object" in held  # at rest there
    status = core.group.group_status()
    assert status["left"]["status"] == LOST and status["left"]["note"].startswith("lost: ")
    assert status["right"]["note"].startswith("holding: the path stopped at t = 0.099 s")
    # Held: x_d stands at X(0.099) with zero velocity and acceleration, however the run goes on.
    law = core.law
    q, v = law.desired_state(0.099)
    _feed(core, scn, ["right"], range(106, 400))
    assert core._last_t == pytest.approx(0.099) and core._last_run_t == pytest.approx(0.399)
    a_hold, e, ed = law.desired_acceleration(0.099, q, v, (0.0, 0.0))
    assert np.allclose(e, 0.0) and np.allclose(ed, law.desired_state(0.099)[1][:6])  # xd_d = 0
    # The lost arm lets go: the path resumes from rest, at full rate RESUME_RAMP_S later.
    core.on_grasp_state("left", False)
    _feed(core, scn, ["right"], [400])
    assert core.path.mode == "ramp" and "the path resumes at t = 0.400 s from t = 0.099 s" in core.fault_log[-1]
    assert "holding" not in core.group.group_status()["right"]["note"]
    _feed(core, scn, ["right"], range(401, 401 + int(RESUME_RAMP_S * 1000) + 2))
    assert core.path.mode == "run" and core._last_t == pytest.approx(core._last_run_t - 0.301 - 0.5 * RESUME_RAMP_S)


def test_after_a_stall_of_every_member_the_first_one_back_does_not_get_the_others_lost():
    scn, core = _core(lost_after_steps=3)
    _feed(core, scn, ["left", "right"], range(0, 100))
    # Every module silent for 4 steps (a DDS stall held them all up), then left's state comes first:
    # by stamps right lags 5 steps (lost_after_steps 3), but left has sent one state since right's last.
    _feed(core, scn, ["left"], [104])
    assert core.group.status["right"] == COOPERATIVE
    _feed(core, scn, ["right"], [104])
    _feed(core, scn, ["left", "right"], range(105, 130))
    assert core.members == ["left", "right"] and not core.lost
    # One that stays silent is still lost, once the others have sent as many states as the bound has steps.
    _feed(core, scn, ["left"], range(130, 133))
    assert core.group.status["right"] == COOPERATIVE
    _feed(core, scn, ["left"], [133])
    assert core.group.status["right"] == LOST and "lags the other members' by 4 steps" in core.fault_log[0]


def test_after_a_stall_of_every_member_the_first_one_back_does_not_get_the_others_stalled():
    scn, core = _core(lost_after_steps=250, stall_after_steps=3)
    _feed(core, scn, ["left", "right"], range(0, 100))
    _feed(core, scn, ["left"], [104])  # right 5 steps behind by stamps, one state of left's since its last
    assert not core.stalled
    _feed(core, scn, ["right"], [104])
    # No step for 5 steps, more than a stall: the path is held where the object is (it stood still:
    # where the path was at the last step), and resumes from rest.
    gap, held = core.fault_log[-2:]
    assert gap.startswith("no step from t = 0.099 s to t = 0.104 s (every member silent): the path is held")
    assert "the path is held at t = 0.099 s, the nearest point of it to the object" in held
    assert core.path.mode == "ramp" and core.path.at(0.104) == (pytest.approx(0.099), 0.0, 0.0)
    _feed(core, scn, ["left"], range(105, 108))
    assert not core.stalls
    _feed(core, scn, ["left"], [108])  # right silent while left sent 4 states: stalled
    assert core.stalled == {"right": 4 * DT} and "right stalled at t = 0.104 s" in core.fault_log[-1]


MOVING = (
    "trajectory.waypoints=[{time: 0.0, position: [0.0, -0.15, 0.45], rpy: [0.0, 0.0, 0.0]},"
    " {time: 1.0, position: [0.0, 0.15, 0.45], rpy: [0.0, 0.0, 0.0]}]"
)


def test_a_path_held_for_a_lost_arm_stands_where_the_object_went_on_to():
    """The loss is seen `lost_after_steps` after the last step computed; meanwhile the arms ran on
    their last commands and the object went on along the path. The path is held at the path time
    nearest the object then, not where the last step left it: pulling the box back (about 20 mm,
    realtime) against the lost arm's brake went into a growing oscillation and dropped it."""
    import pinocchio as pin

    scn, core = _core(MOVING, lost_after_steps=50)
    traj = core.law.trajectory

    def feed(arms, steps):
        for k in steps:
            d = traj.sample(k * 1e-3)
            X = pin.SE3(d.rotation, d.position)
            twist = np.concatenate([d.velocity, d.angular_velocity])  # no rotation: each grasp's too
            for a in arms:
                core.on_contact(a, k * DT, X * scn.object.grasp_in_root(scn.arms[a].grasp), twist)

    feed(["left", "right"], range(0, 401))
    feed(["right"], range(401, 452))  # left stopped at t = 0.4 s, moving at 0.55 m/s
    assert core.group.status["left"] == LOST and core.path.mode == "hold"
    assert "the path stopped at t = 0.400 s" in core.fault_log[0]
    assert "the path is held at t = 0.451 s, the nearest point of it to the object" in core.fault_log[1]
    assert core._last_t == pytest.approx(0.451)
    feed(["right"], range(452, 460))
    assert core._last_t == pytest.approx(0.451)  # held there


def test_a_lost_arm_that_lets_go_before_a_step_is_held_resumes_the_path_without_moving_the_hold():
    """The loss is decided with the states of one step and the first step held may come
    later (a coordinator running every n-th step): the lost arm may let go in between. The
    path then resumes from where it stood; there is no hold left to move."""
    scn, core = _core()
    _feed(core, scn, ["left", "right"], range(0, 150))
    core._lose("left", "stopped (test)")  # as _check_lost does, before any step is computed
    assert core.path.mode == "hold" and core._hold_from is not None
    core.on_grasp_state("left", False)  # the rest can carry it: its release resumes the path
    _feed(core, scn, ["right"], range(150, 152))
    assert core.path.mode == "ramp" and core._hold_from is None
    assert "the path resumes at t = 0.150 s" in core.fault_log[-1]


def test_the_rest_carry_on_when_the_path_is_at_rest_and_hold_when_they_cannot_carry_the_load():
    scn, core = _core(STATIC)  # (past FIRST_STATES_GRACE_S: stamps count from 0.1 s on)
    _feed(core, scn, ["left", "right"], range(0, 150))
    _feed(core, scn, ["right"], range(150, 156))
    assert core.group.status["left"] == LOST and core.path.running
    assert "right carries on along the path: without left" in core.fault_log[-1]
    scn, core = _core("modes.leave_utilization_max=0.05")
    _feed(core, scn, ["left", "right"], range(0, 150))
    _feed(core, scn, ["right"], range(150, 156))
    assert core.path.mode == "hold" and "right would need" in core.fault_log[-2]
    core.on_grasp_state("left", False)
    _feed(core, scn, ["right"], range(156, 170))
    assert core.path.mode == "hold"  # letting go changes nothing: the rest cannot carry it


def test_an_arm_with_no_capacity_left_is_said_so_not_given_an_absurd_percentage():
    scn, core = _core(STATIC)
    core.on_capacity("right", np.full(6, 1e-12))  # its torques at their limits
    _feed(core, scn, ["left", "right"], range(0, 150))
    _feed(core, scn, ["right"], range(150, 156))
    line = core.fault_log[0]
    assert core.path.mode == "hold" and "right would need more than 100 times the torque capacity" in line
    assert "as it reports almost none left (alpha 1e-12)" in line and "%" not in line.split("limit")[0]


def test_a_lost_liveliness_drops_the_arm_at_the_next_state_and_it_rejoins_only_by_asking():
    scn, core = _core(lost_after_steps=0)  # liveliness alone
    _feed(core, scn, ["left", "right"], range(0, 10))
    core.on_liveliness("left", False)  # before it was ever heard of: not a loss
    assert core.group.status["left"] == COOPERATIVE
    core.on_liveliness("left", True)
    core.on_liveliness("left", False)
    assert core.group.status["left"] == COOPERATIVE  # acted on at a later state (not at shutdown)...
    _feed(core, scn, ["right"], [10])
    assert core.group.status["left"] == COOPERATIVE  # ...once its stamps lag two steps
    _feed(core, scn, ["right"], [11])
    assert core.group.status["left"] == LOST and "lost liveliness" in core.lost["left"]["why"]
    # A module stopped for a while (SIGSTOP) loses its liveliness too, and sends again:
    # its own state is taken as life, whatever order the regained event comes in.
    scn2, core2 = _core(lost_after_steps=0)
    _feed(core2, scn2, ["left", "right"], range(0, 10))
    core2.on_liveliness("left", True)
    core2.on_liveliness("left", False)
    _feed(core2, scn2, ["right", "left"], [10])  # lockstep: its next state just after another's
    assert core2.group.status["left"] == COOPERATIVE and core2.lost == {}
    _feed(core, scn, ["right"], range(12, 50))  # the stamps alone never judge (lost_after_steps 0)
    ok, why = core.request_cooperative("left", True)
    assert not ok and "has not regained liveliness" in why
    core.on_liveliness("left", True)
    ok, why = core.request_cooperative("left", True)
    assert not ok and "no contact state from it since it was lost" in why
    _feed(core, scn, ["right"], [50, 51, 52])
    X = initial_grasp_pose(scn, "left")
    for k in (50, 51):  # back after a gap: its stamps are taken once they continue (docs/safety.md)
        with pytest.raises(ValueError, match="held until"):
            core.on_contact("left", k * DT, X, np.zeros(6))
    core.on_contact("left", 52 * DT, X, np.zeros(6))
    ok, why = core.request_cooperative("left", True)
    assert ok, why
    assert core.group.status["left"] == LOST  # applied at the next stamp
    _feed(core, scn, ["left", "right"], [53])
    assert core.group.status["left"] == JOINING and core.path.mode == "hold"
    _feed(core, scn, ["left", "right"], range(54, 54 + 302))
    assert core.group.status["left"] == COOPERATIVE and core.path.mode == "ramp"
    assert "left is back in the group" in core.fault_log[-1]


def test_a_lost_arm_outside_the_group_changes_no_members_and_a_leave_request_is_answered():
    scn, core = _core(lost_after_steps=0, scenario="handover")
    out_arm = next(a for a in scn.arm_names if core.group.status[a] == OUT)
    core.on_liveliness(out_arm, True)
    core.on_liveliness(out_arm, False)
    _feed(core, scn, [a for a in scn.arm_names if a != out_arm], [0])  # (a state of its own: alive)
    assert core.group.status[out_arm] == LOST and core.path.running
    assert "it was not in the group" in core.fault_log[-1]
    assert core.request_cooperative(out_arm, False) == (True, f"{out_arm}: already out of the group (lost)")



def test_a_path_held_over_a_gap_of_every_member_stands_where_the_object_went_on_to():
    """No step for 4 steps (every member silent), the object carried on along the path meanwhile
    (a driver without a watchdog keeps the last torques): the path is held where the object is,
    not pulled back to where the last step left it, and resumes from rest."""
    import pinocchio as pin

    scn, core = _core(MOVING, lost_after_steps=250, stall_after_steps=3)
    traj = core.law.trajectory
    for k in [*range(0, 400), 404]:
        d = traj.sample(k * 1e-3)
        X = pin.SE3(d.rotation, d.position)
        for a in ("left", "right"):
            core.on_contact(a, k * DT, X * scn.object.grasp_in_root(scn.arms[a].grasp), np.zeros(6))
    assert "no step from t = 0.399 s to t = 0.404 s" in core.fault_log[-2]
    assert "the path is held at t = 0.404 s, the nearest point of it to the object" in core.fault_log[-1]
    assert core.path.mode == "ramp" and core.path.at(0.404) == (pytest.approx(0.404), 0.0, 0.0)

def test_a_stalled_member_does_not_hold_the_steps_up_and_the_path_comes_to_rest_until_it_is_in_step():
    scn = load_scenario(scenario_path("two_arm_transport"), [])
    core = CoordinatorCore(scn, lost_after_steps=250, stall_after_steps=3)
    for a in scn.arm_names:
        core.on_capacity(a, np.full(6, 200.0))
    _feed(core, scn, ["left", "right"], range(0, 100))
    assert core.path.running and not core.stalled
    assert _feed(core, scn, ["right"], range(100, 103)) is None  # a lag of 3 steps: waited for
    out = _feed(core, scn, ["right"], [103])  # 4: left stalls, the step is formed without it
    assert out is not None and core.stalled == {"left": 4 * DT} and core.last_stamp == 103 * DT
    assert core.members == ["left", "right"] and out.f_s.shape == (12,)  # still a member: its share stays
    assert core.step_stamps == {"right": 103 * DT}  # no state of left's in the step: no command for it
    assert core.path.mode == "stop" and "left stalled at t = 0.099 s" in core.fault_log[-1]
    assert "the path comes to rest over 0.1 s" in core.fault_log[-1]
    share = out.f_s[[2, 8]]  # each arm's share of the weight (world z)
    assert share[0] == pytest.approx(share[1], rel=1e-6) and share[0] > 10.0
    _feed(core, scn, ["right"], range(104, 107))  # 7 steps (twice the bound): braked by now, its share goes
    assert "left stalled 7 steps at t = 0.105 s: its share goes to the others" in core.fault_log[-1]
    out = _feed(core, scn, ["right"], range(107, 260))
    assert core.path.mode == "hold" and core.path_time == pytest.approx(0.099 + 0.05, abs=1e-9)
    assert abs(out.f_s[2]) < 1e-3 and out.f_s[8] == pytest.approx(2 * share[1], rel=0.02)
    assert core.group.status["left"] == COOPERATIVE  # stalled 157 steps, not lost (250)
    X = {a: initial_grasp_pose(scn, a) for a in scn.arm_names}
    for k in range(260, 264):  # in step again (its first stamps after the gap held by the stamp check)
        with pytest.raises(ValueError, match="past the last accepted") if k < 262 else nullcontext():
            core.on_contact("left", k * DT, X["left"], np.zeros(6))
        core.on_contact("right", k * DT, X["right"], np.zeros(6))
    assert not core.stalled and core.path.mode == "ramp" and "no member stalls" in core.fault_log[-1]
    assert core.stalls == [{"arm": "left", "time": 0.099, "steps": 4, "to": 0.261, "shed": True}]
    out = _feed(core, scn, ["left", "right"], range(264, 520))  # its share back over 0.25 s
    assert out.f_s[2] == pytest.approx(out.f_s[8], rel=1e-6) and not core._stall_shares


def test_a_stall_keeps_the_run_time_on_the_first_arms_stamps_and_carries_its_state_on_only_a_while():
    """left first heard 50 steps after right (as a coordinator started mid-run hears them):
    its stamps are the time base, stalled or not; its state is carried on at its twist
    for twice the bound, then stands."""
    scn = load_scenario(scenario_path("two_arm_transport"), [])
    core = CoordinatorCore(scn, lost_after_steps=250, stall_after_steps=3)
    for a in scn.arm_names:
        core.on_capacity(a, np.full(6, 200.0))
    X = {a: initial_grasp_pose(scn, a) for a in scn.arm_names}
    twist = np.array([0.0, 0.1, 0.0, 0.0, 0.0, 0.0])  # left moving at 0.1 m/s along y
    for k in range(0, 201):
        core.on_contact("right", k * DT, X["right"], np.zeros(6))
        if k >= 50:
            core.on_contact("left", k * DT, X["left"], twist)
    assert core._last_run_t == pytest.approx(0.150)  # (200 - 50) steps of left's
    for k in range(201, 221):
        core.on_contact("right", k * DT, X["right"], np.zeros(6))
    assert "left" in core.stalled and core._last_run_t == pytest.approx(0.170)  # not right's 0.220
    predicted = core.contact_bounds["left"].predicted(220 * DT, 6 * DT)
    np.testing.assert_allclose(predicted[0].translation - X["left"].translation, [0.0, 0.1 * 0.006, 0.0], atol=1e-12)
    assert not np.any(predicted[1])  # standing after the 6 steps


def test_a_stalled_members_state_is_predicted_and_a_rigid_objects_state_taken_from_the_others():
    from coord_coordinator.estimation import ContactEstimator

    scn = load_scenario(scenario_path("two_arm_transport"), [])
    law = coordinator_from_scenario(scn)
    X = {a: initial_grasp_pose(scn, a) for a in scn.arm_names}
    moved = {**X, "left": X["left"].copy()}
    moved["left"].translation = moved["left"].translation + np.array([0.0, 0.05, 0.0])  # a stale guess
    est = ContactEstimator()
    both = est.estimate({a: (X[a], np.zeros(6)) for a in X}, ["left", "right"], law.model)
    guess = {a: (moved[a], np.zeros(6)) for a in X}
    q_right, _ = est.estimate(guess, ["left", "right"], law.model, predicted={"left"})
    q_mixed, _ = est.estimate(guess, ["left", "right"], law.model)
    np.testing.assert_allclose(q_right, both[0], atol=1e-12)  # the prediction does not move it
    assert abs(q_mixed[1] - both[0][1]) == pytest.approx(0.025, abs=1e-9)  # averaged in, it would


def test_lost_after_steps_is_checked():
    scn = load_scenario(scenario_path("two_arm_transport"))
    with pytest.raises(ValueError, match="lost_after_steps"):
        CoordinatorCore(scn, lost_after_steps=-1)


# ---------------------------------------------------------------------- the law on the path's time
def test_the_law_at_full_rate_is_the_law_on_the_run_time_bit_for_bit():
    scn = load_scenario(scenario_path("two_arm_transport"))
    law = coordinator_from_scenario(scn)
    for t in (0.3, 1.1, 3.7):
        q, v = law.desired_state(t)
        q = q.copy()
        q[:3] += 0.003
        v = v + 0.01
        a = law.compute(t, q, v)
        b = law.compute(t, q, v, rate=(1.0, 0.0))
        for x, y in zip((a.psi, a.f_s, a.error, a.error_rate), (b.psi, b.f_s, b.error, b.error_rate)):
            assert np.array_equal(x, y)
    # Held (r = 0): x_d stands still, so at x = x_d the commanded acceleration is the error feedback alone.
    q, v = law.desired_state(1.1)
    a, e, ed = law.desired_acceleration(1.1, q, np.zeros_like(v), (0.0, 0.0))
    assert np.allclose(e, 0.0) and np.allclose(ed, 0.0) and np.allclose(a, 0.0)


# ---------------------------------------------------------------------- the node
@pytest.fixture
def ros():
    import rclpy

    from coord_ros.node_main import make_executor

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    nodes = []
    ex = make_executor(ctx)
    yield ctx, ex, nodes
    for n in nodes:
        n.destroy_node()
    rclpy.shutdown(context=ctx)


def _spin(ex, until, timeout):
    end = time.monotonic() + timeout
    while not until() and time.monotonic() < end:
        ex.spin_once(timeout_sec=0.02)
    return until()


def test_the_node_hears_a_lost_publisher_and_exits_when_the_driver_stops(ros):
    import rclpy
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    from coord_coordinator.coordinator_node import CoordinatorNode
    from coord_ros.ros_io import CONTACT_STATE_QOS, CONTROL_QOS, contact_state_fill

    ctx, ex, nodes = ros
    params = [Parameter("scenario_file", value="two_arm_transport"), Parameter("driver_lost_s", value=0.5)]
    coord = CoordinatorNode(context=ctx, parameter_overrides=params)
    peer = rclpy.create_node("arm_module_left", context=ctx)
    nodes += [coord, peer]
    ex.add_node(coord)
    ex.add_node(peer)
    assert not _spin(ex, coord.finished.done, 1.0)  # the run has not started: nothing from the driver yet
    contact = peer.create_publisher(JointState, "left/contact_state", CONTACT_STATE_QOS)
    msg = JointState()
    contact_state_fill(msg, 0, initial_grasp_pose(coord.core.scenario, "left"), np.zeros(6))
    _spin(ex, lambda: contact.get_subscription_count() > 0, 5.0)
    contact.publish(msg)  # alive from its first message on (Fast DDS, seen here)
    assert _spin(ex, lambda: coord.core.alive["left"], 5.0)
    assert coord._clock_sub is None  # /clock is taken only once the contact states stop
    peer.destroy_publisher(contact)
    assert _spin(ex, lambda: coord.core.alive["left"] is False, 5.0)
    assert "left" in coord.core._gone  # acted on at the next contact state of any arm
    clock = peer.create_publisher(Clock, "/clock", CONTROL_QOS)
    for k in range(40):  # the driver's time goes on for 0.8 s: longer than driver_lost_s
        msg = Clock()
        msg.clock.nanosec = k * DT
        clock.publish(msg)
        _spin(ex, lambda: False, 0.02)
    assert not coord.finished.done() and coord._clock_sub is not None
    t0 = time.monotonic()
    assert _spin(ex, coord.finished.done, 5.0)
    assert 0.4 < time.monotonic() - t0 < 1.5


# ---------------------------------------------------------------------- the graph: an arm module killed mid-carry
def _kill_run(scenario, victim, kill_at, out, overrides, release_at=None):
    """Run the graph in process, removing `victim`'s arm module from the executor at step
    `kill_at` (as dead as a killed process: no callback of it runs again); at `release_at`,
    open its gripper (as an operator would). Returns the report, the nodes and the steps."""
    from std_srvs.srv import SetBool

    from coord_bringup.graph import run_in_process

    done = {}

    def during(nodes, executor):
        bridge = nodes["sim_bridge"]
        if "kill" not in done and bridge.k >= kill_at:
            executor.remove_node(nodes[f"arm_module_{victim}"])
            done["kill"] = bridge.k
        if release_at is not None and "release" not in done and bridge.k >= release_at:
            resp = bridge._on_grasp(victim, SetBool.Request(data=False), SetBool.Response())
            assert resp.success, resp.message
            done["release"] = bridge.k

    seen = {}
    report = run_in_process(
        scenario_path(scenario),
        overrides,
        str(out),
        timeout_s=600,
        # The dead module stays in the graph (removed, not destroyed): the bridge waits for it
        # lockstep_wait_limit_s once, then steps on without it. Not shorter: on a loaded machine
        # a live arm's late command would be stepped over, and it would lag and be lost too.
        inspect=seen.update,
        during=during,
    )
    return report, seen, done


def _deviation_from_the_path(out):
    """Per sample of the run's truth series (timeseries.csv): t, and the object's distance
    (m) and rotation (rad) from the coordinator's desired pose X(tau(t)): the series' error,
    which the evaluation takes from x_d as commanded (the commands' path_t)."""
    d = np.genfromtxt(out / "timeseries.csv", delimiter=",", names=True)
    e = np.column_stack([d["ex"], d["ey"], d["ez"]])
    er = np.column_stack([d["erx"], d["ery"], d["erz"]])
    return np.column_stack([d["t"], np.linalg.norm(e, axis=1), np.linalg.norm(er, axis=1)])


@pytest.mark.slow
def test_three_arms_lose_the_ur5e_mid_lift_hold_until_it_lets_go_then_carry_on(tmp_path):
    """three_arm_load_sharing, lockstep, the front arm's (UR5e's) module killed at t = 1.5 s,
    mid-lift. Its stamps stop: lost 6 steps later, dropped from the group. The two iiwa could
    carry the box (74 % of the right one's capacity), but the UR5e still grasps it and the
    bridge's watchdog holds it: the path is held. Its gripper opened at t = 2.0 s, the path
    resumes from rest, and the box follows it on to the end."""
    overrides = ["duration=3.0"]
    report, seen, done = _kill_run("three_arm_load_sharing", "front", 1500, tmp_path, overrides, release_at=2000)
    core = seen["coordinator"].core
    (lost,) = report["lost_arms"]
    assert lost["arm"] == "front" and lost["note"].startswith("lost: its newest contact state lags")
    assert 0.0 <= lost["time"] - done["kill"] * 1e-3 <= 0.01
    assert report["group_history"][-1]["members"] == ["left", "right"]
    assert report["path_holds"] and report["path_holds"][0]["note"].startswith("holding: the path stopped")
    assert [m for _, m, _ in core.path.changes] == ["hold", "ramp"]  # one hold, moved to where the box was
    assert core.path.mode == "run" and core.members == ["left", "right"]
    dev = _deviation_from_the_path(tmp_path)
    after = dev[dev[:, 0] >= done["kill"] * 1e-3]
    print(f"\nafter the kill: max deviation {after[:, 1].max() * 1e3:.2f} mm, at the end {after[-1, 1] * 1e3:.2f} mm")
    assert after[:, 1].max() < 0.010, after[:, 1].max()  # measured 7.3 mm (during the hold), 0.01 mm at the end
    assert after[-1, 1] < 0.001
    assert dev[dev[:, 0] < done["kill"] * 1e-3][:, 1].max() < 0.001


@pytest.mark.slow
def test_the_transport_losing_one_arm_holds_the_box_where_it_is(tmp_path):
    """two_arm_transport, lockstep, the left arm module killed at t = 0.6 s, lifting. The right
    arm alone would use 32 % of its capacity, but the left arm still grasps the box and its
    driver holds it: the path is held, the right arm stays in the group and holds the box
    (before: the coordinator stopped computing, both arms held, the box sagged 16-28 mm)."""
    overrides = ["duration=2.0"]
    report, seen, done = _kill_run("two_arm_transport", "left", 600, tmp_path, overrides)
    core = seen["coordinator"].core
    assert [a["arm"] for a in report["lost_arms"]] == ["left"]
    assert report["group_history"][-1]["members"] == ["right"]
    assert core.path.mode == "hold" and core.members == ["right"]
    assert core.group.group_status()["right"]["note"].startswith("holding: the path stopped at t = 0.60")
    dev = _deviation_from_the_path(tmp_path)
    after = dev[dev[:, 0] >= done["kill"] * 1e-3]
    print(f"\nafter the kill: max deviation {after[:, 1].max() * 1e3:.2f} mm, at the end {after[-1, 1] * 1e3:.2f} mm")
    assert after[:, 1].max() < 0.030, after[:, 1].max()  # held: measured 8.2 mm, 3.8 mm at the end
    assert seen["sim_bridge"].driver.summary()["right"]["watchdog_trips"] == 0  # commanded all along


def test_a_default_qos_subscriber_still_takes_the_contact_states(ros):
    """`ros2 topic echo` and a recorder subscribe with the default QoS (infinite lease): the
    liveliness publisher offers at least that, so they match and get every message."""
    import rclpy
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import JointState

    from coord_ros.ros_io import CONTACT_STATE_QOS

    ctx, ex, nodes = ros
    a, b = rclpy.create_node("arm_module_left", context=ctx), rclpy.create_node("echo", context=ctx)
    nodes += [a, b]
    ex.add_node(a)
    ex.add_node(b)
    got, incompatible = [], []
    from rclpy.event_handler import SubscriptionEventCallbacks

    b.create_subscription(
        JointState,
        "left/contact_state",
        lambda m: got.append(m),
        QoSProfile(depth=10),
        event_callbacks=SubscriptionEventCallbacks(incompatible_qos=incompatible.append),
    )
    pub = a.create_publisher(JointState, "left/contact_state", CONTACT_STATE_QOS)
    assert _spin(ex, lambda: pub.get_subscription_count() == 1, 5.0)
    for _ in range(3):
        pub.publish(JointState())
    assert _spin(ex, lambda: len(got) == 3, 5.0) and not incompatible


@pytest.mark.slow
def test_three_arms_losing_an_iiwa_the_rest_cannot_carry_hold_the_box(tmp_path):
    """three_arm_load_sharing, the left iiwa's module killed at t = 1.5 s: without it the UR5e
    would need 249 % of its capacity, so the path is held for good (no release resumes it)
    and the right iiwa and the UR5e stay in the group, holding the box where it is."""
    overrides = ["duration=3.0"]
    report, seen, done = _kill_run("three_arm_load_sharing", "left", 1500, tmp_path, overrides)
    core = seen["coordinator"].core
    assert [a["arm"] for a in report["lost_arms"]] == ["left"]
    assert core.members == ["right", "front"] and core.path.mode == "hold"
    assert "front would need" in core.lost["left"]["outcome"] and core._held_for == ("left", False)
    dev = _deviation_from_the_path(tmp_path)
    after = dev[dev[:, 0] >= done["kill"] * 1e-3]
    print(f"\nafter the kill: max deviation {after[:, 1].max() * 1e3:.2f} mm, at the end {after[-1, 1] * 1e3:.2f} mm")
    assert after[:, 1].max() < 0.015, after[:, 1].max()  # measured 8.9 mm, 1.9 mm at the end


@pytest.mark.slow
def test_a_killed_arm_module_process_is_lost_by_its_liveliness_and_every_node_exits_without_the_driver(tmp_path):
    """One process per node (lockstep transport, lost_after_steps 0: liveliness alone). The
    left arm module is killed (SIGKILL) at t = 0.6 s: its contact_state's lease runs out and
    the coordinator drops it within a second of wall time. Then the bridge is killed: the
    coordinator and the right arm module each exit, code 0, driver_lost_s (3 s) later."""
    import os
    import signal
    import subprocess

    from conftest import REPO

    plan = subprocess.run(
        ["python", "-m", "coord_bringup.graph", "plan", scenario_path("two_arm_transport"), "--out", str(tmp_path),
         "--no-record", "--set", "duration=3.0"],
        capture_output=True, text=True, check=True, cwd=REPO,
    ).stdout
    params = dict(line.split("=", 1) for line in plan.splitlines() if "=" in line)["params"]
    lib = os.path.join(REPO, "install", "lib")
    nodes = {
        "coordinator": ("coord_coordinator/coordinator", "-p", "lost_after_steps:=0"),
        "left": ("coord_arm_module/arm_module", "-r", "__node:=arm_module_left"),
        "right": ("coord_arm_module/arm_module", "-r", "__node:=arm_module_right"),
        "bridge": ("coord_sim_bridge/sim_bridge", "-p", "command_timeout_s:=0.05", "-p", "lockstep_wait_limit_s:=0.05"),
    }
    procs, logs = {}, {}
    try:
        for name, (exe, *args) in nodes.items():
            logs[name] = tmp_path / f"{name}.log"
            with open(logs[name], "w") as f:
                procs[name] = subprocess.Popen(
                    [os.path.join(lib, exe), "--ros-args", "--params-file", params, *args],
                    stdout=f, stderr=subprocess.STDOUT, start_new_session=True,
                )
        end = time.monotonic() + 120
        while "t = 0.60 s" not in logs["bridge"].read_text() and time.monotonic() < end:
            time.sleep(0.02)
        procs["left"].send_signal(signal.SIGKILL)
        killed = time.monotonic()
        while "left lost at" not in logs["coordinator"].read_text() and time.monotonic() < killed + 5:
            time.sleep(0.01)
        detected = time.monotonic() - killed
        log = logs["coordinator"].read_text()
        assert "left/contact_state: liveliness lost" in log and "lost liveliness (the arm module's process" in log
        assert "holding the object where it is" in log
        assert detected < 1.0, detected  # the 0.3 s lease; 0.29 s seen in a run by hand
        procs["bridge"].send_signal(signal.SIGKILL)
        assert procs["coordinator"].wait(timeout=15) == 0
        assert procs["right"].wait(timeout=15) == 0
        assert "driver lost: no /clock and no contact state for 3" in logs["coordinator"].read_text()
        assert "driver lost: no joint state for 3" in logs["right"].read_text()
    finally:
        for p in procs.values():
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()


@pytest.mark.slow
def test_an_arm_module_process_stopped_for_half_a_second_is_waited_for_in_lockstep(tmp_path):
    """SIGSTOP the left arm module's process for 0.5 s mid-carry, then SIGCONT (lockstep):
    its liveliness is lost meanwhile, but it is waited for (the bridge's
    lockstep_wait_limit_s, 2 s) and, sending again, it is not dropped, whatever order its
    next state and the liveliness event come in; the run is as an undisturbed one."""
    import signal

    from conftest import NodeProcesses
    from coord_bringup.graph import run_in_process

    scenario = scenario_path("two_arm_transport")
    overrides = ["duration=3.5"]
    processes = NodeProcesses(tmp_path, scenario, overrides)
    proc = processes.start("coord_arm_module.arm_node", "arm_left", "-r", "__node:=arm_module_left")
    state = {}

    def during(nodes, executor):
        if "stop" not in state and nodes["sim_bridge"].k >= 3000:
            proc.send_signal(signal.SIGSTOP)
            state["stop"], state["k"] = time.monotonic(), nodes["sim_bridge"].k
        elif "stop" in state and "cont" not in state and time.monotonic() > state["stop"] + 0.5:
            proc.send_signal(signal.SIGCONT)
            state["cont"] = nodes["sim_bridge"].k

    seen = {}
    with processes:
        report = run_in_process(
            scenario, overrides, str(tmp_path), timeout_s=600, during=during, inspect=seen.update,
            external=("arm_module_left",),
        )
    # The simulation waited for it (at most the step whose torque it had sent when stopped).
    assert state["cont"] <= state["k"] + 1, state
    assert "lost_arms" not in report and seen["coordinator"].core.lost == {}
    assert seen["sim_bridge"].missed_steps == 0 and report["missed_steps"] == 0
    print(f"\nmax position error {report['max_position_error_m'] * 1e3:.4f} mm")
    assert report["max_position_error_m"] < 1e-4  # as undisturbed (0.027 mm)
