"""Mode switching over the ROS 2 graph (real DDS, real PyBullet): service round
trips with every refusal, group membership after each switch, and the handover
scenario checked from the truth topics (docs/modes.md)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import time

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rclpy.parameter import Parameter
from std_msgs.msg import String
from std_srvs.srv import SetBool

from conftest import REPO, scenario_path
from coord_bringup.direct_run import run as direct_run
from coord_bringup.graph import run_in_process
from coord_common.cell import initial_grasp_pose
from coord_common.config import load_scenario
from coord_ros.node_main import make_executor
from coord_ros.ros_io import STATE_QOS, msg_to_group, pose_to_msg

pytestmark = pytest.mark.slow

HANDOVER = scenario_path("handover")


@pytest.fixture(scope="module")
def handover_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("handover")
    return out, run_in_process(HANDOVER, [], str(out), timeout_s=300)


def test_handover_keeps_the_object_on_its_path_through_every_switch(handover_run):
    out, r = handover_run
    assert r["missed_steps"] == 0 and r["torque_saturation_fraction"] == 0.0
    assert r["schedule_as_expected"], [e for e in r["schedule_events"] if e["success"] != (e["expect"] == "ok")]
    refusals = [e["message"] for e in r["schedule_events"] if not e["success"]]
    assert any("not grasping" in m for m in refusals)
    assert any("torque capacity" in m for m in refusals)
    switches = [(s["arm"], s["from"], s["to"]) for s in r["mode_switches"]]
    for arm, a, b in [
        ("left", "independent", "joining"),
        ("right", "joining", "cooperative"),
        ("front", "joining", "cooperative"),
        ("left", "cooperative", "leaving"),
        ("left", "leaving", "independent"),
    ]:
        assert (arm, a, b) in switches
    # The coordinator's group after each change, from its stamped /coordinator/group.
    groups = [g["members"] for g in r["group_history"]]
    # The pair's two requests may land on the same step or on two.
    assert groups[0] in (["left", "right"], ["left"], ["right"])
    assert groups[-3:] == [["left", "right"], ["left", "right", "front"], ["right", "front"]]
    assert r["max_object_deviation_at_switch_m"] <= 1e-3
    assert r["torque_step_within_bound"] and r["max_torque_step_at_switch_Nm"] <= r["torque_step_bound_Nm"]
    assert r["rms_position_error_m"] < 1e-4
    assert (out / "tracking.png").stat().st_size > 0


def test_handover_from_the_launch_script(tmp_path):
    """The multi-process graph with its sequencer, as scripts/demo.sh handover runs it."""
    out = tmp_path / "multi"
    res = subprocess.run(
        ["bash", os.path.join(REPO, "scripts", "launch_graph.sh"), HANDOVER, "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    r = json.loads((out / "report.json").read_text())
    assert (out / "logs" / "sequencer.log").stat().st_size > 0
    assert r["schedule_as_expected"] and r["missed_steps"] == 0
    assert r["max_object_deviation_at_switch_m"] <= 1e-3 and r["torque_step_within_bound"]
    assert [g["members"] for g in r["group_history"]][-1] == ["right", "front"]


def _cell(path: str, overrides: list[str] = ()):
    """A scenario's cell without its sequencer: bridge, coordinator, arm modules."""
    from coord_arm_module.arm_node import ArmModuleNode
    from coord_coordinator.coordinator_node import CoordinatorNode
    from coord_sim_bridge.bridge_node import SimBridgeNode

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    common = [Parameter("scenario_file", value=path)]
    if overrides:
        common.append(Parameter("overrides", value=list(overrides)))
    nodes = {"coordinator": CoordinatorNode(context=ctx, parameter_overrides=common)}
    for a in load_scenario(path).arm_names:
        params = common + [Parameter("arm", value=a)]
        nodes[a] = ArmModuleNode(f"arm_module_{a}", context=ctx, parameter_overrides=params)
    nodes["bridge"] = SimBridgeNode(context=ctx, parameter_overrides=common)
    probe = rclpy.create_node("probe", context=ctx)
    ex = make_executor(ctx)
    for n in [*nodes.values(), probe]:
        ex.add_node(n)
    yield nodes, probe, ex
    for n in [*nodes.values(), probe]:
        n.destroy_node()
    rclpy.shutdown(context=ctx)


@pytest.fixture
def cell():
    # A box one iiwa can carry alone along the rest of the path (the leave check covers it).
    yield from _cell(HANDOVER, ["object.mass=4.0"])


@pytest.fixture
def transport_cell():
    yield from _cell(scenario_path("two_arm_transport"))


def spin_until(ex, cond, timeout=30.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.01)
        if cond():
            return True
    return False


def call(ex, probe, name, value):
    cli = probe.create_client(SetBool, name)
    assert spin_until(ex, cli.service_is_ready, 10.0), name
    fut = cli.call_async(SetBool.Request(data=value))
    assert spin_until(ex, fut.done, 10.0), name
    return fut.result()


def test_service_round_trips_and_refusals(cell):
    nodes, probe, ex = cell
    scn = load_scenario(HANDOVER)
    bridge, coord, left = nodes["bridge"], nodes["coordinator"], nodes["left"]
    group = {}
    modes = {}
    probe.create_subscription(
        DiagnosticArray, "/coordinator/group", lambda m: group.update(members=msg_to_group(m)[1]), STATE_QOS
    )
    probe.create_subscription(String, "/left/mode", lambda m: modes.update(left=m.data), STATE_QOS)
    assert spin_until(ex, lambda: bridge.started and modes.get("left") == "independent")

    # Cooperative while not grasping; the gripper far from the grasp frame.
    r = call(ex, probe, "/left/set_cooperative", True)
    assert not r.success and "not grasping" in r.message
    r = call(ex, probe, "/front/grasp", True)
    assert not r.success and "from the grasp frame" in r.message

    # Targets that are non-finite or out of reach are rejected; the arm keeps its own.
    pub = probe.create_publisher(PoseStamped, "/left/tool_target", 10)
    assert spin_until(ex, lambda: pub.get_subscription_count() >= 1)
    bad = PoseStamped()
    bad.header.frame_id = "world"
    bad.pose.orientation.w = 1.0
    bad.pose.position.x = math.nan
    before = left.rejections.total
    pub.publish(bad)
    bad.pose.position.x = 3.0  # 3.85 m from the base
    pub.publish(bad)
    assert spin_until(ex, lambda: left.rejections.total >= before + 2, 10.0)
    assert left.core.move is None or left.core.move.end_time <= bridge.k * scn.dt + 1.0

    # Approach, grasp, join: the coordinator takes both arms in.
    for a in ("left", "right"):
        m = PoseStamped()
        m.header.frame_id = "world"
        pose_to_msg(initial_grasp_pose(scn, a), m.pose)
        probe.create_publisher(PoseStamped, f"/{a}/tool_target", 10).publish(m) if a == "right" else pub.publish(m)
    t0 = bridge.k
    assert spin_until(ex, lambda: bridge.k > t0 + 700, 60.0)  # a 0.5 s move, and settle
    for a in ("left", "right"):
        r = call(ex, probe, f"/{a}/grasp", True)
        assert r.success, r.message
    for a in ("left", "right"):
        r = call(ex, probe, f"/{a}/set_cooperative", True)
        assert r.success, r.message
    assert spin_until(ex, lambda: coord.core.members == ["left", "right"])
    assert spin_until(ex, lambda: group.get("members", {}).get("left", {}).get("status") == "cooperative")
    group_core = coord.core.group
    assert spin_until(ex, lambda: group_core.status["right"] == "cooperative" and group_core.can_leave["right"]), (
        group_core._leave_note
    )

    # One iiwa can carry the 4 kg box: at rest, the right one may leave; then the last may not.
    r = call(ex, probe, "/right/set_cooperative", False)
    assert r.success, r.message
    assert spin_until(ex, lambda: coord.core.members == ["left"])
    assert spin_until(ex, lambda: nodes["right"].core.control_mode == "independent")
    assert spin_until(ex, lambda: group.get("members", {}).get("right", {}).get("status") == "out")
    r = call(ex, probe, "/left/set_cooperative", False)
    assert not r.success and "no arm would be left" in r.message
    # Through all of it the object stayed on its path, now in the left arm alone.
    X, _ = bridge.cell.object_state()
    d = coord.core.law.trajectory.sample(bridge.k * scn.dt)
    assert np.linalg.norm(X.translation - d.position) < 1e-3


def test_the_direct_runner_plays_the_handover_with_the_nodes_own_cores():
    """--direct wires ArmModuleCore, CoordinatorCore and the sequence synchronously:
    the handover runs without middleware, every event as expected, and twice the
    same (no message race decides when a switch lands)."""
    scn = load_scenario(HANDOVER)
    _, r = direct_run(scn)
    assert r["schedule_as_expected"], r["schedule_events"]
    assert len(r["mode_switches"]) == 8 and r["missed_steps"] == 0
    assert r["max_object_deviation_at_switch_m"] < 1e-3
    assert r["torque_step_within_bound"]
    assert r["rms_position_error_m"] < 1e-4 and r["torque_saturation_fraction"] == 0.0
    _, again = direct_run(scn)
    assert again["rms_position_error_m"] == r["rms_position_error_m"]
    assert [s["time"] for s in again["mode_switches"]] == [s["time"] for s in r["mode_switches"]]


def test_leave_requests_mid_carry_are_refused_and_change_nothing(transport_cell):
    """Mid-carry of the two-arm transport, the reply to set_cooperative(false) is the
    truth: refused, with the reason, and the group stays as it was."""
    nodes, probe, ex = transport_cell
    bridge, coord = nodes["bridge"], nodes["coordinator"]
    assert spin_until(ex, lambda: bridge.k > 1200, 60.0)  # 1.2 s: carrying
    for a in ("left", "right"):
        r = call(ex, probe, f"/{a}/set_cooperative", False)
        assert not r.success and "moves on its path" in r.message, r.message
    k = bridge.k
    assert spin_until(ex, lambda: bridge.k > k + 400, 60.0)
    assert coord.core.members == ["left", "right"] and coord.core.group.changes == []
    assert all(nodes[a].core.control_mode == "cooperative" for a in ("left", "right"))
    X, _ = bridge.cell.object_state()
    d = coord.core.law.trajectory.sample(bridge.k * bridge.scenario.dt)
    assert np.linalg.norm(X.translation - d.position) < 1e-3
