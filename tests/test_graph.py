"""The ROS 2 node graph over real DDS: in-process and multi-process runs
checked from the truth topics, the bridge's interface, and bad input."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from conftest import REPO, scenario_path
from coord_bringup.graph import run_in_process
from coord_common.config import load_scenario
from coord_common.se3 import pose_from_wire
from coord_ros.node_main import make_executor
from coord_ros.ros_io import msg_to_contact_state

pytestmark = pytest.mark.slow

SCENARIO = scenario_path("two_arm_transport")


@pytest.fixture(scope="module")
def in_process_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("inproc")
    seen = {}
    report = run_in_process(SCENARIO, ["duration=2.0"], str(out), timeout_s=120, inspect=seen.update)
    return out, report, _hold_steps(seen)


def test_in_process_transport_tracks_and_squeezes(in_process_run):
    out, r, holds = in_process_run
    assert holds and all(h == {} for h in holds.values()), holds  # lockstep: never a hold
    assert r["missed_steps"] == 0 and r["steps"] == 2000
    assert r["samples"] > 1900
    assert r["rms_position_error_m"] < 1e-4
    assert r["rms_orientation_error_rad"] < 1e-3
    assert abs(r["internal_force_measured_N"] - 20.0) < 0.2  # within 1 %
    assert r["torque_saturation_fraction"] == 0.0
    for f in ("report.json", "timeseries.csv", "tracking.png", "distribution.png"):
        assert (out / f).stat().st_size > 0


def test_every_run_leaves_a_rosbag2_that_reads_back_as_the_report(in_process_run):
    """out/<run>/bag/: metadata.yaml + MCAP of every topic the nodes published (and the
    bridge's truth), read back with rosbags: the topic list, the counts, and a sample
    that reproduces a row of the report's time series."""
    from coord_common.trajectory import SE3Trajectory
    from coord_ros.bag import bag_topics, read_bag

    out, r, _ = in_process_run
    bag = out / "bag"
    assert (bag / "metadata.yaml").exists() and any(f.suffix == ".mcap" for f in bag.iterdir())
    topics = bag_topics(bag)
    steps = r["steps"]
    for a in ("left", "right"):
        assert topics[f"/{a}/joint_states"].count == steps + 1  # every published state
        assert topics[f"/{a}/contact_state"].count == steps + 1
        assert topics[f"/{a}/command"].count >= steps
        assert topics[f"/{a}/effort_controller/commands"].type == "std_msgs/msg/Float64MultiArray"
    assert topics["/object/odom_truth"].count == steps + 1  # recorded every step, published decimated
    assert {"/coordinator/internal_force", "/coordinator/error", "/coordinator/group", "/clock"} <= set(topics)
    total = sum(t.count for t in topics.values())
    assert r["recording"] == {"bag": "bag", "messages": total, "complete": True, "cut": []}
    # A 3D replay: /tf every 10 ms of sim time, and a URDF per arm and for the object.
    assert topics["/tf"].type == "tf2_msgs/msg/TFMessage" and topics["/tf"].count == steps // 10 + 1
    for d in ("/left/robot_description", "/right/robot_description", "/object/robot_description"):
        assert topics[d].type == "std_msgs/msg/String" and topics[d].count == 1
        assert topics[d].qos[0]["durability"] == "transient_local"
    (urdf,) = read_bag(bag, ["/left/robot_description"])
    assert '<link name="left/lbr_iiwa_link_7"' in urdf.msg.data
    # A sample: the object's pose at 1 s, against the desired pose, is the report's error then.
    rows = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1)
    row = rows[np.argmin(np.abs(rows[:, 0] - 1.0))]
    odom = next(m for m in read_bag(bag, ["/object/odom_truth"]) if m.log_time_ns == round(row[0] * 1e9))
    scn = load_scenario(SCENARIO, ["duration=2.0"])
    d = SE3Trajectory.from_waypoints(scn.waypoints).sample(row[0])
    p = odom.msg.pose.pose.position
    np.testing.assert_allclose([p.x, p.y, p.z] - d.position, row[1:4], atol=1e-12)
    # The /tf sample of that stamp: the object frame is the truth odometry's pose, and the
    # left tool link's frame carries the tool frame where the arm module computed it.
    (tf,) = (m for m in read_bag(bag, ["/tf"]) if m.log_time_ns == odom.log_time_ns)
    frames = {t.child_frame_id: t for t in tf.msg.transforms}
    assert {f"{a}/lbr_iiwa_link_{i}" for a in ("left", "right") for i in range(8)} | {"object"} == set(frames)
    assert all(t.header.frame_id == "world" for t in frames.values())
    o, pose = frames["object"].transform, odom.msg.pose.pose
    np.testing.assert_allclose(_xyz(o.translation), _xyz(pose.position), rtol=0, atol=1e-12)
    np.testing.assert_allclose(_xyzw(o.rotation), _xyzw(pose.orientation), rtol=0, atol=1e-12)
    link7 = frames["left/lbr_iiwa_link_7"].transform
    (contact,) = (m for m in read_bag(bag, ["/left/contact_state"]) if m.log_time_ns == odom.log_time_ns)
    _, X_tool, _ = msg_to_contact_state(contact.msg)
    X = pose_from_wire(_xyz(link7.translation), _xyzw(link7.rotation)) * scn.arms["left"].robot.tool_offset.se3()
    np.testing.assert_allclose(X.translation, X_tool.translation, atol=1e-6)
    np.testing.assert_allclose(X.rotation, X_tool.rotation, atol=1e-6)


def _xyz(v) -> list[float]:
    return [v.x, v.y, v.z]


def _xyzw(q) -> list[float]:
    return [q.x, q.y, q.z, q.w]


def _column(path, name):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return np.array([float(r[name]) for r in rows])


@pytest.mark.parametrize("compose, processes", [("none", 4), ("controllers", 2), ("driver", 2)])
def test_multi_process_graph_from_the_script_matches_in_process(in_process_run, tmp_path, compose, processes):
    """scripts/launch_graph.sh starts one process per node, or (--compose) the coordinator
    and the arm modules in one, or the arm modules in the bridge's; in lockstep the result
    is the in-process one, step for step."""
    out = tmp_path / "multi"
    res = subprocess.run(
        [
            "bash",
            os.path.join(REPO, "scripts", "launch_graph.sh"),
            SCENARIO,
            "--out",
            str(out),
            "--set",
            "duration=2.0",
            "--compose",
            compose,
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    assert f"two_arm_transport: {processes} processes" in res.stderr
    r = json.loads((out / "report.json").read_text())
    assert r["n_arms"] == 2 and r["missed_steps"] == 0 and r["steps"] == 2000
    assert r["rms_position_error_m"] < 1e-4
    inproc = in_process_run[0]
    for col in ("ex", "ey", "ez", "erz"):
        a, b = _column(out / "timeseries.csv", col), _column(inproc / "timeseries.csv", col)
        assert len(a) == len(b)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
    # No node survives the script.
    time.sleep(0.5)
    ps = subprocess.run(["pgrep", "-f", str(out)], capture_output=True, text=True)
    assert ps.stdout.strip() == ""


def test_the_direct_runner_computes_what_the_graph_computes(in_process_run, tmp_path):
    """--direct wires the nodes' own cores without middleware: the same time series,
    to the last bit, as the graph over DDS."""
    from coord_bringup.direct_run import main as direct_main

    out = tmp_path / "direct"
    assert direct_main([SCENARIO, "--out", str(out), "--set", "duration=2.0"]) == 0
    inproc = in_process_run[0]
    a = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1)
    b = np.loadtxt(inproc / "timeseries.csv", delimiter=",", skiprows=1)
    assert a.shape == b.shape
    np.testing.assert_array_equal(a, b)


@pytest.fixture
def bridge():
    from coord_sim_bridge.bridge_node import SimBridgeNode

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = SimBridgeNode(
        context=ctx,
        parameter_overrides=[
            Parameter("scenario_file", value=SCENARIO),
            Parameter("command_timeout_s", value=0.05),
            Parameter("lockstep_wait_limit_s", value=0.1),  # the probe's publishers count as present
        ],
    )
    probe = rclpy.create_node("probe", context=ctx)
    ex = make_executor(ctx)
    ex.add_node(node)
    ex.add_node(probe)
    yield node, probe, ex
    node.destroy_node()
    probe.destroy_node()
    rclpy.shutdown(context=ctx)


def spin_for(ex, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.01)


def test_bridge_exposes_the_documented_interface(bridge):
    node, probe, ex = bridge
    expected = {
        "/clock": "rosgraph_msgs/msg/Clock",
        "/object/odom_truth": "nav_msgs/msg/Odometry",
        "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    }
    for a in ("left", "right"):
        expected[f"/{a}/joint_states"] = "sensor_msgs/msg/JointState"
        expected[f"/{a}/effort_controller/commands"] = "std_msgs/msg/Float64MultiArray"
        expected[f"/{a}/grasp_wrench_truth"] = "geometry_msgs/msg/WrenchStamped"
        expected[f"/{a}/grasp_state"] = "std_msgs/msg/Bool"
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline:
        spin_for(ex, 0.1)
        topics = dict(probe.get_topic_names_and_types())
        if all(t in topics for t in expected):
            break
    for t, ty in expected.items():
        assert t in topics and ty in topics[t], t
    services = dict(probe.get_service_names_and_types())
    for a in ("left", "right"):
        assert "std_srvs/srv/SetBool" in services[f"/{a}/grasp"]


def test_bridge_rejects_bad_commands_and_keeps_the_last_safe_one(bridge):
    node, probe, ex = bridge
    pubs = {
        a: probe.create_publisher(Float64MultiArray, f"/{a}/effort_controller/commands", 10) for a in ("left", "right")
    }
    states = []
    probe.create_subscription(JointState, "/left/joint_states", states.append, 10)
    probe.create_subscription(JointState, "/right/joint_states", lambda m: None, 10)  # the bridge waits for both
    good = [1.0] * 7
    deadline = time.monotonic() + 5
    while not node.started and time.monotonic() < deadline:
        spin_for(ex, 0.05)
    assert node.started
    for a in pubs:
        pubs[a].publish(Float64MultiArray(data=good))
    spin_for(ex, 0.2)
    np.testing.assert_array_equal(node.driver.arms["left"].command, good)
    # Malformed, non-finite, or far beyond the arm's limits (input_checks.torque_reject_factor).
    for bad in ([1.0] * 6, [float("nan")] + [0.0] * 6, [float("inf")] * 7, [1e12] * 7):
        pubs["left"].publish(Float64MultiArray(data=bad))
    spin_for(ex, 0.3)
    assert node.rejections.by_topic == {"left/effort_controller/commands": 4}
    np.testing.assert_array_equal(node.driver.arms["left"].command, good)
    assert node.missed_steps >= 1  # no arm module answers: the wait limit steps on
    assert node.long_waits >= 1
    assert states and states[-1].name == node.joint_names["left"]


def test_a_bad_scenario_stops_a_node_naming_the_key(tmp_path):
    params = tmp_path / "p.yaml"
    params.write_text(
        f"/coordinator:\n  ros__parameters:\n    scenario_file: {SCENARIO}\n    overrides: ['object.mass=-4']\n"
    )
    exe = os.path.join(REPO, "install", "lib", "coord_coordinator", "coordinator")
    res = subprocess.run([exe, "--ros-args", "--params-file", str(params)], capture_output=True, text=True, timeout=60)
    assert res.returncode == 2
    assert "object.mass" in res.stderr + res.stdout


def test_ctrl_c_stops_every_node_cleanly(tmp_path):
    out = tmp_path / "interrupted"
    proc = subprocess.Popen(
        ["bash", os.path.join(REPO, "scripts", "launch_graph.sh"), SCENARIO, "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        # A shell that starts with SIGINT ignored (a job run in the background, as CI
        # may do) cannot trap it: give the script the default, as a terminal would.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    bridge_log = out / "logs" / "sim_bridge.log"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (bridge_log.exists() and "stepping" in bridge_log.read_text()):
        time.sleep(0.2)
    assert "stepping" in bridge_log.read_text()
    os.killpg(proc.pid, signal.SIGINT)
    proc.wait(timeout=20)
    assert proc.returncode == 130
    time.sleep(0.5)
    assert subprocess.run(["pgrep", "-f", str(out)], capture_output=True, text=True).stdout.strip() == ""
    for log in (out / "logs").iterdir():
        assert "Traceback" not in log.read_text(), log.name


def _hold_steps(nodes: dict) -> dict:
    """Per arm module: steps answered with the hold law, by reason."""
    return {key: node.core.hold_steps for key, node in nodes.items() if key.startswith("arm_module_")}


def test_realtime_mode_runs_and_tracks(tmp_path):
    """realtime: the bridge steps on its timer and applies commands as they come;
    here the loop is slower than dt, so commands arrive late but the arms never
    fall back to holding (stale_after_s) and tracking stays sub-millimetre. The cell
    stays at rest until the first commands: no arm sends a hold before them."""
    seen = {}
    r = run_in_process(
        SCENARIO, ["duration=1.0"], str(tmp_path), timing="realtime", timeout_s=120, inspect=lambda n: seen.update(n)
    )
    assert r["steps"] == 1000 and r["samples"] > 900
    assert r["rms_position_error_m"] < 2e-4  # a sag at the start gave 0.3-0.5 mm
    assert abs(r["internal_force_measured_N"] - 20.0) < 1.0
    holds = _hold_steps(seen)
    assert len(holds) == 2 and all(not by_reason for by_reason in holds.values()), holds
    assert all(a["held_steps"] == 0 for a in r["command_age_steps"].values()), r["command_age_steps"]


def test_capacity_weights_over_the_graph(tmp_path):
    """Arm modules publish their capacities (32) at 20 Hz; the coordinator weights
    G_P^+ with them (33): P is set from them repeatedly, and is diag(1/alpha) of the
    latest alphas. The symmetric transport keeps its accuracy."""
    seen = {}
    r = run_in_process(
        SCENARIO,
        ["duration=0.5", "distribution.weights=capacity"],
        str(tmp_path),
        timeout_s=120,
        inspect=lambda n: seen.update(n),
    )
    core = seen["coordinator"].core
    assert core.capacity_updates >= 5  # 0.5 s at 20 Hz: about ten
    alphas = np.concatenate([core.alphas[a] for a in core.members])
    np.testing.assert_allclose(core.weights, 1.0 / alphas, rtol=1e-12)
    assert not np.allclose(core.weights, 1.0)  # not the configured P = I
    assert r["missed_steps"] == 0 and r["rms_position_error_m"] < 1e-4
    assert abs(r["internal_force_measured_N"] - 20.0) < 0.2


def test_two_cells_side_by_side_on_one_domain(in_process_run, tmp_path):
    """Two complete graphs of the transport in /cell1 (one process per node, from the
    launch script) and /cell2 (in-process), at the same time on this domain: neither
    disturbs the other, each computes to the last bit what the single graph computes.
    Only /diagnostics is shared, by convention; each cell's /clock is its own."""
    from coord_ros.bag import bag_topics, read_bag

    cell1, cell2 = tmp_path / "cell1", tmp_path / "cell2"
    launch = [os.path.join(REPO, "scripts", "launch_graph.sh"), SCENARIO, "--out", str(cell1)]
    procs = [
        subprocess.Popen(
            ["bash", *launch, "--set", "duration=2.0", "--namespace", "/cell1"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        ),
        subprocess.Popen(
            [sys.executable, "-m", "coord_bringup.graph", "run", SCENARIO, "--out", str(cell2)]
            + ["--set", "duration=2.0", "--namespace", "cell2"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        ),
    ]
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err[-3000:]
    ref = np.loadtxt(in_process_run[0] / "timeseries.csv", delimiter=",", skiprows=1)
    for ns, out in (("/cell1", cell1), ("/cell2", cell2)):
        r = json.loads((out / "report.json").read_text())
        assert r["steps"] == 2000 and r["missed_steps"] == 0 and r["rejected_commands"] == 0
        np.testing.assert_array_equal(np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1), ref)
        topics = bag_topics(out / "bag")
        assert f"{ns}/clock" in topics and "/clock" not in topics
        # /diagnostics is shared by convention; /tf and /tf_static are recorded only, absolute as
        # a 3D viewer replaying the bag expects them.
        assert all(t.startswith(ns + "/") for t in topics if t not in ("/diagnostics", "/tf", "/tf_static")), sorted(
            topics
        )
        names = {st.name.split(":")[0] for m in read_bag(out / "bag", ["/diagnostics"]) for st in m.msg.status}
        assert names == {f"{ns}/{n}" for n in ("sim_bridge", "coordinator", "arm_module_left", "arm_module_right")}
