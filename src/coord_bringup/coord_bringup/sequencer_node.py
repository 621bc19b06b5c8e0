"""sequencer: plays a scenario's `schedule:` on sim time (/clock, from the run's start): tool targets
on /<arm>/tool_target, the gripper through /<arm>/grasp, and mode switches
through /<arm>/set_cooperative. Each outcome is logged and published on
/sequencer/events (diagnostic_msgs/DiagnosticArray, transient local).
Parameters: docs/interfaces.md.
"""

from __future__ import annotations

import sys

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_srvs.srv import SetBool

from coord_bringup.sequence import Outcome, Sequence, sequencer_health
from coord_common.hardware import clock_origin_ns
from coord_common.stamps import seconds
from coord_ros.diagnostics import DIAGNOSTIC_PERIOD, NodeDiagnostics
from coord_ros.params import OVERRIDES, RECORD_DIR, SCENARIO_FILE, NodeParameters, declare_parameters
from coord_ros.recording import NodeRecording
from coord_ros.ros_io import (
    CONTROL_QOS,
    STATE_LOG_QOS,
    WORLD_FRAME,
    pose_to_msg,
    set_stamp,
    stamp_ns,
    topic,
)

PARAMETERS = NodeParameters(
    node="sequencer",
    package="coord_bringup",
    executable="sequencer",
    summary="Plays a scenario's schedule: at each event's sim time (/clock) a tool target, a grasp or a "
    "mode switch; each outcome on /sequencer/events.",
    params=(SCENARIO_FILE, OVERRIDES, RECORD_DIR, DIAGNOSTIC_PERIOD),
    example="--ros-args -p scenario_file:=handover",
)


class SequencerNode(Node):
    PARAMETERS = PARAMETERS

    def __init__(self, **kwargs):
        super().__init__("sequencer", **kwargs)
        p = declare_parameters(self, PARAMETERS)
        scn = p.scenario
        self.seq = Sequence(scn)
        arms = sorted({e.arm for e in scn.schedule})
        self.target_pub = {a: self.create_publisher(PoseStamped, topic(a, "tool_target"), CONTROL_QOS) for a in arms}
        self.grasp_cli = {a: self.create_client(SetBool, topic(a, "grasp")) for a in arms}
        self.coop_cli = {a: self.create_client(SetBool, topic(a, "set_cooperative")) for a in arms}
        self.events_pub = self.create_publisher(DiagnosticArray, "sequencer/events", STATE_LOG_QOS)
        self.rec = rec = NodeRecording(self, p.record_dir)
        self._rec_events = rec.channel("sequencer/events", DiagnosticArray, STATE_LOG_QOS)
        self._rec_target = {a: rec.channel(topic(a, "tool_target"), PoseStamped, CONTROL_QOS) for a in arms}
        # The run starts at /clock's origin (the stand-in driver's step 0), or at the first /clock seen.
        self._clock0 = clock_origin_ns(scn)
        self.create_subscription(Clock, "/clock", self._on_clock, CONTROL_QOS)
        self._clock_ns: int | None = None
        self._deferred: list = []  # due events waiting for their arm's previous call
        self._pending: dict[str, bool] = {}  # arm -> a service call of its is unanswered
        self.diag_updater = NodeDiagnostics(  # /diagnostics at 1 Hz
            self, lambda: sequencer_health(self.seq, self._clock_ns is not None), scn.name, lambda: self._clock_ns, rec
        )
        self.get_logger().info(f"{scn.name}: {len(self.seq.events)} scheduled events")

    def _on_clock(self, msg: Clock) -> None:
        ns = self._clock_ns = stamp_ns(msg.clock)
        if self._clock0 is None:
            self._clock0 = ns
        t = seconds(ns - self._clock0)
        # An arm's service calls go one at a time, in order: a request waits for the arm's
        # previous one to be answered (a loaded machine answers a grasp late, and the join
        # that follows it must not overtake it).
        self._deferred.extend(self.seq.due(t))
        waiting = []
        for ev in self._deferred:
            if (ev.action != "target" and self._pending.get(ev.arm)) or any(w.arm == ev.arm for w in waiting):
                waiting.append(ev)
                continue
            self._issue(ev, t, ns)
        self._deferred = waiting

    def _issue(self, ev, t: float, ns: int) -> None:
        out = self.seq.record(t, ev)
        if ev.action == "target":
            if self.target_pub[ev.arm].get_subscription_count() < 1:
                self._done(out, False, f"no subscriber on /{ev.arm}/tool_target: target not sent")
                return
            m = PoseStamped()
            set_stamp(m.header.stamp, ns)
            m.header.frame_id = WORLD_FRAME
            pose_to_msg(self.seq.target_of(ev), m.pose)
            self.target_pub[ev.arm].publish(m)
            self.rec.record(self._rec_target[ev.arm], m)
            self._done(out, True, "target sent")
            return
        cli = (self.grasp_cli if ev.action == "grasp" else self.coop_cli)[ev.arm]
        if not cli.service_is_ready():
            self._done(out, False, f"service {cli.srv_name} not available")
            return
        self._pending[ev.arm] = True
        future = cli.call_async(SetBool.Request(data=bool(ev.value)))
        future.add_done_callback(lambda f, out=out: self._answered(out, f))

    def _answered(self, out: Outcome, future) -> None:
        self._pending[out.arm] = False
        self._done(out, future.result().success, future.result().message)

    def _done(self, out: Outcome, success: bool, message: str) -> None:
        out.success, out.message = bool(success), message
        text = f"t = {out.time:.3f} s {out.arm} {out.action} {out.value}: {message}"
        if out.as_expected:
            self.get_logger().info(text + ("" if out.expect == "ok" else " (refusal expected)"))
        else:
            self.get_logger().error(text + f" (expected {out.expect})")
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = [
            DiagnosticStatus(
                level=DiagnosticStatus.OK if out.as_expected else DiagnosticStatus.ERROR,
                name=out.arm,
                message=message,
                values=[
                    KeyValue(key="time", value=f"{out.time:.6f}"),
                    KeyValue(key="action", value=out.action),
                    KeyValue(key="value", value=out.value),
                    KeyValue(key="expect", value=out.expect),
                    KeyValue(key="success", value=str(out.success).lower()),
                ],
            )
        ]
        self.events_pub.publish(msg)
        self.rec.record(self._rec_events, msg, int(round(out.time * 1e9)))

    def destroy_node(self):
        self.rec.close()
        return super().destroy_node()


def main(argv: list[str] | None = None) -> int:
    from coord_ros.node_main import spin_node

    return spin_node(SequencerNode, argv)


if __name__ == "__main__":
    sys.exit(main())
