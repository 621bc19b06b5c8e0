"""coordinator: the object-level half of the decentralized law (40)-(43).

Subscribes each arm's /<arm>/contact_odom (or /object/odom when
state_source = object_odom); publishes /<arm>/psi and /<arm>/f_s with the
stamp of the state they were computed from, plus diagnostics.
Parameters: docs/interfaces.md.
"""

from __future__ import annotations

import sys

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import AccelStamped, TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray, String

from coord_common.arm_model import order_joint_state
from coord_common.object_model import state_to_world
from coord_common.stamps import seconds
from coord_coordinator.coordinator import CoordinatorCore
from coord_ros.params import declare_scenario, declare_validated
from coord_ros.rejections import Rejections, Throttle
from coord_ros.ros_io import (
    CONTROL_QOS,
    OBJECT_ESTIMATE,
    STATE_QOS,
    WORLD_FRAME,
    group_to_msg,
    msg_to_pose,
    msg_to_vec6,
    object_estimate_names,
    set_stamp,
    stamp_ns,
    topic,
    vec6_to_msg,
)


class CoordinatorNode(Node):
    def __init__(self, **kwargs):
        super().__init__("coordinator", **kwargs)
        scn = declare_scenario(self)
        source = declare_validated(
            self,
            "state_source",
            "contact_odom",
            "object state from contact_odom (arms' kinematics) or object_odom (/object/odom)",
            lambda v: None if v in ("contact_odom", "object_odom") else "contact_odom or object_odom",
        )
        self.core = CoordinatorCore(scn, source)
        self.names = self.core.all_arms
        self._log = Throttle(1.0)
        self.rejections = Rejections(self.get_logger())
        self.psi_pub, self.fs_pub = {}, {}
        for a in self.names:
            self.psi_pub[a] = self.create_publisher(AccelStamped, topic(a, "psi"), CONTROL_QOS)
            self.fs_pub[a] = self.create_publisher(WrenchStamped, topic(a, "f_s"), CONTROL_QOS)
            self.create_subscription(
                Odometry, topic(a, "contact_odom"), lambda m, a=a: self._on_contact(a, m), CONTROL_QOS
            )
        for a in self.names:  # capacities: P (33) when configured so, and the leave check always
            self.create_subscription(
                WrenchStamped, topic(a, "capacity"), lambda m, a=a: self._on_capacity(a, m), CONTROL_QOS
            )
            self.create_subscription(String, topic(a, "mode"), lambda m, a=a: self._on_mode(a, m), STATE_QOS)
            self.create_subscription(Bool, topic(a, "grasp_state"), lambda m, a=a: self._on_grasp(a, m), STATE_QOS)
        self.group_pub = self.create_publisher(DiagnosticArray, "/coordinator/group", STATE_QOS)
        self._group_version = -1
        self._publish_group()
        if self.core.split.arm_states is not None:
            for a in self.names:
                self.create_subscription(
                    JointState, topic(a, "joint_states"), lambda m, a=a: self._on_js(a, m), CONTROL_QOS
                )
        if source == "object_odom":
            self.create_subscription(Odometry, "/object/odom", self._on_object, CONTROL_QOS)
        self.err_pub = self.create_publisher(TwistStamped, "/coordinator/error", CONTROL_QOS)
        self.fi_pub = self.create_publisher(Float64MultiArray, "/coordinator/internal_force", CONTROL_QOS)
        self.estimate_pub = None  # a parts-matching object: x and xd as estimated, for the report
        if scn.object.joint_names:
            self.estimate_pub = self.create_publisher(JointState, OBJECT_ESTIMATE, CONTROL_QOS)
            self._estimate = JointState()
            self._estimate.header.frame_id = WORLD_FRAME
            self._estimate.name = object_estimate_names(scn.object.joint_names)
        self._psi, self._fs, self._err, self._fi = AccelStamped(), WrenchStamped(), TwistStamped(), Float64MultiArray()
        for m in (self._psi, self._fs, self._err):
            m.header.frame_id = WORLD_FRAME
        self.get_logger().info(f"{scn.name}: coordinating {', '.join(self.names)} (state from {source})")

    def _parse(self, what: str, msg: Odometry):
        try:
            X = msg_to_pose(msg.pose.pose)
            tw = msg_to_vec6(msg.twist.twist.linear, msg.twist.twist.angular)
            if not (np.all(np.isfinite(X.translation)) and np.all(np.isfinite(tw))):
                raise ValueError("non-finite pose or twist")
            return stamp_ns(msg.header.stamp), X, tw
        except ValueError as exc:
            self.rejections.reject(what, exc)
            return None

    def _on_contact(self, arm: str, msg: Odometry) -> None:
        parsed = self._parse(f"/{arm}/contact_odom", msg)
        if parsed is None:
            return
        try:
            out = self.core.on_contact(arm, *parsed)
        except ValueError as exc:
            self.rejections.reject(f"/{arm}/contact_odom", exc)
            return
        self._publish(parsed[0], out)

    def _on_capacity(self, arm: str, msg: WrenchStamped) -> None:
        try:
            changed = self.core.on_capacity(arm, msg_to_vec6(msg.wrench.force, msg.wrench.torque))
            self._publish_group()
            if changed and self._log("weights"):
                self.get_logger().info(f"P from capacities (diagonal): {np.round(self.core.weights, 6).tolist()}")
        except ValueError as exc:
            self.rejections.reject(f"/{arm}/capacity", exc)

    def _on_mode(self, arm: str, msg: String) -> None:
        try:
            self.core.on_mode(arm, msg.data)
        except ValueError as exc:
            self.rejections.reject(f"/{arm}/mode", exc)
        self._publish_group()

    def _on_grasp(self, arm: str, msg: Bool) -> None:
        self.core.on_grasp_state(arm, msg.data)

    def _publish_group(self) -> None:
        group = self.core.group
        if group.version == self._group_version:
            return
        self._group_version = group.version
        msg = DiagnosticArray()
        status = group.group_status()
        group_to_msg(msg, group.stamp, status)
        self.group_pub.publish(msg)
        text = ", ".join(f"{a} {st['status']}" for a, st in status.items())
        self.get_logger().info(f"group at t = {seconds(group.stamp):.3f} s: {text}")

    def _on_js(self, arm: str, msg: JointState) -> None:
        try:
            joint_names = self.core.split.arm_states.models[arm].joint_names
            q, v = order_joint_state(joint_names, msg.name, msg.position, msg.velocity)
        except ValueError as exc:
            self.rejections.reject(f"/{arm}/joint_states", exc)
            return
        self.core.on_joint_state(arm, q, v)

    def _on_object(self, msg: Odometry) -> None:
        parsed = self._parse("/object/odom", msg)
        if parsed is not None:
            self._publish(parsed[0], self.core.on_object_odom(*parsed))

    def _publish(self, ns: int, out) -> None:
        self._publish_group()  # membership first: a dropped arm waits for this or a command
        if out is None:
            return
        dropped = float(np.linalg.norm(out.f_not_internal))
        if dropped > 1e-6 and self._log("not_internal"):
            self.get_logger().warning(
                f"the squeeze request is not all internal: {dropped:.3g} (N, N*m) of it dropped (36)-(39)"
            )
        if self.core.qp_fallbacks and self._log("qp_fallback"):
            self.get_logger().warning(
                f"torque-limited QP infeasible {self.core.qp_fallbacks} times so far: "
                "used G_P^+ instead (the arms clip what exceeds their limits)"
            )
        for m in (self._psi, self._fs, self._err):
            set_stamp(m.header.stamp, ns)
        for i, a in enumerate(self.core.members):
            vec6_to_msg(out.psi[6 * i : 6 * i + 6], self._psi.accel.linear, self._psi.accel.angular)
            vec6_to_msg(out.f_s[6 * i : 6 * i + 6], self._fs.wrench.force, self._fs.wrench.torque)
            self.psi_pub[a].publish(self._psi)
            self.fs_pub[a].publish(self._fs)
        vec6_to_msg(out.error, self._err.twist.linear, self._err.twist.angular)
        self.err_pub.publish(self._err)
        fi = np.zeros(6 * len(self.names))  # 6 per scenario arm, zero outside the group
        for i, a in enumerate(self.core.members):
            j = self.names.index(a)
            fi[6 * j : 6 * j + 6] = out.f_internal[6 * i : 6 * i + 6]
        self._fi.data = fi.tolist()
        self.fi_pub.publish(self._fi)
        if self.estimate_pub is not None:
            position, velocity = state_to_world(*self.core.last_estimate[1:])
            set_stamp(self._estimate.header.stamp, ns)
            self._estimate.position, self._estimate.velocity = position.tolist(), velocity.tolist()
            self.estimate_pub.publish(self._estimate)


def main(argv: list[str] | None = None) -> int:
    from coord_ros.node_main import spin_node

    return spin_node(CoordinatorNode, argv)


if __name__ == "__main__":
    sys.exit(main())
