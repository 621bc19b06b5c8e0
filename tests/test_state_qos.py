"""State topics' QoS: latched state keeps only its current value (depth 1, as
tf_static); state subscriptions take a publisher with the CLI's default QoS; the
event log keeps every event for a late subscriber."""

from __future__ import annotations

import time

import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from std_msgs.msg import Bool, String

from conftest import scenario_path
from coord_ros.node_main import make_executor
from coord_ros.ros_io import STATE_LOG_QOS, STATE_QOS, STATE_SUB_QOS

CLI_DEFAULT_QOS = QoSProfile(depth=10)  # `ros2 topic pub`: reliable, volatile


@pytest.fixture
def ros():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    nodes = []

    def node(name):
        n = rclpy.create_node(name, context=ctx)
        nodes.append(n)
        ex.add_node(n)
        return n

    ex = make_executor(ctx)
    yield node, ex
    for n in nodes:
        n.destroy_node()
    rclpy.shutdown(context=ctx)


def spin_until(ex, cond, timeout=5.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end and not cond():
        ex.spin_once(timeout_sec=0.02)
    return cond()


def test_a_late_subscriber_gets_the_current_state_only(ros):
    node, ex = ros
    pub = node("arm").create_publisher(String, "/left/mode", STATE_QOS)
    for mode in ("independent", "joining", "cooperative"):
        pub.publish(String(data=mode))
    got = []
    node("echo").create_subscription(String, "/left/mode", lambda m: got.append(m.data), STATE_QOS)
    assert spin_until(ex, lambda: got)
    spin_until(ex, lambda: len(got) > 1, timeout=0.5)
    assert got == ["cooperative"]  # `ros2 topic echo --once` shows the current mode


def test_state_subscriptions_take_a_default_qos_publisher(ros):
    node, ex = ros
    got = []
    sub_node = node("coordinator")
    sub_node.create_subscription(Bool, "/left/grasp_state", lambda m: got.append(m.data), STATE_SUB_QOS)
    cli = node("cli").create_publisher(Bool, "/left/grasp_state", CLI_DEFAULT_QOS)
    latched = node("bridge").create_publisher(Bool, "/left/grasp_state", STATE_QOS)
    assert spin_until(ex, lambda: cli.get_subscription_count() == 1 and latched.get_subscription_count() == 1)
    cli.publish(Bool(data=False))
    latched.publish(Bool(data=True))
    assert spin_until(ex, lambda: len(got) == 2)
    assert sorted(got) == [False, True]


def test_a_transient_local_subscription_misses_a_default_qos_publisher(ros):
    """Why state subscriptions are volatile: transient local requested, volatile offered, no match."""
    node, ex = ros
    got, events = [], []
    from rclpy.event_handler import SubscriptionEventCallbacks

    node("old").create_subscription(
        Bool,
        "/x/grasp_state",
        lambda m: got.append(m),
        STATE_QOS,
        event_callbacks=SubscriptionEventCallbacks(incompatible_qos=events.append),
    )
    cli = node("cli").create_publisher(Bool, "/x/grasp_state", CLI_DEFAULT_QOS)
    assert spin_until(ex, lambda: events)
    cli.publish(Bool(data=True))
    spin_until(ex, lambda: got, timeout=0.5)
    assert got == [] and cli.get_subscription_count() == 0


def test_a_late_subscriber_gets_every_event_of_the_log(ros):
    node, ex = ros
    pub = node("sequencer").create_publisher(String, "/sequencer/events", STATE_LOG_QOS)
    for i in range(14):
        pub.publish(String(data=f"event {i}"))
    got = []
    node("recorder").create_subscription(String, "/sequencer/events", lambda m: got.append(m.data), STATE_LOG_QOS)
    assert spin_until(ex, lambda: len(got) == 14)
    assert got == [f"event {i}" for i in range(14)]


def test_the_arm_module_takes_a_gripper_state_from_the_cli(ros):
    """The node itself: a default-QoS publisher (a real gripper driver, or the CLI)
    reaches the arm module's grasp_state subscription."""
    from coord_arm_module.arm_node import ArmModuleNode

    node, ex = ros
    ctx = ex.context
    arm = ArmModuleNode(
        "arm_module_left",
        context=ctx,
        parameter_overrides=[
            Parameter("scenario_file", value=scenario_path("two_arm_transport")),
            Parameter("arm", value="left"),
        ],
    )
    ex.add_node(arm)
    try:
        assert arm.core.grasped  # the scenario's arms.left.grasped
        cli = node("cli").create_publisher(Bool, "/left/grasp_state", CLI_DEFAULT_QOS)
        assert spin_until(ex, lambda: cli.get_subscription_count() == 1)
        cli.publish(Bool(data=False))
        assert spin_until(ex, lambda: not arm.core.grasped)
    finally:
        ex.remove_node(arm)
        arm.destroy_node()


def test_lockstep_control_subscriptions_keep_all_and_realtime_the_newest():
    """A flood on a control topic must never displace a step's good message in lockstep
    (a keep-last 200 reader lost 6 steps of 4000 at 10 kHz); realtime takes the newest."""
    from rclpy.qos import HistoryPolicy

    from coord_ros.ros_io import contact_sub_qos, control_sub_qos

    for qos in (control_sub_qos("lockstep"), contact_sub_qos("lockstep")):
        assert qos.history == HistoryPolicy.KEEP_ALL
    for qos in (control_sub_qos("realtime"), contact_sub_qos("realtime")):
        assert qos.history == HistoryPolicy.KEEP_LAST and qos.depth == 1
