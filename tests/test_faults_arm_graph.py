"""Issue 15 through the real graph (real nodes, real DDS, real PyBullet): the
coordinator dies mid-carry of the two-arm transport. The arm modules stop waiting,
hold their grasps with the last F_s, and the object stays carried; no applied torque
steps by more than the slew limit (docs/safety.md)."""

from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest

from conftest import NodeProcesses, scenario_path, stop_node_at
from coord_arm_module.arm_module import COORDINATOR_LOST
from coord_bringup.graph import run_in_process
from coord_ros.bag import read_bag
from coord_ros.cdr import JointStateDecoder

pytestmark = pytest.mark.slow

KILL_AT = 3000  # t = 3.0 s: mid-carry, the object moving sideways at about 0.15 m/s
DURATION = 4.5


def _object_path(bag):
    """(step, position) of the object, every step, from the truth the bridge recorded."""
    msgs = list(read_bag(bag, ["/object/odom_truth"]))
    k = np.array([m.log_time_ns // 1_000_000 for m in msgs])
    p = np.array([[m.msg.pose.pose.position.x, m.msg.pose.pose.position.y, m.msg.pose.pose.position.z] for m in msgs])
    return k, p


def _applied_torque_steps(bag, arm):
    """(step, largest one-step change of any joint's applied torque), from the bridge's joint_states."""
    dec = JointStateDecoder()
    rows = [(m.log_time_ns // 1_000_000, dec.decode(m.msg)[5]) for m in read_bag(bag, [f"/{arm}/joint_states"], "raw")]
    k = np.array([r[0] for r in rows])
    tau = np.array([r[1] for r in rows])
    return k[1:], np.max(np.abs(np.diff(tau, axis=0)), axis=1)


def test_a_dead_coordinator_leaves_the_object_carried_by_the_grasp_holds(tmp_path, capfd):
    during, killed = stop_node_at("coordinator", KILL_AT)
    seen = {}
    report = run_in_process(
        scenario_path("two_arm_transport"),
        [f"duration={DURATION}"],
        str(tmp_path),
        timeout_s=400,
        during=during,
        inspect=seen.update,
    )
    k_kill = killed["k"]
    bridge = seen["sim_bridge"]
    slew = bridge.scenario.fault_response.torque_slew_Nm
    # Lockstep stopped waiting at once: no step was taken without every arm's command, no watchdog hold.
    assert bridge.missed_steps == 0
    for arm in ("left", "right"):
        core = seen[f"arm_module_{arm}"].core
        assert core.coordinator_alive is False
        (hold,) = core.grasp_holds
        assert hold["reason"] == COORDINATOR_LOST and hold["to_s"] is None
        assert abs(hold["from_s"] - k_kill * 1e-3) < 0.02  # within a few steps of the kill
        assert hold["steps"] >= (DURATION * 1000 - k_kill) - 20
        assert bridge.driver.summary()[arm]["watchdog_trips"] == 0
        assert report["grasp_holds"][arm]["holds"] == 1
        assert report["grasp_holds"][arm]["last"]["reason"] == COORDINATOR_LOST
    err = capfd.readouterr().err
    assert err.count("coordinator lost") >= 2 and "holding the grasp" in err
    # The object: carried where it was when the coordinator died.
    bag = tmp_path / "bag"
    k, p = _object_path(bag)
    at_kill = p[k == k_kill][0]
    after = k >= k_kill
    dev = np.linalg.norm(p[after] - at_kill, axis=1)
    sag = at_kill[2] - p[after, 2].min()
    end = np.linalg.norm(p[-1] - at_kill)
    print(
        f"\nkill at step {k_kill}: max deviation {dev.max() * 1e3:.2f} mm, sag {sag * 1e3:.2f} mm, "
        f"end {end * 1e3:.2f} mm from where it was"
    )
    # No torque step above the slew limit, before or after the kill (the first torque of the run aside).
    for arm in ("left", "right"):
        ks, steps = _applied_torque_steps(bag, arm)
        i = int(np.argmax(steps[ks > 1]))
        print(
            f"{arm}: largest applied torque step {steps[ks > 1].max():.3f} N*m at step {ks[ks > 1][i]}; "
            f"after the kill {steps[ks > k_kill].max():.3f} N*m; "
            f"slew-limited steps: arm module {report['slew_limited_steps']['arm_modules'][arm]}, "
            f"bridge {report['slew_limited_steps']['bridge'][arm]}"
        )
        assert steps[ks > 1].max() <= slew + 1e-9
    assert dev.max() < 0.010, dev.max()


def test_a_coordinator_killed_with_sigkill_is_seen_by_liveliness_and_the_grasps_are_held(tmp_path):
    """The coordinator in a process of its own, killed with SIGKILL mid-carry: no goodbye
    reaches the graph, its publisher stays in the graph view; the arm modules learn of it
    from DDS liveliness (lease 0.3 s), stop waiting, and hold their grasps."""
    scenario = scenario_path("two_arm_transport")
    overrides = [f"duration={DURATION}"]
    processes = NodeProcesses(tmp_path, scenario, overrides)
    proc = processes.start("coord_coordinator.coordinator_node", "coordinator")
    killed, lost = {}, {}

    def during(nodes, executor):
        if not killed:
            for arm in ("left", "right"):  # note when each arm module hears of the loss (wall time)
                w = nodes[f"arm_module_{arm}"].coordinator
                if not hasattr(w, "_test_wrapped"):
                    w._test_wrapped, inner = True, w._on_lost

                    def noted(how, arm=arm, inner=inner):
                        lost.setdefault(arm, (time.monotonic(), how))
                        inner(how)

                    w._on_lost = noted
            if nodes["sim_bridge"].k >= KILL_AT:
                os.kill(proc.pid, signal.SIGKILL)
                killed["k"], killed["t"] = nodes["sim_bridge"].k, time.monotonic()

    seen = {}
    with processes:
        report = run_in_process(
            scenario,
            overrides,
            str(tmp_path),
            timeout_s=400,
            during=during,
            inspect=seen.update,
            external=("coordinator",),
        )
    for arm in ("left", "right"):
        t, how = lost[arm]
        print(f"\n{arm}: coordinator lost ({how}) {t - killed['t']:.3f} s after SIGKILL")
        assert how == "liveliness lost" and 0.1 < t - killed["t"] < 2.0
        (hold,) = seen[f"arm_module_{arm}"].core.grasp_holds
        assert hold["reason"] == COORDINATOR_LOST and hold["to_s"] is None
        assert report["grasp_holds"][arm]["holds"] == 1
    k, p = _object_path(tmp_path / "bag")
    at_kill = p[k == killed["k"]][0]
    dev = np.linalg.norm(p[k >= killed["k"]] - at_kill, axis=1)
    missed = seen["sim_bridge"].missed_steps
    print(f"max deviation after the kill {dev.max() * 1e3:.2f} mm; bridge missed steps {missed}")
    assert dev.max() < 0.010
    for arm in ("left", "right"):
        ks, steps = _applied_torque_steps(tmp_path / "bag", arm)
        assert steps[ks > 1].max() <= seen["sim_bridge"].scenario.fault_response.torque_slew_Nm + 1e-9


def test_a_busy_coordinator_is_waited_for_in_lockstep(tmp_path):
    """A coordinator that stops for a second (a busy machine), then goes on: lockstep
    waits for it instead of expiring the wait (before: 0.2 s, then the joint hold), so
    the run is the undisturbed run, bit for bit."""
    stall = {}

    def during(nodes, executor):
        if not stall and nodes["sim_bridge"].k >= 1000:
            executor.remove_node(nodes["coordinator"])  # it runs nothing for a while
            stall["t"], stall["k"] = time.monotonic(), nodes["sim_bridge"].k
        elif stall.get("t") and time.monotonic() > stall["t"] + 1.0:
            executor.add_node(nodes["coordinator"])
            stall["t"] = None
            stall["stepped"] = nodes["sim_bridge"].k - stall["k"]

    seen = {}
    extra = {"sim_bridge": {"command_timeout_s": 5.0}}  # the bridge's own lockstep timeout out of the way
    overrides = ["duration=1.5"]
    run_in_process(
        scenario_path("two_arm_transport"),
        overrides,
        str(tmp_path / "stalled"),
        extra=extra,
        during=during,
        inspect=seen.update,
        timeout_s=300,
    )
    assert stall["stepped"] <= 2  # the graph waited (a step may already have been under way)
    for arm in ("left", "right"):
        core = seen[f"arm_module_{arm}"].core
        assert core.hold_steps == {} and core.grasp_holds == [] and core.coordinator_alive
    assert seen["sim_bridge"].missed_steps == 0
    run_in_process(scenario_path("two_arm_transport"), overrides, str(tmp_path / "plain"), extra=extra, timeout_s=300)
    a = np.loadtxt(tmp_path / "stalled" / "timeseries.csv", delimiter=",", skiprows=1)
    b = np.loadtxt(tmp_path / "plain" / "timeseries.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(a, b)


def test_in_realtime_a_dead_coordinators_stale_commands_end_in_the_grasp_hold(tmp_path):
    """Realtime: the arm modules notice the silence after `stale_after_s` (0.05 s), having
    applied the last command meanwhile, then hold their grasps: the object comes to rest
    and stays carried, and no applied torque steps by more than the slew limit."""
    from coord_arm_module.arm_module import STALE

    during, killed = stop_node_at("coordinator", KILL_AT)
    seen = {}
    report = run_in_process(
        scenario_path("two_arm_transport"),
        [f"duration={DURATION}"],
        str(tmp_path),
        timing="realtime",
        timeout_s=300,
        during=during,
        inspect=seen.update,
    )
    for arm in ("left", "right"):
        hold = seen[f"arm_module_{arm}"].core.grasp_holds[-1]  # a loaded machine may have stalled before
        assert hold["reason"] == STALE and hold["to_s"] is None
        assert 0.0 <= hold["from_s"] - killed["k"] * 1e-3 < 0.2
        assert report["grasp_holds"][arm]["last"]["reason"] == STALE
    k, p = _object_path(tmp_path / "bag")
    at_kill = p[np.argmin(np.abs(k - killed["k"]))]
    dev = np.linalg.norm(p[k >= killed["k"]] - at_kill, axis=1)
    print(f"\nrealtime: max deviation after the kill {dev.max() * 1e3:.2f} mm, at the end {dev[-1] * 1e3:.2f} mm")
    assert dev.max() < 0.030  # 12.1 mm measured: 0.05 s on the last commands, then the stop
    slew = seen["sim_bridge"].scenario.fault_response.torque_slew_Nm
    for arm in ("left", "right"):
        ks, steps = _applied_torque_steps(tmp_path / "bag", arm)
        assert steps[ks > 1].max() <= slew + 1e-9
