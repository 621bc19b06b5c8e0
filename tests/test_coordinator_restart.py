"""A coordinator restarted mid-run (issue 15; docs/modes.md, "A coordinator restarted").
While no coordinator runs, each grasping arm module holds its grasp with the last F_s
and says, on its latched <arm>/path_time, the path time of the last command it used. A
coordinator that starts computes nothing until every arm of the group has said whether
it is idle (a fresh run: the path from 0) or holds (the path taken over there, at rest,
then resumed over RESUME_RAMP_S); it never starts while an arm says another coordinator
commands it."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import NodeProcesses, scenario_path, stop_node_at
from coord_common.cell import initial_grasp_pose
from coord_common.config import load_scenario
from coord_common.modes import PATH_COMMANDED, PATH_HELD, PATH_IDLE
from coord_coordinator.coordinator import RESUME_RAMP_S, CoordinatorCore

DT = 1_000_000


def _core():
    scn = load_scenario(scenario_path("two_arm_transport"), [])
    return scn, CoordinatorCore(scn, lost_after_steps=5, await_path_times=True)


def _feed(core, scn, steps, arms=("left", "right")):
    X = {a: initial_grasp_pose(scn, a) for a in scn.arm_names}
    outs = []
    for k in steps:
        out = None
        for a in arms:
            out = core.on_contact(a, k * DT, X[a], np.zeros(6)) or out
        outs.append(out)
    return outs


def test_a_fresh_start_waits_for_every_arms_path_time_then_starts_the_path_from_0():
    scn, core = _core()
    assert _feed(core, scn, [0]) == [None] and core.start_blocked() == "no path_time from left, right yet"
    assert core.on_path_time("left", PATH_IDLE, 0, 0.0) is None
    out = core.on_path_time("right", PATH_IDLE, 0, 0.0)  # the waiting step is computed now
    assert out is not None and core.started and core.resumed is None and core.last_stamp == 0
    assert _feed(core, scn, range(1, 1200))[-1] is not None
    assert core.path.running and core.path_time == pytest.approx(1.199)
    # Once started, what the arms say changes nothing.
    core.on_path_time("left", PATH_HELD, 5 * DT, 0.005)
    _feed(core, scn, [1200])
    assert core.path.running and core.path_time == pytest.approx(1.2)


def test_a_restart_takes_the_path_over_where_the_arms_hold_it_at_rest_and_resumes_it():
    scn, core = _core()
    core.on_path_time("left", PATH_HELD, 2_999 * DT, 2.999)
    core.on_path_time("right", PATH_HELD, 3_000 * DT, 3.000)
    # Its own run starts at its first state (stamps may start anywhere): 4.2 s into the cell's run.
    outs = _feed(core, scn, range(4_200, 4_200 + 1))
    assert outs[0] is not None and core.resumed == {"path_time": 2.999, "arms": ["left", "right"], "time": 0.0}
    assert "started mid-run: the path stands at t = 2.999 s of the path" in core.notices[0]
    # x_d starts at rest at X(2.999): the first step's path time and rate.
    assert core.path_time == pytest.approx(2.999) and core.path.at(0.0)[1:] == (0.0, 0.0)
    _feed(core, scn, range(4_201, 4_200 + int(RESUME_RAMP_S * 1000) + 2))
    # After the ramp: at full rate, half the ramp behind the run's clock.
    assert core.path.mode == "run"
    assert core.path_time == pytest.approx(2.999 + core._last_run_t - 0.5 * RESUME_RAMP_S)


def test_no_start_while_an_arm_is_commanded_by_another_coordinator():
    scn, core = _core()
    core.on_path_time("left", PATH_HELD, 0, 1.5)
    core.on_path_time("right", PATH_COMMANDED, 0, 0.0)
    assert _feed(core, scn, range(0, 50)) == [None] * 50 and not core.started
    assert "right says another coordinator commands it" in core.start_blocked()
    out = core.on_path_time("right", PATH_HELD, 0, 1.5)  # it noticed the loss: the newest complete step
    assert out is not None and core.resumed["path_time"] == 1.5 and core.last_stamp == 49 * DT


def test_an_arm_heard_of_later_is_not_lost_while_it_catches_up_but_one_that_stops_is():
    """A coordinator started mid-run: right's topic matched 28 steps after left's (seen with
    a SIGKILLed coordinator replaced by a new process); its states then come at a rate of
    their own until they catch up. Lost by its stamps only when it sends nothing while
    the others move on by lost_after_steps."""
    scn, core = _core()
    for a in ("left", "right"):
        core.on_path_time(a, PATH_HELD, 0, 3.0)
    X = {a: initial_grasp_pose(scn, a) for a in scn.arm_names}
    for k in range(100, 128):
        core.on_contact("left", k * DT, X["left"], np.zeros(6))
    for k in range(100, 160):  # right catches up two states for each of left's
        core.on_contact("right", k * DT, X["right"], np.zeros(6))
        if k % 2:
            core.on_contact("left", (128 + (k - 100) // 2) * DT, X["left"], np.zeros(6))
    assert core.lost == {} and core.members == ["left", "right"] and core.started
    for k in range(158, 228):  # right (at 159) stops: not judged in its first 0.1 s (left at 127 then)
        core.on_contact("left", k * DT, X["left"], np.zeros(6))
    assert core.lost == {}
    core.on_contact("left", 228 * DT, X["left"], np.zeros(6))  # then lost: it lags, and sent nothing
    assert list(core.lost) == ["right"] and "lags the other members' by 69 steps" in core.lost["right"]["why"]


def test_before_its_first_step_a_start_mid_run_judges_no_heard_arm_by_its_stamps():
    """A SIGKILL restart under load: right's first state came, then none for 101 steps
    while left's backlog was taken (the gate still closed): not a reason to drop it."""
    scn, core = _core()
    X = {a: initial_grasp_pose(scn, a) for a in scn.arms}
    for k in range(0, 100):
        core.on_contact("left", k * DT, X["left"], np.zeros(6))
    core.on_contact("right", 100 * DT, X["right"], np.zeros(6))
    for k in range(100, 300):  # (StepSync keeps 256 pending: left's state of step 100 stays)
        core.on_contact("left", k * DT, X["left"], np.zeros(6))
    assert core.lost == {} and core.last_stamp is None
    core.on_path_time("left", PATH_HELD, 0, 3.0)
    assert core.on_path_time("right", PATH_HELD, 0, 3.0) is not None  # its step at 100
    assert core.members == ["left", "right"] and core.last_stamp == 100 * DT


def test_a_path_time_is_checked():
    _, core = _core()
    with pytest.raises(ValueError, match="unknown arm"):
        core.on_path_time("middle", PATH_IDLE, 0, 0.0)
    with pytest.raises(ValueError, match="state 'running'"):
        core.on_path_time("left", "running", 0, 0.0)
    with pytest.raises(ValueError, match="not a finite time"):
        core.on_path_time("left", PATH_HELD, 0, float("nan"))


# ---------------------------------------------------------------------- through the graph
KILL_AT = 3000  # t = 3.0 s: mid-carry, the object moving sideways at about 0.15 m/s
DOWN_STEPS = 1000  # 1 s of the run without a coordinator
DURATION = 6.0


@pytest.mark.slow
def test_a_coordinator_restarted_after_1_s_resumes_the_carry_without_a_jump(tmp_path, capfd):
    from rclpy.parameter import Parameter
    from test_faults_arm_graph import _applied_torque_steps, _object_path

    from coord_bringup.graph import node_parameters, parameters_of, run_in_process
    from coord_coordinator.coordinator_node import CoordinatorNode

    scenario = scenario_path("two_arm_transport")
    overrides = [f"duration={DURATION}"]
    params = node_parameters(scenario, overrides, str(tmp_path), "lockstep")
    stop, state = stop_node_at("coordinator", KILL_AT)

    def during(nodes, executor):
        stop(nodes, executor)
        if "k" in state and "restarted" not in state and nodes["sim_bridge"].k >= state["k"] + DOWN_STEPS:
            p = [Parameter(n, value=v) for n, v in parameters_of(params, "coordinator").items()]
            node = CoordinatorNode(parameter_overrides=p, context=nodes["sim_bridge"].context)
            nodes["coordinator"] = node
            executor.add_node(node)
            state["restarted"] = nodes["sim_bridge"].k

    seen = {}
    report = run_in_process(scenario, overrides, str(tmp_path), timeout_s=600, during=during, inspect=seen.update)
    k_kill, k_back = state["k"], state["restarted"]
    core = seen["coordinator"].core
    bridge = seen["sim_bridge"]
    # The new coordinator took the path over where the arms held it: the kill's path time.
    assert core.resumed["arms"] == ["left", "right"]
    assert abs(core.resumed["path_time"] - k_kill * 1e-3) < 0.01, core.resumed
    assert core.path.mode == "run" and core.path_time > core.resumed["path_time"] + 0.5  # and it went on
    assert bridge.missed_steps == 0
    for arm in ("left", "right"):
        arm_core = seen[f"arm_module_{arm}"].core
        (hold,) = arm_core.grasp_holds  # the grasp held from the kill to the first new command
        assert hold["to_s"] is not None and k_back * 1e-3 <= hold["to_s"] < k_back * 1e-3 + 0.5, hold
        assert arm_core.coordinator_alive and arm_core.mode == "cooperative"
        assert bridge.driver.summary()[arm]["watchdog_trips"] == 0
    err = capfd.readouterr().err
    assert "started mid-run: the path stands at t = 2.9" in err
    # The object: within 5 mm of x_d as commanded all along (held during the outage, then resumed).
    worst = report["verdict"]["checks"]["max_position_error_m"]["measured"]
    assert report["path_delay_s"] > 0.9
    k, p = _object_path(tmp_path / "bag")
    at_kill = p[k == k_kill][0]
    down = (k >= k_kill) & (k <= k_back)
    held = np.linalg.norm(p[down] - at_kill, axis=1).max()
    print(
        f"\nkill at step {k_kill}, restart at {k_back}: resumed from path time {core.resumed['path_time']:.3f} s; "
        f"max deviation while down {held * 1e3:.2f} mm; max position error of the run {worst * 1e3:.2f} mm; "
        f"path delay at the end {report['path_delay_s']:.3f} s"
    )
    assert held < 0.005 and worst < 0.005
    for arm in ("left", "right"):  # no applied torque step above the slew limit (the first of the run aside)
        ks, steps = _applied_torque_steps(tmp_path / "bag", arm)
        after = ks > k_back
        print(f"{arm}: largest applied torque step after the restart {steps[after].max():.3f} N*m")
        assert steps[ks > 1].max() <= bridge.scenario.fault_response.torque_slew_Nm + 1e-9


@pytest.mark.slow
def test_a_coordinator_process_killed_with_sigkill_and_started_again_resumes_the_carry(tmp_path):
    """The same with the coordinator in processes of its own: SIGKILL (no goodbye: the dead
    one's endpoints stay in the graph view for DDS's participant lease), a new process
    launched 1 s of the run later. Its start-up takes a second or two of wall time while the
    grasps hold and the simulation runs on (the arms do not wait for an absent coordinator):
    the run goes at most at real time, as a robot does, so it is long enough for it to come
    up under load (unpaced, 10 s of the run once passed in 4.9 s, before it was up)."""
    import signal
    import time

    from test_faults_arm_graph import _applied_torque_steps, _object_path

    from coord_bringup.graph import run_in_process

    scenario = scenario_path("two_arm_transport")
    overrides = ["duration=10.0"]
    processes = NodeProcesses(tmp_path, scenario, overrides)
    first = processes.start("coord_coordinator.coordinator_node", "coordinator_1")
    state = {}

    def during(nodes, executor):
        bridge = nodes["sim_bridge"]
        k = bridge.k
        wall0 = state.setdefault("wall0", time.monotonic() - k * bridge.scenario.dt)
        ahead = wall0 + k * bridge.scenario.dt - time.monotonic()
        if ahead > 0:  # at most real time
            time.sleep(ahead)
        if "killed" not in state and k >= KILL_AT:
            first.send_signal(signal.SIGKILL)
            state["killed"] = k
        elif "killed" in state and "restarted" not in state and k >= state["killed"] + DOWN_STEPS:
            processes.start("coord_coordinator.coordinator_node", "coordinator_2")
            state["restarted"] = k

    seen = {}
    with processes:
        report = run_in_process(
            scenario, overrides, str(tmp_path), timeout_s=600, during=during, inspect=seen.update,
            external=("coordinator",),
        )
    log = (tmp_path / "coordinator_2.log").read_text()
    assert "started mid-run: the path stands at t = 2.9" in log or "started mid-run: the path stands at t = 3.0" in log
    k_kill = state["killed"]
    bridge = seen["sim_bridge"]
    assert bridge.missed_steps == 0
    back = []
    for arm in ("left", "right"):
        arm_core = seen[f"arm_module_{arm}"].core
        (hold,) = arm_core.grasp_holds
        assert hold["to_s"] is not None and arm_core.mode == "cooperative", hold
        back.append(round(hold["to_s"] * 1000))
    k_back = max(back)  # the new coordinator's first commands
    k, p = _object_path(tmp_path / "bag")
    at_kill = p[k == k_kill][0]
    down = (k >= k_kill) & (k <= k_back)
    held = np.linalg.norm(p[down] - at_kill, axis=1).max()
    worst = report["verdict"]["checks"]["max_position_error_m"]["measured"]
    print(
        f"\nSIGKILL at step {k_kill}, new process launched at {state['restarted']}, commanding from {k_back}: "
        f"max deviation while down {held * 1e3:.2f} mm; "
        f"max position error of the run {worst * 1e3:.2f} mm; path delay {report.get('path_delay_s')} s"
    )
    assert held < 0.005 and worst < 0.005 and report["path_delay_s"] > 0.9
    for arm in ("left", "right"):
        ks, steps = _applied_torque_steps(tmp_path / "bag", arm)
        assert steps[ks > 1].max() <= bridge.scenario.fault_response.torque_slew_Nm + 1e-9
