"""sim_bridge: PyBullet standing in for the hardware, with ros2_control's topics.

Per arm it publishes /<arm>/joint_states and subscribes
/<arm>/effort_controller/commands, as joint_state_broadcaster and a
forward_command_controller on the effort interface do, so that a real driver
replaces this node by remapping alone. Evaluation-only truth topics and the
/<arm>/grasp service are extra. Parameters: docs/interfaces.md.
"""

from __future__ import annotations

import sys
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray
from std_srvs.srv import SetBool

from coord_common.cell import initial_joint_positions
from coord_common.stamps import StepClock
from coord_ros.params import declare_scenario, declare_settle, declare_timing, declare_validated, positive
from coord_ros.peers import PeerGate
from coord_ros.rejections import Rejections, Throttle
from coord_ros.ros_io import (
    CONTROL_QOS,
    LATCHED_QOS,
    OBJECT_JOINTS_TRUTH,
    WORLD_FRAME,
    odom_fill,
    set_stamp,
    topic,
    vec6_to_msg,
)
from coord_sim_bridge.sim import PyBulletCell


class SimBridgeNode(Node):
    def __init__(self, **kwargs):
        super().__init__("sim_bridge", **kwargs)
        self.scenario = scn = declare_scenario(self)
        self.timing = declare_timing(self)
        self.command_timeout = declare_validated(
            self, "command_timeout_s", 0.5, "lockstep: wall time to wait for every arm's command", positive
        )
        self.publish_truth = declare_validated(self, "publish_truth", True, "publish evaluation-only truth topics")
        self.wait_for = [
            t
            for t in declare_validated(
                self, "wait_for_subscribers", [""], "topics that need a subscriber before the first step"
            )
            if t
        ]
        self.attach_at_start = declare_validated(
            self, "attach_at_start", True, "grasp the object at start where the scenario says (arms.<a>.grasped)"
        )
        self.gate = PeerGate(declare_settle(self, 0.3))
        gui = declare_validated(self, "gui", bool(scn.sim.gui), "PyBullet GUI instead of DIRECT")
        self.names = scn.arm_names
        q0 = {a: initial_joint_positions(scn, a) for a in self.names}
        self.cell = PyBulletCell(scn, q0, gui=gui)
        if self.attach_at_start:
            for a in self.names:
                if scn.arms[a].grasped:
                    self.cell.attach(a)
        self.clock = StepClock(scn.dt)
        self.dt_ns = self.clock.dt_ns
        self.n_steps = self.clock.steps_in(scn.duration)
        self.k = 0
        self.done = False
        self.finished = Future()  # completes when the scenario's duration is simulated
        self.started = False
        self._throttle = Throttle(1.0)

        self.js_pub, self.wrench_pub, self.cmd_sub, self.grasp_pub = {}, {}, {}, {}
        self.joint_names = {a: self.cell.arms[a]["names"] for a in self.names}
        self.last_cmd = {a: np.zeros(len(self.joint_names[a])) for a in self.names}
        self.received: set[str] = set()
        self._js_msgs = {}
        for a in self.names:
            self.js_pub[a] = self.create_publisher(JointState, topic(a, "joint_states"), CONTROL_QOS)
            self.cmd_sub[a] = self.create_subscription(
                Float64MultiArray,
                topic(a, "effort_controller/commands"),
                lambda msg, a=a: self._on_command(a, msg),
                CONTROL_QOS,
            )
            self.wrench_pub[a] = self.create_publisher(WrenchStamped, topic(a, "grasp_wrench_truth"), CONTROL_QOS)
            self.create_service(SetBool, topic(a, "grasp"), lambda req, resp, a=a: self._on_grasp(a, req, resp))
            self.grasp_pub[a] = self.create_publisher(Bool, topic(a, "grasp_state"), LATCHED_QOS)
            self.grasp_pub[a].publish(Bool(data=self.cell.is_attached(a)))
            m = JointState()
            m.name = list(self.joint_names[a])
            self._js_msgs[a] = m
        self.odom_pub = self.create_publisher(Odometry, "/object/odom_truth", CONTROL_QOS)
        # A parts-matching object: each moving joint's position and velocity (evaluation only).
        self.object_joint_names = list(scn.object.joint_names)
        self.joints_pub = None
        if self.object_joint_names:
            self.joints_pub = self.create_publisher(JointState, OBJECT_JOINTS_TRUTH, CONTROL_QOS)
            self._joints_msg = JointState()
            self._joints_msg.name = self.object_joint_names
        self.clock_pub = self.create_publisher(Clock, "/clock", CONTROL_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/sim/diagnostics", LATCHED_QOS)
        self._odom = Odometry()
        self._wrench = WrenchStamped()
        self._wrench.header.frame_id = WORLD_FRAME
        self._clock_msg = Clock()

        self.missed_steps = 0
        self.rejections = Rejections(self.get_logger())
        self.cycle_s: list[float] = []
        self._t_pub = 0.0
        self._wall0 = None
        self.create_timer(0.005, self._poll)
        self.get_logger().info(
            f"{scn.name}: {len(self.names)} arms, dt = {scn.dt * 1e3:g} ms, {self.n_steps} steps, {self.timing}"
        )

    # ------------------------------------------------------------------ start
    def _peers_ready(self) -> bool:
        for a in self.names:
            if self.cmd_sub[a].get_publisher_count() < 1 or self.js_pub[a].get_subscription_count() < 1:
                return False
        return all(self.count_subscribers(t) >= 1 for t in self.wait_for)

    def _poll(self) -> None:
        now = time.monotonic()
        if not self.started:
            if not self.gate.update(self._peers_ready(), now):
                return
            self.started = True
            self._wall0 = now
            self.get_logger().info("all peers present: stepping")
            if self.timing == "realtime":
                self.create_timer(self.scenario.dt, self._realtime_step)
            self._publish_state()
            return
        if self.timing == "lockstep" and not self.done and now - self._t_pub > self.command_timeout:
            missing = sorted(set(self.names) - self.received)
            self.missed_steps += 1
            n = self._throttle("missed")
            if n:
                self.get_logger().error(
                    f"step {self.k}: no command from {missing} within "
                    f"{self.command_timeout:g} s; stepping with the last ({n} missed)"
                )
            self._step()

    # ------------------------------------------------------------------ io
    def _on_command(self, arm: str, msg: Float64MultiArray) -> None:
        tau = np.asarray(msg.data, dtype=float)
        n = len(self.joint_names[arm])
        problem = None
        if tau.shape != (n,):
            problem = f"{len(tau)} values for {n} joints"
        elif not np.all(np.isfinite(tau)):
            problem = "non-finite values"
        if problem:
            self.rejections.reject(
                f"/{arm}/effort_controller/commands", problem, "the last safe command stays in force"
            )
            return
        self.last_cmd[arm] = tau
        if self.timing == "lockstep" and self.started and not self.done:
            self.received.add(arm)
            if len(self.received) == len(self.names):
                self._step()

    def _on_grasp(self, arm: str, req, resp):
        """The gripper (the cell's rules): close only near the grasp frame, or open."""
        resp.success, resp.message = self.cell.grip(arm, bool(req.data))
        self.grasp_pub[arm].publish(Bool(data=self.cell.is_attached(arm)))
        if resp.success:
            self.get_logger().info(resp.message)
        else:
            self.get_logger().warning(resp.message)
        return resp

    def _publish_state(self) -> None:
        ns = self.clock.stamp(self.k)
        # Joint states first: they start the critical path (arm modules).
        for a in self.names:
            q, v, eff = self.cell.joint_state(a)
            m = self._js_msgs[a]
            set_stamp(m.header.stamp, ns)
            m.position, m.velocity, m.effort = q.tolist(), v.tolist(), eff.tolist()
            self.js_pub[a].publish(m)
        self._t_pub = time.monotonic()
        self._clock_msg.clock.sec, self._clock_msg.clock.nanosec = divmod(ns, 1_000_000_000)
        self.clock_pub.publish(self._clock_msg)
        if self.publish_truth:
            X, tw = self.cell.object_state()
            odom_fill(self._odom, ns, "object", X, tw)
            self.odom_pub.publish(self._odom)
            if self.joints_pub is not None:
                q, v = self.cell.object_joint_state()
                set_stamp(self._joints_msg.header.stamp, ns)
                self._joints_msg.position, self._joints_msg.velocity = q.tolist(), v.tolist()
                self.joints_pub.publish(self._joints_msg)
            set_stamp(self._wrench.header.stamp, ns)
            for a in self.names:
                vec6_to_msg(self.cell.grasp_wrench(a), self._wrench.wrench.force, self._wrench.wrench.torque)
                self.wrench_pub[a].publish(self._wrench)

    def _step(self) -> None:
        now = time.monotonic()
        self.cycle_s.append(now - self._t_pub)
        for a in self.names:
            self.cell.apply_torques(a, self.last_cmd[a])
        self.cell.step()
        self.k += 1
        self.received.clear()
        if self.k >= self.n_steps:
            self._finish()
            return
        self._publish_state()
        if self.k % max(1, self.n_steps // 10) == 0:
            self.get_logger().info(f"t = {self.k * self.scenario.dt:.2f} s")

    def _realtime_step(self) -> None:
        if not self.done:
            self._step()

    def _finish(self) -> None:
        self._publish_state()  # the final state, for the recorder
        self.done = True
        self.publish_diagnostics()
        self.finished.set_result(True)
        self.get_logger().info(f"done: {self.k} steps, {self.missed_steps} missed")

    def diagnostics(self) -> dict:
        cyc = np.asarray(self.cycle_s) if self.cycle_s else np.zeros(1)
        wall = (time.monotonic() - self._wall0) if self._wall0 else 0.0
        return {
            "steps": self.k,
            "missed_steps": self.missed_steps,
            "rejected_commands": self.rejections.total,
            **self.cell.actuation_summary(),
            "wall_time_s": wall,
            "done": self.done,
            "cycle_median_us": float(np.median(cyc) * 1e6),
            "cycle_p99_us": float(np.percentile(cyc, 99) * 1e6),
        }

    def publish_diagnostics(self) -> None:
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        st = DiagnosticStatus(
            name="sim_bridge",
            hardware_id="pybullet",
            level=DiagnosticStatus.OK,
            message="done" if self.done else "running",
        )
        st.values = [KeyValue(key=k, value=repr(v)) for k, v in self.diagnostics().items()]
        msg.status = [st]
        self.diag_pub.publish(msg)

    def destroy_node(self):
        self.cell.close()
        return super().destroy_node()


def main(argv: list[str] | None = None) -> int:
    from coord_ros.node_main import spin_node

    return spin_node(SimBridgeNode, argv, until=lambda n: n.finished)


if __name__ == "__main__":
    sys.exit(main())
