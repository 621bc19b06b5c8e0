"""recorder: evaluates a run from the bridge's truth topics and writes
report.json, timeseries.csv and the plots (evaluation only: no control path
depends on it). The alignment of measurements with commands is the shared
evaluator's (coord_eval.evaluator)."""

from __future__ import annotations

import ast
import sys

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.task import Future
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray, String

from coord_common.modes import OUT
from coord_eval.evaluator import Evaluator
from coord_eval.report import build_report, write_outputs
from coord_ros.params import declare_scenario, declare_validated
from coord_ros.rejections import Rejections
from coord_ros.ros_io import (
    CONTROL_QOS,
    LATCHED_QOS,
    OBJECT_ESTIMATE,
    OBJECT_JOINTS_TRUTH,
    STATE_QOS,
    msg_to_group,
    msg_to_pose,
    msg_to_vec6,
    stamp_ns,
    topic,
)


class RecorderNode(Node):
    def __init__(self, **kwargs):
        super().__init__("recorder", **kwargs)
        self.scenario = scn = declare_scenario(self)
        self.out_dir = declare_validated(
            self,
            "out_dir",
            "",
            "folder for report.json, timeseries.csv, tracking.png",
            lambda v: None if v else "must be set",
        )
        self.runner = declare_validated(self, "runner", "graph", "label of the runner in the report")
        self.names = scn.arm_names
        self.eval = Evaluator(scn)
        self.rejections = Rejections(self.get_logger())
        self._last_fs_ns: int | None = None
        self.diag: dict | None = None
        self.done = False
        self.finished = Future()
        self.report: dict | None = None
        self._odom_sub = None  # last: the bridge waits for this subscriber before stepping
        self._inputs = []
        for a in self.names:
            self.create_subscription(
                WrenchStamped, topic(a, "grasp_wrench_truth"), lambda m, a=a: self._on_wrench(a, m), CONTROL_QOS
            )
            self._inputs.append(
                self.create_subscription(WrenchStamped, topic(a, "f_s"), lambda m, a=a: self._on_fs(a, m), CONTROL_QOS)
            )
        self._inputs.append(
            self.create_subscription(Float64MultiArray, "/coordinator/internal_force", self._on_fi, CONTROL_QOS)
        )
        self.has_joints = bool(scn.object.joint_names)
        self._joints_sub = None
        if self.has_joints:  # a parts-matching object: the coordinator's estimate, compared with the truth
            self._inputs.append(self.create_subscription(JointState, OBJECT_ESTIMATE, self._on_estimate, CONTROL_QOS))
        self._ready_timer = self.create_timer(0.02, self._subscribe_truth_when_ready)
        self.create_subscription(DiagnosticArray, "/sim/diagnostics", self._on_diag, LATCHED_QOS)
        # Mode switching: group membership by stamp, the gripper, each arm's mode, torque steps.
        self._modes: dict[str, str] = {}
        self.switches: list[dict] = []
        self.events: list[dict] = []
        self.create_subscription(DiagnosticArray, "/coordinator/group", self._on_group, STATE_QOS)
        self.create_subscription(DiagnosticArray, "/sequencer/events", self._on_event, STATE_QOS)
        for a in self.names:
            self.create_subscription(String, topic(a, "mode"), lambda m, a=a: self._on_mode(a, m), STATE_QOS)
            self.create_subscription(Bool, topic(a, "grasp_state"), lambda m, a=a: self._on_grasp(a, m), STATE_QOS)
            if scn.schedule:  # applied torques, for the torque step at a switch
                self.create_subscription(
                    JointState, topic(a, "joint_states"), lambda m, a=a: self._on_js(a, m), CONTROL_QOS
                )

    # ------------------------------------------------------------------ mode switching
    def _on_mode(self, arm: str, m: String) -> None:
        before = self._modes.get(arm)
        self._modes[arm] = m.data
        if before is not None and before != m.data:
            self.switches.append({"time": self.eval.now(), "arm": arm, "from": before, "to": m.data})

    def _on_group(self, m: DiagnosticArray) -> None:
        try:
            ns, group = msg_to_group(m)
        except ValueError as exc:
            self.rejections.reject("/coordinator/group", exc)
            return
        self.eval.add_group(ns, tuple(a for a in self.names if group.get(a, {}).get("status", OUT) != OUT))

    def _on_grasp(self, arm: str, m: Bool) -> None:
        self.eval.set_attached(arm, m.data)

    def _on_event(self, m: DiagnosticArray) -> None:
        for st in m.status:
            kv = {v.key: v.value for v in st.values}
            try:
                t = float(kv.get("time", "nan"))
            except ValueError:
                self.rejections.reject("/sequencer/events", f"time {kv.get('time')!r}")
                continue
            self.events.append(
                {
                    "time": t,
                    "arm": st.name,
                    "action": kv.get("action", ""),
                    "value": kv.get("value", ""),
                    "expect": kv.get("expect", ""),
                    "success": kv.get("success") == "true",
                    "message": st.message,
                }
            )

    def _on_js(self, arm: str, m: JointState) -> None:
        self.eval.add_applied_torque(stamp_ns(m.header.stamp), arm, np.asarray(m.effort))

    # The internal-force stamp is not in the message: it follows the f_s of the same step.
    def _on_fs(self, arm: str, m: WrenchStamped) -> None:
        ns = stamp_ns(m.header.stamp)
        self.eval.add_command(ns, arm, msg_to_vec6(m.wrench.force, m.wrench.torque))
        self._last_fs_ns = ns
        self._drain()

    def _on_fi(self, m: Float64MultiArray) -> None:
        if self._last_fs_ns is not None:
            self.eval.add_internal_force(self._last_fs_ns, np.asarray(m.data))

    def _subscribe_truth_when_ready(self) -> None:
        """Only once the coordinator's outputs are matched, so no early command is
        lost (runs stay comparable sample for sample)."""
        if self._odom_sub is None and all(sub.get_publisher_count() >= 1 for sub in self._inputs):
            if self.has_joints:  # before the odometry: the bridge waits for both
                self._joints_sub = self.create_subscription(
                    JointState, OBJECT_JOINTS_TRUTH, self._on_object_joints, CONTROL_QOS
                )
            self._odom_sub = self.create_subscription(Odometry, "/object/odom_truth", self._on_odom, CONTROL_QOS)
            self._ready_timer.cancel()

    def _on_odom(self, m: Odometry) -> None:
        X = msg_to_pose(m.pose.pose)
        tw = msg_to_vec6(m.twist.twist.linear, m.twist.twist.angular)
        self.eval.add_truth(stamp_ns(m.header.stamp), X, tw)
        self._drain()

    def _on_object_joints(self, m: JointState) -> None:
        try:
            self.eval.add_object_joints(stamp_ns(m.header.stamp), np.asarray(m.position), np.asarray(m.velocity))
        except ValueError as exc:
            self.rejections.reject(OBJECT_JOINTS_TRUTH, exc)
            return
        self._drain()

    def _on_estimate(self, m: JointState) -> None:
        n = 6 + len(self.scenario.object.joint_names)
        if len(m.position) != n or len(m.velocity) != n:
            got = f"{len(m.position)} positions, {len(m.velocity)} velocities"
            self.rejections.reject(OBJECT_ESTIMATE, f"{got} for {n}")
            return
        self.eval.add_object_estimate(stamp_ns(m.header.stamp), np.asarray(m.position), np.asarray(m.velocity))

    def _on_wrench(self, arm: str, m: WrenchStamped) -> None:
        self.eval.add_grasp_wrench(stamp_ns(m.header.stamp), arm, msg_to_vec6(m.wrench.force, m.wrench.torque))
        self._drain()

    def _drain(self) -> None:
        self.eval.drain()
        if self.eval.finished:
            self._maybe_finish()

    def _on_diag(self, m: DiagnosticArray) -> None:
        for st in m.status:
            if st.name == "sim_bridge":
                self.diag = {kv.key: ast.literal_eval(kv.value) for kv in st.values}
        self._maybe_finish()

    def _maybe_finish(self) -> None:
        if self.done or self.diag is None or not self.diag.get("done") or self.eval.last_ns < self.eval.final_ns:
            return
        self.report = build_report(self.scenario, self.eval, self.runner, self.diag, self.switches, self.events)
        write_outputs(self.out_dir, self.eval.log, self.report, self.scenario)
        self.get_logger().info(f"report written to {self.out_dir}")
        self.done = True
        self.finished.set_result(True)


def main(argv: list[str] | None = None) -> int:
    from coord_ros.node_main import spin_node

    return spin_node(RecorderNode, argv, until=lambda n: n.finished, linger_s=0.0)


if __name__ == "__main__":
    sys.exit(main())
