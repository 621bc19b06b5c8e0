"""Bad input for the graph's subscribed topics, built in one place: malformed or
implausible messages a stranger might send (docs/safety.md).

tests/test_input_faults.py sends a few of them, one at a time, into the in-process
graph; coord_bringup.flood floods them into a running multi-process graph (the
benchmark's `flood` part, coord_bringup.bench). Commands are built with
coord_ros.ros_io.command_fill, so a change of the command layout carries over.

Every message here must be refused by the node that takes it, whatever the current
step: future stamps are FUTURE_NS past any stamp a run reaches, values are non-finite
or far beyond the limits, layouts are wrong. Nothing here is plausible enough to be
taken for the owner's message (a plausible command at the current stamp would be).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray, String

from coord_ros.ros_io import (
    COMMAND,
    CONTACT_STATE,
    CONTACT_STATE_QOS,
    CONTROL_QOS,
    STATE_SUB_QOS,
    WORLD_FRAME,
    command_fill,
    group_to_msg,
    set_stamp,
    topic,
)

FUTURE_NS = 1000 * 10**9  # 1000 s: past the end of any run
NAN = float("nan")


def joint_state(names, values, ns: int, frame: str = WORLD_FRAME, velocity=None) -> JointState:
    m = JointState()
    m.header.frame_id = frame
    set_stamp(m.header.stamp, ns)
    m.name = list(names)
    m.position = [float(x) for x in values]
    if velocity is not None:
        m.velocity = [float(x) for x in velocity]
    return m


# ---------------------------------------------------------------- <arm>/joint_states (driver -> arm module)
def future_joint_state(names, q, ns: int) -> JointState:
    """A plausible state (the arm's names and positions, at rest) stamped FUTURE_NS ahead."""
    return joint_state(names, q, ns + FUTURE_NS, frame="", velocity=[0.0] * len(names))


def nan_joint_state(names, ns: int) -> JointState:
    return joint_state(names, [NAN] * len(names), ns, frame="", velocity=[0.0] * len(names))


def wrong_layout_joint_state(names, ns: int) -> JointState:
    """Joints of another robot: names that are not the arm's, one value short."""
    return joint_state([f"not_{n}" for n in names][:-1] or ["not_a_joint"], [0.0] * max(1, len(names) - 1), ns, "")


# ---------------------------------------------------------------- <arm>/effort_controller/commands (-> driver)
def huge_effort(n: int) -> Float64MultiArray:
    return Float64MultiArray(data=[1e12] * n)


def nan_effort(n: int) -> Float64MultiArray:
    return Float64MultiArray(data=[NAN] * n)


def short_effort(n: int) -> Float64MultiArray:
    return Float64MultiArray(data=[0.0] * max(0, n - 1))


# ---------------------------------------------------------------- <arm>/command (coordinator -> arm module)
def command(ns: int, psi, f_s) -> JointState:
    m = JointState()
    command_fill(m, ns, np.asarray(psi, dtype=float), np.asarray(f_s, dtype=float))
    return m


def huge_psi_command(ns: int) -> JointState:
    """ψ of 1e12: refused by the arm module's torque check (the last plausible command used)."""
    return command(ns, [1e12] * 6, [0.0] * 6)


def nan_command(ns: int) -> JointState:
    return command(ns, [NAN] * 6, [0.0] * 6)


def future_command(ns: int) -> JointState:
    """A harmless command stamped FUTURE_NS ahead: refused as from the future."""
    return command(ns + FUTURE_NS, [0.0] * 6, [0.0] * 6)


def wrong_layout_command(ns: int) -> JointState:
    return joint_state(list(reversed(COMMAND)), [0.0] * len(COMMAND), ns)


# ---------------------------------------------------------------- <arm>/contact_state (arm module -> coordinator)
def far_contact(ns: int) -> JointState:
    """A contact 1e12 m away."""
    return joint_state(CONTACT_STATE, [1e12, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0], ns)


def future_contact(ns: int, position=(0.0, 0.0, 0.0)) -> JointState:
    """A contact at rest at `position`, stamped FUTURE_NS ahead."""
    return joint_state(CONTACT_STATE, [*position, 0, 0, 0, 1, *([0] * 6)], ns + FUTURE_NS)


def nan_contact(ns: int) -> JointState:
    return joint_state(CONTACT_STATE, [NAN] * len(CONTACT_STATE), ns)


# ---------------------------------------------------------------- state topics (strict: a stranger is ignored)
def spoofed_group(ns: int, status: dict[str, dict], arms_out) -> DiagnosticArray:
    """/coordinator/group with `arms_out` said to be out of the group."""
    status = {a: dict(st, status="out") if a in arms_out else st for a, st in status.items()}
    m = DiagnosticArray()
    group_to_msg(m, ns, status)
    return m


def nan_capacity(ns: int) -> WrenchStamped:
    m = WrenchStamped()
    m.header.frame_id = WORLD_FRAME
    set_stamp(m.header.stamp, ns)
    m.wrench.force.x = m.wrench.torque.z = NAN
    return m


def bogus_mode() -> String:
    return String(data="bogus")


def spoofed_grasp_state() -> Bool:
    """The gripper said to be open."""
    return Bool(data=False)


def nan_tool_target(ns: int) -> PoseStamped:
    m = PoseStamped()
    m.header.frame_id = WORLD_FRAME
    set_stamp(m.header.stamp, ns)
    m.pose.position.x = NAN
    m.pose.orientation.w = 1.0
    return m


def foreign_frame_tool_target(ns: int) -> PoseStamped:
    m = nan_tool_target(ns)
    m.header.frame_id = "map"
    m.pose.position.x = 0.5
    return m


def future_clock() -> Clock:
    m = Clock()
    m.clock.sec = FUTURE_NS // 10**9
    return m


# ---------------------------------------------------------------- every subscribed topic
@dataclass
class FloodTopic:
    """One topic to flood: its (relative) name, type, the publisher's QoS, the
    messages sent in turn, and who subscribes to it (what refuses them, and how)."""

    name: str
    msg_type: type
    qos: object
    messages: list = field(default_factory=list)
    taken_by: str = ""


@dataclass
class ArmSeen:
    """What a flooder knows of an arm: its driver's joint names and positions, a stamp,
    its effort topic and joint count."""

    joint_names: list[str]
    q: list[float]
    stamp_ns: int
    command_topic: str = "effort_controller/commands"


def flood_plan(arms: dict[str, ArmSeen]) -> list[FloodTopic]:
    """Bad messages for every topic the two_arm_transport graph's nodes subscribe to
    (per arm: joint_states, command, tool_target, grasp_state, effort commands,
    contact_state, capacity, mode; and coordinator/group, /clock)."""
    plan = []
    status = {a: {"status": "cooperative", "can_leave": True, "share_scale": 1.0, "note": ""} for a in arms}
    for a, seen in arms.items():
        ns, names, n = seen.stamp_ns, seen.joint_names, len(seen.joint_names)
        plan += [
            FloodTopic(
                topic(a, "joint_states"),
                JointState,
                CONTROL_QOS,
                [
                    future_joint_state(names, seen.q, ns),
                    nan_joint_state(names, ns),
                    wrong_layout_joint_state(names, ns),
                ],
                f"arm_module_{a}: checked (stamp, bounds, layout)",
            ),
            FloodTopic(
                topic(a, "command"),
                JointState,
                CONTROL_QOS,
                [future_command(ns), nan_command(ns), wrong_layout_command(ns)],
                f"arm_module_{a}: checked (stamp, finite, layout)",
            ),
            FloodTopic(
                topic(a, seen.command_topic),
                Float64MultiArray,
                CONTROL_QOS,
                [huge_effort(n), nan_effort(n), short_effort(n)],
                "sim_bridge: checked as a driver would",
            ),
            FloodTopic(
                topic(a, "contact_state"),
                JointState,
                CONTACT_STATE_QOS,  # the coordinator's subscription asks for a liveliness lease
                [future_contact(ns), nan_contact(ns), far_contact(ns + FUTURE_NS)],
                "coordinator: checked (stamp, finite)",
            ),
            FloodTopic(
                topic(a, "tool_target"),
                PoseStamped,
                CONTROL_QOS,
                [nan_tool_target(ns), foreign_frame_tool_target(ns)],
                f"arm_module_{a}: checked (frame, finite, mode)",
            ),
            FloodTopic(
                topic(a, "grasp_state"),
                Bool,
                STATE_SUB_QOS,
                [spoofed_grasp_state()],
                f"arm_module_{a}, coordinator: strict, ignored while a stranger speaks",
            ),
            FloodTopic(
                topic(a, "capacity"),
                WrenchStamped,
                CONTROL_QOS,
                [nan_capacity(ns)],
                "coordinator: strict, ignored while a stranger speaks",
            ),
            FloodTopic(
                topic(a, "mode"),
                String,
                STATE_SUB_QOS,
                [bogus_mode()],
                "coordinator: strict, ignored while a stranger speaks",
            ),
        ]
    ns = min(s.stamp_ns for s in arms.values())
    plan += [
        FloodTopic(
            "coordinator/group",
            DiagnosticArray,
            STATE_SUB_QOS,
            [spoofed_group(ns, status, list(arms))],
            "arm modules: strict, ignored while a stranger speaks",
        ),
        FloodTopic("/clock", Clock, CONTROL_QOS, [future_clock()], "coordinator: a sign of the driver only"),
    ]
    return plan
