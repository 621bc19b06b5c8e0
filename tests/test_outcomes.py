"""Runs say when they failed (issue 17, outcomes): scripts/launch_graph.sh and
scripts/demo.sh exit non-zero with a one-line verdict. Real nodes over real DDS on
PyBullet, each in a process of its own:

- a carry that fails (a 650 N squeeze, which the feasibility check lets through:
  the arms can push 666 N) exits 1 through demo.sh, its report's verdict saying why;
- a node that cannot start (a helical joint, which validates but PyBullet lacks)
  exits 3 at once, its FATAL line on the terminal, the other nodes stopped;
- a node that dies mid-run (SIGKILL) exits 3 within seconds instead of leaving the
  bridge stepping on without it."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time

import pytest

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


def test_a_node_that_dies_mid_run_ends_the_run_within_seconds(tmp_path):
    out = tmp_path / "killed"
    proc = subprocess.Popen(
        ["bash", LAUNCH, scenario_path("two_arm_transport"), "--out", str(out), "--set", "duration=1.0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        bridge_log = out / "logs" / "sim_bridge.log"
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not (bridge_log.exists() and "t = 0.20 s" in bridge_log.read_text()):
            time.sleep(0.1)
        assert "t = 0.20 s" in bridge_log.read_text()
        # This run's left arm module alone: its params file is in this test's folder.
        arm = [p for p in _processes_of(out / "params.yaml") if "__node:=arm_module_left" in p]
        assert len(arm) == 1, arm
        os.kill(int(arm[0].split()[0]), signal.SIGKILL)
        t0 = time.monotonic()
        stdout, stderr = proc.communicate(timeout=60)
        took = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)
    assert proc.returncode == 3, stderr[-3000:]
    assert "[launch] node arm_left was killed by signal 9 before the run ended" in stderr
    assert took < 20, took
    report = json.loads((out / "report.json").read_text())
    verdict = report["verdict"]
    assert verdict["reasons"][0] == "node arm_left was killed by signal 9 before the run ended"
    assert not verdict["checks"]["steps"]["passed"] and not verdict["checks"]["recording_complete"]["passed"]
    assert stdout.strip().splitlines()[-1].startswith("FAILED two_arm_transport: node arm_left was killed")
    _no_process_left(out)
