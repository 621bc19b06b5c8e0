"""Node parameters declared once per node in a table: the docs are generated from
the tables, every executable answers --help from its table before rclpy starts,
and every parameter is read-only, so a set at run time is refused."""

from __future__ import annotations

import os
import subprocess
import time

import pytest
import rclpy
from rclpy.parameter import Parameter

from conftest import REPO, scenario_path
from coord_bringup.parameter_docs import blocks, render, tables
from coord_ros.node_main import make_executor
from coord_ros.params import wants_help

EXECUTABLES = {
    "sim_bridge": "coord_sim_bridge/sim_bridge",
    "arm_module": "coord_arm_module/arm_module",
    "coordinator": "coord_coordinator/coordinator",
    "sequencer": "coord_bringup/sequencer",
}


def test_the_bridge_gives_up_waiting_before_the_other_nodes_give_up_on_the_bridge():
    """In lockstep the bridge publishes nothing while it waits for an arm module's command;
    the coordinator and the arm modules exit when it has been silent for driver_lost_s. A
    wait limit at or past that made every node exit when one arm module was killed."""
    t = tables()
    for wait_key in ("lockstep_wait_limit_s", "realtime_start_wait_s"):  # realtime: at rest before the first commands
        wait = t["sim_bridge"][wait_key].default
        for node in ("coordinator", "arm_module"):
            assert wait < t[node]["driver_lost_s"].default - 0.5, (node, wait_key, wait)


def test_docs_parameter_tables_are_generated_from_the_declarations():
    with open(os.path.join(REPO, "docs", "interfaces.md"), encoding="utf-8") as f:
        text = f.read()
    assert blocks(text) == set(tables()) == set(EXECUTABLES)
    assert render(text) == text, (
        "docs/interfaces.md is out of date: run python -m coord_bringup.parameter_docs --write docs/interfaces.md"
    )


def test_every_parameter_is_read_only_and_documented():
    for t in tables().values():
        names = [p.name for p in t.params]
        assert len(names) == len(set(names)), t.node
        for p in t.params:
            assert p.read_only and p.description and p.type, (t.node, p.name)


@pytest.mark.parametrize("node", sorted(EXECUTABLES))
def test_every_executable_answers_help(node):
    exe = os.path.join(REPO, "install", "lib", EXECUTABLES[node])
    for flag in ("--help", "-h"):
        res = subprocess.run([exe, flag], capture_output=True, text=True, timeout=60)
        assert res.returncode == 0, res.stderr
        out = res.stdout
        assert "FATAL" not in out + res.stderr and "Traceback" not in res.stderr
        assert f"parameters of node '{node}'" in out
        for p in tables()[node].params:
            assert f"  {p.name} " in out, p.name
        assert "example:" in out and f"ros2 run {EXECUTABLES[node].replace('/', ' ')} --ros-args" in out


def test_the_launch_script_answers_help_with_its_usage_and_starts_nothing(tmp_path):
    for flag in ("--help", "-h"):
        res = subprocess.run(
            ["bash", os.path.join(REPO, "scripts", "launch_graph.sh"), flag],
            capture_output=True, text=True, timeout=60, cwd=tmp_path,
        )
        assert res.returncode == 0 and res.stderr == "", res.stderr
        assert res.stdout.startswith("Start a scenario's node graph") and "Exit codes: 0" in res.stdout
        assert "[launch]" not in res.stdout and not os.listdir(tmp_path)


def test_help_is_only_the_executables_own_flag():
    assert wants_help(["arm_module", "--help"]) and wants_help(["arm_module", "-h", "--ros-args"])
    assert not wants_help(["arm_module", "--ros-args", "-p", "x:=1", "--help"])  # after --ros-args: rcl's
    assert not wants_help(["arm_module"])


@pytest.fixture
def coordinator():
    from coord_coordinator.coordinator_node import CoordinatorNode

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = CoordinatorNode(context=ctx, parameter_overrides=[Parameter("scenario_file", value="two_arm_transport")])
    client_node = rclpy.create_node("param_client", context=ctx)
    ex = make_executor(ctx)
    ex.add_node(node)
    ex.add_node(client_node)
    yield node, client_node, ex
    node.destroy_node()
    client_node.destroy_node()
    rclpy.shutdown(context=ctx)


def _wait(ex, future, timeout=10.0):
    end = time.monotonic() + timeout
    while not future.done() and time.monotonic() < end:
        ex.spin_once(timeout_sec=0.05)
    assert future.done()
    return future.result()


def test_a_parameter_set_at_run_time_is_refused(coordinator):
    """As `ros2 param set /coordinator state_source object_odom` does it: the service refuses."""
    from rclpy.parameter_client import AsyncParameterClient

    node, client_node, ex = coordinator
    assert node.core is not None and node.get_parameter("state_source").value == "contact_odom"
    client = AsyncParameterClient(client_node, "/coordinator")
    end = time.monotonic() + 10
    while not client.services_are_ready() and time.monotonic() < end:
        ex.spin_once(timeout_sec=0.05)
    assert client.services_are_ready()
    res = _wait(ex, client.set_parameters([Parameter("state_source", value="object_odom")]))
    (result,) = res.results
    assert not result.successful and "read-only" in result.reason
    res = _wait(ex, client.set_parameters([Parameter("scenario_file", value=scenario_path("handover"))]))
    assert not res.results[0].successful
    got = _wait(ex, client.get_parameters(["state_source", "scenario_file"]))
    assert [v.string_value for v in got.values] == ["contact_odom", "two_arm_transport"]
    described = _wait(ex, client.describe_parameters(["state_source"]))
    assert described.descriptors[0].read_only and "contact_odom" in described.descriptors[0].description


@pytest.mark.parametrize(
    "override, text",
    [
        (Parameter("state_source", value="gps"), "parameter state_source: contact_odom or object_odom"),
        (Parameter("state_source", value=3), "parameter state_source"),  # wrong type: no traceback
        (Parameter("scenario_file", value="nowhere"), "no such scenario file or name: 'nowhere'"),
        (Parameter("stall_after_steps", value=-2), "parameter stall_after_steps: must be >= -1"),
    ],
)
def test_a_bad_parameter_stops_the_node_naming_it(override, text, capfd):
    from coord_coordinator.coordinator_node import CoordinatorNode

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        overrides = [Parameter("scenario_file", value="two_arm_transport"), override]
        with pytest.raises(SystemExit) as info:
            CoordinatorNode(context=ctx, parameter_overrides=overrides)
        assert info.value.code == 2
        err = capfd.readouterr().err
        assert "FATAL" in err and text in err, err
    finally:
        rclpy.shutdown(context=ctx)


def test_a_bad_parameter_from_the_command_line_is_one_fatal_line(tmp_path):
    exe = os.path.join(REPO, "install", "lib", "coord_coordinator", "coordinator")
    res = subprocess.run(
        [exe, "--ros-args", "-p", "scenario_file:=two_arm_transport", "-p", "state_source:=3"],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=tmp_path,
    )
    assert res.returncode == 2
    assert "FATAL" in res.stderr and "state_source" in res.stderr and "Traceback" not in res.stderr
