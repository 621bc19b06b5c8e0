"""Runs say when they failed (issue 17, outcomes): scripts/launch_graph.sh and
scripts/demo.sh exit non-zero with a one-line verdict. Real nodes over real DDS on
PyBullet, each in a process of its own:

- a carry that fails (a 650 N squeeze, which the feasibility check lets through:
  the arms can push 666 N) exits 1 through demo.sh, its report's verdict saying why;
- a node that cannot start (a helical joint, which validates but PyBullet lacks)
  exits 3 at once, its FATAL line on the terminal, the other nodes stopped;
- a node that dies mid-run (an arm module, SIGKILL) does not end the run: the control
  graph carries on without it (tests/test_launch_faults.py), the run goes on to its end
  and exits 3, its report saying which node died and when."""

from __future__ import annotations

import json
import os
import subprocess
import time

import pytest
from test_launch_faults import applied_torque_steps, held_path_deviation, launch_and_kill

from conftest import REPO, scenario_path

pytestmark = pytest.mark.slow

LAUNCH = os.path.join(REPO, "scripts", "launch_graph.sh")
DEMO = os.path.join(REPO, "scripts", "demo.sh")
# 650 N of squeeze on the transport: the object is 26 mm off its path after 0.5 s, the
# torques saturated on most arm-steps (seen: 0.6 of them over the first second).
SQUEEZED = ["--set", "duration=0.5", "--set", "controller.squeeze=[{between: [left, right], force: 650.0}]"]
HELICAL = ["--set", "object.parts.leaf_b.joint.type=helical", "--set", "object.parts.leaf_b.joint.pitch=0.02"]


def _processes_of(out) -> list[str]:
    ps = subprocess.run(["pgrep", "-a", "-f", str(out)], capture_output=True, text=True)
    return [line for line in ps.stdout.splitlines() if "pgrep" not in line]


def _no_process_left(out) -> None:
    deadline = time.monotonic() + 5
    while _processes_of(out) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert _processes_of(out) == []


def test_a_failed_carry_exits_1_with_its_verdict(tmp_path):
    """Through demo.sh, which runs launch_graph.sh: both pass the code on."""
    out = tmp_path / "squeezed"
    res = subprocess.run(
        ["bash", DEMO, scenario_path("two_arm_transport"), "--out", str(out), *SQUEEZED],
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert res.returncode == 1, res.stderr[-3000:]
    verdict = json.loads((out / "report.json").read_text())["verdict"]
    line = "FAILED two_arm_transport: " + "; ".join(verdict["reasons"])
    lines = res.stdout.strip().splitlines()
    # coord_eval.evaluate's line at the end of the launch, then the summary ending with it.
    assert lines.count(line) == 2 and lines[-1] == line and "  position error     RMS" in res.stdout
    assert line.startswith("FAILED two_arm_transport: max position error "), line
    assert "(verdict.max_position_error_m)" in line and "(verdict.max_torque_saturation_fraction)" in line
    checks = verdict["checks"]
    assert checks["max_position_error_m"]["measured"] > 0.01 and checks["max_position_error_m"]["bound"] == 0.01
    assert checks["steps"]["passed"] and checks["recording_complete"]["passed"]  # the run itself went through
    _no_process_left(out)


def test_a_node_that_cannot_start_fails_the_launch_at_once(tmp_path):
    out = tmp_path / "helical"
    t0 = time.monotonic()
    res = subprocess.run(
        ["bash", LAUNCH, scenario_path("hinged_fold"), "--out", str(out), *HELICAL],
        capture_output=True,
        text=True,
        timeout=120,
    )
    took = time.monotonic() - t0
    assert res.returncode == 3, res.stderr[-3000:]
    assert "[launch] node sim_bridge exited with code 1 before the run ended" in res.stderr
    fatal = [line for line in res.stderr.splitlines() if "[FATAL]" in line]
    assert fatal and "start-up failed: ValueError: object.parts.leaf_b.joint.type: PyBullet has no helical joint" in (
        fatal[-1]
    )
    line = res.stdout.strip().splitlines()[-1]
    assert line.startswith("FAILED hinged_fold: no report: node sim_bridge exited with code 1"), line
    assert not (out / "report.json").exists()
    assert took < 40, took  # the coordinator and arm modules did not wait for their bridge
    _no_process_left(out)


def test_a_node_that_dies_mid_run_is_recorded_and_the_run_goes_on_to_its_end(tmp_path):
    """two_arm_transport over 1 s, the left arm module SIGKILLed at t = 0.60 s, lifting: the
    coordinator drops it and holds the path (the left arm still grasps, braked by the
    bridge's watchdog), the right arm holds the box; no fall, no applied torque step above
    the slew limit. Before, the launch stopped every node at once and exited 3."""
    out = tmp_path / "killed"
    run = launch_and_kill("two_arm_transport", "left", "t = 0.60 s", out, ["duration=1.0"], timeout=120)
    assert run.returncode == 3, run.stderr[-3000:]
    assert "[launch] node arm_left was killed by signal 9 mid-run: the run goes on (" in run.stderr
    assert "done: 1000 steps" in run.stderr  # the bridge ran to its end
    assert run.after_kill_s < 60, run.after_kill_s  # bounded: the rest of the run, and its evaluation
    report = json.loads((out / "report.json").read_text())
    verdict = report["verdict"]
    assert verdict["reasons"][0].startswith("node arm_left was killed by signal 9 mid-run (")
    assert "after its progress line t = 0.60 s" in verdict["reasons"][0]
    assert report["steps"] == 1000 and verdict["checks"]["steps"]["passed"]
    assert not verdict["checks"]["nodes"]["passed"] and not verdict["checks"]["recording_complete"]["passed"]
    assert run.stdout.strip().splitlines()[-1].startswith("FAILED two_arm_transport: node arm_left was killed")
    assert [a["arm"] for a in report["lost_arms"]] == ["left"]
    assert report["group_history"][-1]["members"] == ["right"]
    dev = held_path_deviation(out, report)
    steps = applied_torque_steps(out, ["left", "right"])
    print(
        f"\ntransport, left killed: lost at t = {report['lost_arms'][0]['time']:.3f} s; from the held path max "
        f"{dev[:, 1].max() * 1e3:.1f} mm, {dev[-1, 1] * 1e3:.1f} mm at the end; applied torque steps {steps}; "
        f"launch exit {run.after_kill_s:.1f} s after the kill"
    )
    assert dev[:, 1].max() < 0.030, dev[:, 1].max()  # held, no fall
    assert max(steps.values()) <= report["torque_slew_Nm"] + 1e-9, steps
    _no_process_left(out)
