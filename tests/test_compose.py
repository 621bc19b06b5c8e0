"""coord_bringup's `compose`: several of the graph's nodes in one process. Its runs
through scripts/launch_graph.sh --compose are in test_graph.py (lockstep: the same time
series as one process per node)."""

from __future__ import annotations

import json
import os
import subprocess

import pytest
from rclpy.task import Future

from coord_bringup.compose import node_factories, process_finished

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
COMPOSE = os.path.join(REPO, "install", "lib", "coord_bringup", "compose")


def test_each_node_of_the_graph_has_a_builder_and_anything_else_is_refused():
    names = [n for n, _ in node_factories(["sim_bridge", "coordinator", "arm_module_left", "sequencer"])]
    assert names == ["sim_bridge", "coordinator", "arm_module_left", "sequencer"]
    for bad, why in (
        ([], "no node named"),
        (["coordinator", "coordinator"], "named twice"),
        (["recorder"], "'recorder' is not a node of the graph"),
        (["arm_module_"], "not a node of the graph"),
    ):
        with pytest.raises(ValueError, match=why):
            node_factories(bad)


class _Node:
    def __init__(self, name: str, can_end: bool = True):
        self._name = name
        if can_end:
            self.finished = Future()

    def get_name(self) -> str:
        return self._name


def test_the_process_ends_with_the_bridge_or_with_every_node_that_can_end():
    bridge, arm = _Node("sim_bridge"), _Node("arm_module_left")
    assert process_finished([arm, bridge]) is bridge.finished
    coord, left, seq = _Node("coordinator"), _Node("arm_module_left"), _Node("sequencer", can_end=False)
    done = process_finished([coord, left, seq])
    coord.finished.set_result(True)
    assert not done.done()
    left.finished.set_result(True)
    assert done.done()
    assert not process_finished([_Node("sequencer", can_end=False)]).done()  # until a signal


def test_the_executable_answers_help_and_refuses_a_bad_node_list():
    for flag in ("--help", "-h"):
        res = subprocess.run([COMPOSE, flag], capture_output=True, text=True, timeout=60)
        assert res.returncode == 0 and "compose NODE [NODE ...] --ros-args" in res.stdout, res.stderr
    res = subprocess.run([COMPOSE, "coordinator", "bridge", "--ros-args"], capture_output=True, text=True, timeout=60)
    assert res.returncode == 2 and "'bridge' is not a node of the graph" in res.stderr
    assert "Traceback" not in res.stderr


def test_the_launch_script_refuses_an_unknown_composition(tmp_path):
    res = subprocess.run(
        ["bash", os.path.join(REPO, "scripts", "launch_graph.sh"), "two_arm_transport", "--compose", "all"],
        capture_output=True, text=True, timeout=300, cwd=tmp_path,
    )
    assert res.returncode == 2 and "--compose must be none, controllers or driver, not 'all'" in res.stderr
    assert not os.listdir(tmp_path)


def test_the_demo_passes_compose_to_the_graph_and_refuses_it_with_direct(tmp_path):
    res = subprocess.run(
        ["bash", os.path.join(REPO, "scripts", "demo.sh"), "--direct", "--compose", "driver"],
        capture_output=True, text=True, timeout=300, cwd=tmp_path,
    )
    assert res.returncode == 2 and "--compose is for the node graph, not --direct" in res.stderr, res.stderr
    assert not os.listdir(tmp_path)


@pytest.mark.slow
def test_the_controllers_composed_beside_the_bridge_run_in_realtime(tmp_path):
    """The graph to run beside a real driver: the coordinator and the arm modules in one
    process, the bridge in realtime at a UR's rate. It runs, answers every arm from the
    first state on (no hold), and the report has each arm's command ages (their bounds
    are the benchmark's)."""
    out = tmp_path / "rt"
    res = subprocess.run(
        ["bash", os.path.join(REPO, "scripts", "launch_graph.sh"), "two_arm_transport", "--out", str(out),
         "--timing", "realtime", "--compose", "controllers", "--set", "dt=0.002", "--set", "duration=1.0"],
        capture_output=True, text=True, timeout=300,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    assert "2 processes" in res.stderr and "composed: controllers" in res.stderr
    r = json.loads((out / "report.json").read_text())
    assert r["steps"] == 500 and r["rms_position_error_m"] < 2e-4, r["rms_position_error_m"]
    ages = r["command_age_steps"]
    assert set(ages) == {"left", "right"}
    for a in ages.values():  # no hold at the start (one mid-run would come with a watchdog trip)
        assert a["held_steps"] == 0 or a["watchdog_trips"] > 0, a
        assert a["steps_commanded"] == 500 - a["held_steps"] and a["age_p50"] >= 1, a
    assert (out / "logs" / "controllers.log").exists() and not (out / "logs" / "coordinator.log").exists()
