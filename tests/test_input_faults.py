"""Bad input from a stranger, through the real graph (real DDS, real PyBullet): a
separate node publishes into the running two-arm transport, as a new user would.
Each message is rejected and logged; none does lasting harm (docs/safety.md)."""

from __future__ import annotations

import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from conftest import scenario_path
from coord_bringup import bad_input
from coord_bringup.graph import run_in_process
from coord_ros.ros_io import CONTACT_STATE_QOS, CONTROL_QOS, STATE_QOS

pytestmark = pytest.mark.slow


class Stranger:
    """Publishes one message at a time from a node of its own, at given steps: each
    publisher is created, waits to be matched, publishes, and is destroyed."""

    def __init__(self, plan):
        self.plan = sorted(plan, key=lambda p: p[0])  # (step, topic, type, qos, make(nodes) -> [msgs])
        self.node = None
        self.current = None  # (publisher, messages, topic)
        self.done_at: tuple | None = None  # (publisher, wall time to destroy it)
        self.sent: list[str] = []

    def __call__(self, nodes: dict, executor: object) -> None:
        bridge = nodes["sim_bridge"]
        if self.node is None:
            import rclpy

            self.node = rclpy.create_node("stranger", context=bridge.context)
        if self.done_at is not None:  # let reliable delivery finish before leaving
            if time.monotonic() >= self.done_at[1]:
                self.node.destroy_publisher(self.done_at[0])
                self.done_at = None
            return
        if self.current is not None:
            pub, msgs, name = self.current
            if pub.get_subscription_count() >= 1:
                for m in msgs:
                    pub.publish(m)
                self.sent.append(name)
                self.done_at = (pub, time.monotonic() + 0.3)
                self.current = None
            return
        if self.plan and bridge.k >= self.plan[0][0]:
            _, name, ty, qos, make = self.plan.pop(0)
            self.current = (self.node.create_publisher(ty, name, qos), make(nodes), name)


def test_a_stranger_cannot_derail_the_carry(tmp_path):
    left_names = []

    def future_joint_state(nodes):
        core = nodes["arm_module_left"].core
        left_names[:] = core.joint_names
        return [bad_input.future_joint_state(core.joint_names, core.model.q, core.last_state_ns)]

    def huge_effort(nodes):
        return [bad_input.huge_effort(7)]

    def spoofed_group(nodes):
        core = nodes["coordinator"].core
        return [bad_input.spoofed_group(core.last_stamp, core.group.group_status(), ["left"])]

    def far_contact(nodes):
        return [bad_input.far_contact(nodes["arm_module_right"].core.last_state_ns + 10**6)]

    def future_contacts(nodes):
        ns = nodes["arm_module_right"].core.last_state_ns
        X = nodes["arm_module_right"].core.model.tool_pose
        return [bad_input.future_contact(ns + k * 10**6, X.translation.tolist()) for k in range(2)]

    def huge_psi(nodes):
        return [bad_input.huge_psi_command(nodes["arm_module_left"].core.last_state_ns)]

    stranger = Stranger(
        [
            (1000, "/left/joint_states", JointState, CONTROL_QOS, future_joint_state),
            (1300, "/left/effort_controller/commands", Float64MultiArray, CONTROL_QOS, huge_effort),
            (1600, "/coordinator/group", DiagnosticArray, STATE_QOS, spoofed_group),
            # contact_state is subscribed with a liveliness lease: only a publisher offering
            # one (as the arm module does) is matched at all.
            (1900, "/right/contact_state", JointState, CONTACT_STATE_QOS, far_contact),
            (2200, "/right/contact_state", JointState, CONTACT_STATE_QOS, future_contacts),
            (2500, "/left/command", JointState, CONTROL_QOS, huge_psi),
        ]
    )
    seen = {}

    def inspect(nodes):
        seen.update({k: n for k, n in nodes.items()})
        seen["rejected"] = {k: dict(n.rejections.by_topic) for k, n in nodes.items() if hasattr(n, "rejections")}
        seen["mode_changes"] = {k: list(n.core.mode_changes) for k, n in nodes.items() if k.startswith("arm_module")}
        seen["group_changes"] = list(nodes["coordinator"].core.group.changes)
        seen["rejected_contacts"] = dict(nodes["coordinator"].core.rejected_contacts)

    r = run_in_process(
        scenario_path("two_arm_transport"),
        ["duration=3.5"],
        str(tmp_path / "run"),
        timeout_s=300,
        during=stranger,
        inspect=inspect,
    )
    assert len(stranger.sent) == 6, stranger.sent
    rej = seen["rejected"]
    assert rej["arm_module_left"].get("left/joint_states", 0) >= 1
    assert rej["sim_bridge"].get("left/effort_controller/commands", 0) >= 1
    assert rej["arm_module_left"].get("coordinator/group", 0) >= 1  # a stranger speaking for the coordinator
    assert seen["rejected_contacts"].get("right", 0) >= 1  # 1e12 m: its prediction used instead
    assert rej["coordinator"].get("right/contact_state", 0) >= 3  # the far one, and the two future ones
    assert rej["arm_module_left"].get("left/command", 0) >= 1
    # The report carries each node's per-topic counters, from its last /diagnostics.
    counters = r["rejections"]
    assert counters["/arm_module_left: arm module"]["left/joint_states"] == rej["arm_module_left"]["left/joint_states"]
    assert counters["/sim_bridge: hardware stand-in"]["left/effort_controller/commands"] >= 1
    # No lasting harm: the arms stayed in the group, the loop never missed a step,
    # and the object stayed on its path with no torque step.
    assert seen["mode_changes"] == {"arm_module_left": [], "arm_module_right": []}
    assert seen["group_changes"] == []
    assert r["missed_steps"] == 0
    assert r["max_position_error_m"] < 1e-4 and r["rms_position_error_m"] < 3e-5
    assert r["max_torque_step_Nm"] < 1.0
