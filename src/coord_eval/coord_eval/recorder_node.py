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
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray, String

from coord_common.object_model import ObjectModel, root_configuration, root_velocity_from_world
from coord_common.ros_io import (
    CONTROL_QOS,
    LATCHED_QOS,
    STATE_QOS,
    declare_scenario,
    declare_validated,
    msg_to_group,
    msg_to_pose,
    msg_to_vec6,
    stamp_ns,
    topic,
)
from coord_common.trajectory import SE3Trajectory
from coord_sim_bridge.report import RunLog, evaluate_sample, summarize, switch_metrics, write_outputs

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
        self._latest_truth_ns = -1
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
        # Mode switching: group membership by stamp, the gripper, each arm's mode, torque steps.
        start = tuple(a for a in self.names if scn.arms[a].start_mode == "cooperative")
        self._groups: list[tuple[int, tuple[str, ...]]] = [(-1, start)]
        self._attached = {a: scn.arms[a].grasped for a in self.names}
        self._modes: dict[str, str] = {}
        self.switches: list[dict] = []
        self.events: list[dict] = []
        self._effort: dict[str, np.ndarray] = {}
        self._steps: dict[int, float] = {}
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
    def _now(self) -> float:
        """Sim time of the newest truth sample: what a mode change is stamped with."""
        return max(self._latest_truth_ns, self._last_ns, 0) * 1e-9

    def _on_mode(self, arm: str, m: String) -> None:
        before = self._modes.get(arm)
        self._modes[arm] = m.data
        if before is not None and before != m.data:
            self.switches.append({"time": self._now(), "arm": arm, "from": before, "to": m.data})

    def _on_group(self, m: DiagnosticArray) -> None:
        try:
            ns, group = msg_to_group(m)
        except ValueError as exc:
            self.get_logger().error(f"rejected /coordinator/group ({exc})")
            return
        members = tuple(a for a in self.names if group.get(a, {}).get("status", "out") != "out")
        if ns >= self._groups[-1][0] and members != self._groups[-1][1]:
            self._groups.append((ns, members))

    def _members_at(self, ns: int) -> tuple[str, ...]:
        members = self._groups[0][1]
        for stamp, m in self._groups:
            if stamp <= ns:
                members = m
        return members

    def _on_grasp(self, arm: str, m: Bool) -> None:
        self._attached[arm] = bool(m.data)

    def _on_event(self, m: DiagnosticArray) -> None:
        for st in m.status:
            kv = {v.key: v.value for v in st.values}
            try:
                t = float(kv.get("time", "nan"))
            except ValueError:
                self.get_logger().error(f"rejected /sequencer/events: time {kv.get('time')!r}")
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
        ns = stamp_ns(m.header.stamp)
        tau = np.asarray(m.effort)
        prev = self._effort.get(arm)
        self._effort[arm] = tau
        if prev is not None and prev.shape == tau.shape:
            self._steps[ns] = max(self._steps.get(ns, 0.0), float(np.max(np.abs(tau - prev))))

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
        ns = stamp_ns(m.header.stamp)
        self._latest_truth_ns = max(self._latest_truth_ns, ns)
        self._odom[ns] = m
        self._drain()

    def _on_wrench(self, arm: str, m: WrenchStamped) -> None:
        ns = stamp_ns(m.header.stamp)
        self._wrench.setdefault(ns, {})[arm] = msg_to_vec6(m.wrench.force, m.wrench.torque)
        self._drain()

    def _command_for(self, ns: int):
        """The commands of stamp ns - 2 dt, once every group member's has come (zero
        for arms outside the group)."""
        cmd_ns = ns - COMMAND_LAG_STEPS * self.dt_ns
        fs = self._fs.get(cmd_ns, {})
        members = self._members_at(cmd_ns)
        if not all(a in fs for a in members):
            return None
        return {a: fs.get(a, np.zeros(6)) for a in self.names}

    def _drain(self) -> None:
        """Evaluate, in stamp order, every truth sample whose wrenches and command
        have all arrived (topics from different processes arrive in any order)."""
        for ns in sorted(self._odom):
            if len(self._wrench.get(ns, {})) < self.k:
                break
            cmd_ns = ns - COMMAND_LAG_STEPS * self.dt_ns
            if cmd_ns >= 0 and self._members_at(cmd_ns) and self._command_for(ns) is None:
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
            if cmd_ns < 0 or self._members_at(cmd_ns):
                return  # the first steps, before any command
            fs = {a: np.zeros(6) for a in self.names}  # no group: nothing commanded
        W = np.concatenate([w[a] for a in self.names])
        X = msg_to_pose(m.pose.pose)
        tw = msg_to_vec6(m.twist.twist.linear, m.twist.twist.angular)
        self.truth.update(
            root_configuration(X.translation, X.rotation), root_velocity_from_world(X.rotation, tw[:3], tw[3:])
        )
        F_cmd = np.concatenate([fs[a] for a in self.names])
        fi = self._fi.get(cmd_ns, self._fi_last)
        self._fi_last = fi
        attached = np.array([self._attached[a] for a in self.names])
        evaluate_sample(
            self.log,
            ns * 1e-9,
            X,
            self.truth,
            self.traj.sample(ns * 1e-9),
            W,
            F_cmd,
            fi,
            attached=attached,
            torque_step=self._steps.pop(ns, np.nan),
        )
        for old in [k for k in self._steps if k < ns]:
            del self._steps[old]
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
                "joint_torque_rms_Nm": d.get("joint_torque_rms_Nm"),
                "joint_torque_peak_fraction": d.get("joint_torque_peak_fraction"),
            },
        )
        if self.scenario.schedule:
            modes = self.scenario.modes
            self.report.update(
                switch_metrics(
                    self.log,
                    self.switches,
                    window_s=0.5,
                    settle_s=modes.transition_s + 0.1,
                    bound_Nm=modes.torque_step_bound_Nm,
                )
            )
            self.report["group_history"] = [
                {"time": ns * 1e-9, "members": list(m)} for ns, m in self._groups if ns >= 0
            ]
            self.report["schedule_events"] = self.events
            self.report["schedule_as_expected"] = all(
                e["success"] == (e["expect"] == "ok") for e in self.events
            ) and len(self.events) == len(self.scenario.schedule)
        write_outputs(self.out_dir, self.log, self.report, self.scenario)
        self.get_logger().info(f"report written to {self.out_dir}")
        self.done = True
        self.finished.set_result(True)


def main(argv: list[str] | None = None) -> int:
    from coord_common.node_main import spin_node

    return spin_node(RecorderNode, argv, until=lambda n: n.finished, linger_s=0.0)


if __name__ == "__main__":
    sys.exit(main())
