"""recorder: evaluates a run from the bridge's truth topics and writes
report.json, timeseries.csv and tracking.png (evaluation only: no control
path depends on it).

A wrench measured at t_k was produced by the torques applied over
[t_{k-1}, t_k], which used the coordinator's output stamped t_{k-2}
(docs/timing.md): that is the command it is compared with.
"""

from __future__ import annotations

import ast
import sys

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.task import Future
from std_msgs.msg import Float64MultiArray

from coord_common.object_model import ObjectModel, root_configuration, root_velocity_from_world
from coord_common.ros_io import (
    CONTROL_QOS,
    LATCHED_QOS,
    declare_scenario,
    declare_validated,
    msg_to_pose,
    msg_to_vec6,
    stamp_ns,
    topic,
)
from coord_common.trajectory import SE3Trajectory
from coord_sim_bridge.report import RunLog, evaluate_sample, summarize, write_outputs

COMMAND_LAG_STEPS = 2
GIVE_UP_STEPS = 50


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
        self.truth = ObjectModel.for_arms(scn, self.names)
        self.traj = SE3Trajectory.from_waypoints(scn.waypoints)
        self.dt_ns = int(round(scn.dt * 1e9))
        self.final_ns = int(round(scn.duration / scn.dt)) * self.dt_ns
        self.k = len(self.names)
        self._odom: dict[int, Odometry] = {}
        self._wrench: dict[int, dict[str, np.ndarray]] = {}
        self._fs: dict[int, dict[str, np.ndarray]] = {}
        self._fi: dict[int, np.ndarray] = {}
        self._fi_last = np.zeros(6 * self.k)
        self._last_ns = -1
        self.log = RunLog()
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
        self._ready_timer = self.create_timer(0.02, self._subscribe_truth_when_ready)
        self.create_subscription(DiagnosticArray, "/sim/diagnostics", self._on_diag, LATCHED_QOS)

    # The internal-force stamp is not in the message: it follows the f_s of the same step.
    def _on_fs(self, arm: str, m: WrenchStamped) -> None:
        ns = stamp_ns(m.header.stamp)
        self._fs.setdefault(ns, {})[arm] = msg_to_vec6(m.wrench.force, m.wrench.torque)
        self._last_fs_ns = ns
        self._drain()

    def _on_fi(self, m: Float64MultiArray) -> None:
        ns = getattr(self, "_last_fs_ns", None)
        if ns is not None:
            self._fi[ns] = np.asarray(m.data)

    def _subscribe_truth_when_ready(self) -> None:
        """Only once the coordinator's outputs are matched, so no early command is
        lost (runs stay comparable sample for sample)."""
        if self._odom_sub is None and all(sub.get_publisher_count() >= 1 for sub in self._inputs):
            self._odom_sub = self.create_subscription(Odometry, "/object/odom_truth", self._on_odom, CONTROL_QOS)
            self._ready_timer.cancel()

    def _on_odom(self, m: Odometry) -> None:
        self._odom[stamp_ns(m.header.stamp)] = m
        self._drain()

    def _on_wrench(self, arm: str, m: WrenchStamped) -> None:
        ns = stamp_ns(m.header.stamp)
        self._wrench.setdefault(ns, {})[arm] = msg_to_vec6(m.wrench.force, m.wrench.torque)
        self._drain()

    def _command_for(self, ns: int):
        fs = self._fs.get(ns - COMMAND_LAG_STEPS * self.dt_ns)
        return fs if fs is not None and len(fs) == self.k else None

    def _drain(self) -> None:
        """Evaluate, in stamp order, every truth sample whose wrenches and command
        have all arrived (topics from different processes arrive in any order)."""
        for ns in sorted(self._odom):
            if len(self._wrench.get(ns, {})) < self.k:
                break
            cmd_ns = ns - COMMAND_LAG_STEPS * self.dt_ns
            if cmd_ns >= 0 and self._command_for(ns) is None:
                # Wait for it: topics cross in flight, so only a command well past it
                # (GIVE_UP_STEPS newer) means this one will never come.
                if not (self._fs and max(self._fs) > cmd_ns + GIVE_UP_STEPS * self.dt_ns):
                    break
            self._evaluate(ns, self._odom.pop(ns), self._wrench.pop(ns), self._command_for(ns), cmd_ns)
        if self._odom == {} and self._last_ns >= self.final_ns:
            self._maybe_finish()

    def _evaluate(self, ns: int, m: Odometry, w: dict, fs, cmd_ns: int) -> None:
        self._last_ns = ns
        if fs is None:
            return  # the first steps, before any command
        W = np.concatenate([w[a] for a in self.names])
        X = msg_to_pose(m.pose.pose)
        tw = msg_to_vec6(m.twist.twist.linear, m.twist.twist.angular)
        self.truth.update(
            root_configuration(X.translation, X.rotation), root_velocity_from_world(X.rotation, tw[:3], tw[3:])
        )
        F_cmd = np.concatenate([fs[a] for a in self.names])
        fi = self._fi.get(cmd_ns, self._fi_last)
        self._fi_last = fi
        evaluate_sample(self.log, ns * 1e-9, X, self.truth, self.traj.sample(ns * 1e-9), W, F_cmd, fi)
        for store in (self._fs, self._fi):
            for old in [k for k in store if k < cmd_ns]:
                del store[old]

    def _on_diag(self, m: DiagnosticArray) -> None:
        for st in m.status:
            if st.name == "sim_bridge":
                self.diag = {kv.key: ast.literal_eval(kv.value) for kv in st.values}
        self._maybe_finish()

    def _maybe_finish(self) -> None:
        if self.done or self.diag is None or not self.diag.get("done") or self._last_ns < self.final_ns:
            return
        d = self.diag
        self.report = summarize(
            self.scenario,
            self.log,
            self.runner,
            d["wall_time_s"],
            d["saturated_steps"],
            d["missed_steps"],
            {"median": d["cycle_median_us"], "p99": d["cycle_p99_us"]},
            {
                "rejected_commands": d["rejected_commands"],
                "steps": d["steps"],
                "torque_limit_margin_min": d["torque_limit_margin_min"],
            },
        )
        write_outputs(self.out_dir, self.log, self.report, self.scenario)
        self.get_logger().info(f"report written to {self.out_dir}")
        self.done = True
        self.finished.set_result(True)


def main(argv: list[str] | None = None) -> int:
    from coord_common.node_main import spin_node

    return spin_node(RecorderNode, argv, until=lambda n: n.finished, linger_s=0.0)


if __name__ == "__main__":
    sys.exit(main())
