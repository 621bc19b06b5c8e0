"""A node that dies mid-run does not end a scripts/launch_graph.sh run (issue 15, faults):
the control graph handles it, the run goes on to the bridge's end, and the report says
which node died and when. Real nodes over real DDS on PyBullet, each in a process of its
own, the default parameters of the launch (docs/modes.md "A lost arm").

The helpers here also serve tests/test_outcomes.py (the transport's killed arm module)."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import time
from dataclasses import dataclass

import numpy as np
import pytest

from conftest import REPO, scenario_path

LAUNCH = os.path.join(REPO, "scripts", "launch_graph.sh")


@dataclass
class KilledRun:
    returncode: int
    stdout: str
    stderr: str
    after_kill_s: float  # wall time from the kill to the launch's exit


def processes_of(out) -> list[str]:
    ps = subprocess.run(["pgrep", "-a", "-f", str(out)], capture_output=True, text=True)
    return [line for line in ps.stdout.splitlines() if "pgrep" not in line]


def launch_and_kill(
    scenario: str, arm: str, progress: str, out, overrides=(), timeout=240, stop_s: float = 0.0, timing="lockstep"
) -> KilledRun:
    """Run `scenario` through launch_graph.sh and SIGKILL `arm`'s module process as soon as
    the bridge has logged its progress line `progress` (e.g. "t = 1.50 s"); with `stop_s`,
    SIGSTOP it for that long instead, then SIGCONT."""
    sets = [x for o in overrides for x in ("--set", o)]
    proc = subprocess.Popen(
        ["bash", LAUNCH, scenario_path(scenario), "--out", str(out), "--timing", timing, *sets],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        bridge_log = out / "logs" / "sim_bridge.log"
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not (bridge_log.exists() and progress in bridge_log.read_text()):
            time.sleep(0.05)
        assert progress in bridge_log.read_text()
        # This run's arm module alone: its params file is in this test's folder.
        mod = [p for p in processes_of(out / "params.yaml") if f"__node:=arm_module_{arm}" in p]
        assert len(mod) == 1, mod
        pid = int(mod[0].split()[0])
        os.kill(pid, signal.SIGSTOP if stop_s else signal.SIGKILL)
        t0 = time.monotonic()
        if stop_s:
            time.sleep(stop_s)
            os.kill(pid, signal.SIGCONT)
        stdout, stderr = proc.communicate(timeout=timeout)
        return KilledRun(proc.returncode, stdout, stderr, time.monotonic() - t0)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait()


def held_path_deviation(out, report: dict) -> np.ndarray:
    """Per /object/odom_truth sample of the bag: t, the object's distance (m) and rotation
    (rad) from where the coordinator wants it, X(τ(t)), the path held where the report's
    path_holds say it stopped (a hold that is not resumed)."""
    import pinocchio as pin

    from coord_common.path_clock import PathClock
    from coord_common.trajectory import SE3Trajectory
    from coord_eval.evaluate import scenario_of
    from coord_ros.bag import read_bag

    X = SE3Trajectory.from_waypoints(scenario_of(str(out)).waypoints)
    clock = PathClock()
    stops = [re.search(r"the path stopped at t = ([0-9.]+) s", h["note"]) for h in report["path_holds"]]
    holds = [float(m[1]) for m in stops if m]  # (a stall's note: the path came to rest, held after)
    rows = []
    for m in read_bag(out / "bag", ["/object/odom_truth"]):
        t = m.log_time_ns * 1e-9
        while holds and holds[0] <= t + 1e-12:
            clock.hold(holds.pop(0))
        want = X.sample(clock.at(t)[0])
        p, o = m.msg.pose.pose.position, m.msg.pose.pose.orientation
        R = pin.Quaternion(o.w, o.x, o.y, o.z).toRotationMatrix()
        rows.append((t, np.linalg.norm([p.x, p.y, p.z] - want.position), np.linalg.norm(pin.log3(R @ want.rotation.T))))
    return np.array(rows)


def applied_torque_steps(out, arms) -> dict[str, float]:
    """Each arm's largest one-step change of an applied joint torque (the effort of its
    joint_states in the bag), after the first torque (from rest, not slew-limited)."""
    from coord_ros.bag import read_bag
    from coord_ros.cdr import JointStateDecoder

    steps = {}
    for a in arms:
        dec = JointStateDecoder()
        tau = np.array([dec.decode(m.msg)[5] for m in read_bag(out / "bag", [f"/{a}/joint_states"], decode="raw")])
        steps[a] = float(np.abs(np.diff(tau[1:], axis=0)).max())
    return steps


def no_process_left(out) -> None:
    deadline = time.monotonic() + 5
    while processes_of(out) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert processes_of(out) == []


@pytest.mark.slow
def test_an_arm_module_killed_mid_lift_the_other_two_hold_the_box_and_the_run_goes_on(tmp_path):
    """three_arm_load_sharing over 3 s, the front arm's (UR5e's) module SIGKILLed at the
    bridge's t = 1.50 s line, mid-lift. Its contact_state's liveliness runs out; the bridge
    steps on without it after lockstep_wait_limit_s and its watchdog brakes the arm; the
    coordinator drops it and, the UR5e still grasping, holds the path: the two iiwa hold the
    box where the path stopped. The launch says so once, runs to the end (exit 3: a node
    died) and the report records the lost arm and the death."""
    out = tmp_path / "three"
    run = launch_and_kill("three_arm_load_sharing", "front", "t = 1.50 s", out, ["duration=3.0"])
    assert run.returncode == 3, run.stderr[-3000:]
    said = [line for line in run.stderr.splitlines() if "mid-run: the run goes on" in line]
    assert len(said) == 1 and said[0].startswith("[launch] node arm_front was killed by signal 9 mid-run"), said
    assert "done: 3000 steps" in run.stderr  # the bridge ran to its end
    report = json.loads((out / "report.json").read_text())
    assert report["steps"] == 3000
    verdict = report["verdict"]
    died = verdict["checks"]["nodes"]["measured"]
    assert len(died) == 1 and died[0].startswith("node arm_front was killed by signal 9 mid-run ("), died
    assert "s of wall time after the bridge began stepping, after its progress line t = 1.50 s" in died[0]
    assert verdict["reasons"][0] == died[0] and not verdict["passed"]
    assert run.stdout.strip().splitlines()[-1].startswith("FAILED three_arm_load_sharing: node arm_front was killed")
    (lost,) = report["lost_arms"]
    assert lost["arm"] == "front" and lost["note"].startswith("lost: its contact_state publisher lost liveliness")
    assert 1.5 <= lost["time"] < 1.6, lost
    assert report["group_history"][-1]["members"] == ["left", "right"]
    (hold,) = report["path_holds"]
    assert hold["note"].startswith("holding: the path stopped at t = ") and "front still grasps" in hold["note"]
    dev = held_path_deviation(out, report)
    before, after = dev[dev[:, 0] < lost["time"]], dev[dev[:, 0] >= lost["time"]]
    steps = applied_torque_steps(out, ["left", "right", "front"])
    slew = report["torque_slew_Nm"]
    print(
        f"\nthree arms, front killed: lost at t = {lost['time']:.3f} s; from the held path "
        f"max {after[:, 1].max() * 1e3:.1f} mm / {after[:, 2].max() * 1e3:.1f} mrad after, "
        f"{after[-1, 1] * 1e3:.1f} mm at the end, {before[:, 1].max() * 1e3:.3f} mm before; applied torque "
        f"steps {steps} (slew {slew}); slew-limited {report['slew_limited_steps']}; "
        f"launch exit {run.after_kill_s:.1f} s after the kill"
    )
    assert before[:, 1].max() < 0.001
    assert after[:, 1].max() < 0.010, after[:, 1].max()  # measured 7.4 mm
    assert max(steps.values()) <= slew + 1e-9, steps
    assert run.after_kill_s < 120, run.after_kill_s
    no_process_left(out)


def _more_than_the_left_stalled(out) -> str:
    """What stalled besides the SIGSTOPped left module ('' if nothing): the bridge's stepping
    (its t = 3.00 s to 3.50 s lines more than 0.7 s apart), or the right module's joint states."""
    lines = (out / "logs" / "sim_bridge.log").read_text()
    stamps = {m[2]: float(m[1]) for m in re.finditer(r"\[(\d+\.\d+)\] \[sim_bridge\]: t = (3\.00|3\.50) s", lines)}
    if len(stamps) == 2 and stamps["3.50"] - stamps["3.00"] > 0.7:
        return f"the bridge's t = 3.00 s to 3.50 s took {stamps['3.50'] - stamps['3.00']:.2f} s"
    right = (out / "logs" / "arm_right.log").read_text()
    if "right/joint_states (joint state: stamped 0.5" in right:
        return "the right module's joint states stopped too"
    return ""


@pytest.mark.slow
def test_an_arm_module_stopped_half_a_second_in_realtime_stalls_is_lost_and_the_box_is_held(tmp_path):
    """two_arm_transport in realtime at dt = 2 ms (the UR's rate: at 1 kHz this graph does not
    keep up on 2 cores, docs/hardware.md), the left module SIGSTOPped for 0.5 s at the bridge's
    t = 3.00 s line, mid-carry. The coordinator sees it stall within a few steps: the steps go
    on without it, the path comes to rest and its share goes to the right arm; the bridge's
    watchdog brakes it after 25 ms; it is lost by its liveliness and the box is held where it
    is (docs/modes.md "A stalled member"), or, back first, it is in step again. Measured by
    hand: within 2.9-3.5 mm through the fault (3 runs); the bound here is the verdict's, as
    an undisturbed realtime run reaches 2.3-4.6 mm.

    The fault must be the left module's stall alone. In about one run in eight here (6 of 51), Fast DDS
    held up more than the stopped process for as long as it was stopped: the bridge's own
    stepping, or the right module's joint states too. Such a run is a different fault (a stall
    of the whole graph, or of every arm at once), so it is run again, up to three times."""
    for attempt in range(3):
        out = tmp_path / f"run{attempt}"
        run = launch_and_kill(
            "two_arm_transport", "left", "t = 3.00 s", out, ["dt=0.002", "duration=5.0"], stop_s=0.5, timing="realtime"
        )
        why = _more_than_the_left_stalled(out)
        if not why:
            break
        print(f"\nattempt {attempt + 1}: not the left module's stall alone ({why}): run again")
    assert not why, f"three runs, none a stall of the left module alone: {why}"
    assert run.returncode == 0, run.stderr[-3000:]
    report = json.loads((out / "report.json").read_text())
    log = (out / "logs" / "coordinator.log").read_text()
    assert re.search(r"left stalled at t = 3\.[0-9]+ s: its newest contact state lags", log), log[-3000:]
    assert "its share goes to the others" in log
    bridge_log = (out / "logs" / "sim_bridge.log").read_text()
    assert re.search(r"left: no command for 1[0-9] steps \(watchdog 12\): holding", bridge_log), bridge_log[-2000:]
    # Lost by its liveliness (0.3 s lease) or, should its state come back first, in step again.
    lost = [a["arm"] for a in report.get("lost_arms", [])]
    assert lost == ["left"] or not lost and "no member stalls" in log, log[-3000:]
    assert any("left stalled, the path comes to rest" in h["note"] for h in report["path_holds"])
    print(f"\nmax position error {report['max_position_error_m'] * 1e3:.2f} mm")
    assert report["max_position_error_m"] < 0.01 and report["torque_saturation_fraction"] == 0.0
    steps = applied_torque_steps(out, ["left", "right"])
    assert max(steps.values()) <= report["torque_slew_Nm"] + 1e-9, steps
    no_process_left(out)
