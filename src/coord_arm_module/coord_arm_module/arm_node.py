"""arm_module: one arm's half of the decentralized law (44), as a ROS 2 node.

Run one per arm, named arm_module_<arm> in the cell's namespace (parameter `arm`
names it in the scenario). On each <arm>/joint_states it publishes
<arm>/contact_state, then the effort command from the coordinator's
<arm>/command (psi and F_s in one message). Parameters: docs/interfaces.md.

It watches the coordinator's liveliness on coordinator/group (coord_ros.coordinator_liveliness):
in lockstep it waits for the coordinator's output as long as the coordinator is
alive, and holds the grasp once it is lost (docs/safety.md). On <arm>/path_time
(latched) it says where along the path it holds, so that a coordinator started anew
resumes from there (docs/modes.md, "A coordinator restarted").
"""

from __future__ import annotations

import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.node import Node
from rclpy.task import Future
from sensor_msgs.msg import JointState, TimeReference
from std_msgs.msg import Bool, Float64MultiArray, String

from coord_arm_module.arm_module import ArmModuleCore, GroupNotice, InputError, StepResult
from coord_arm_module.health import arm_module_health
from coord_common.cell import initial_joint_positions
from coord_common.modes import GRASP_HOLD, HOLD, PATH_COMMANDED, PATH_HELD, PATH_IDLE
from coord_ros.cdr import CdrError, Float64ArrayEncoder, JointStateDecoder
from coord_ros.coordinator_liveliness import COORDINATOR_WATCHED_TOPIC, PublisherLiveliness
from coord_ros.diagnostics import DIAGNOSTIC_PERIOD, NodeDiagnostics
from coord_ros.params import (
    OVERRIDES,
    RECORD_DIR,
    SCENARIO_FILE,
    TIMING,
    NodeParameters,
    Param,
    declare_parameters,
    nonnegative,
    positive,
    settle,
)
from coord_ros.peers import DriverWatch, PeerGate, TopicSpeakers, driver_lost, steady_clock
from coord_ros.recording import NodeRecording
from coord_ros.rejections import Rejections
from coord_ros.ros_io import (
    CONTACT_STATE_QOS,
    CONTROL_QOS,
    STATE_QOS,
    STATE_SUB_QOS,
    WORLD_FRAME,
    contact_state_encoder,
    contact_state_values,
    control_sub_qos,
    decode_command,
    msg_to_group,
    msg_to_pose,
    path_time_fill,
    set_stamp,
    topic,
    vec6_to_msg,
)

PARAMETERS = NodeParameters(
    node="arm_module",
    package="coord_arm_module",
    executable="arm_module",
    summary="One arm's module of Hsu's decentralized law (44), and independent mode (46); one per arm, "
    "named arm_module_<arm> in the cell's namespace.",
    params=(
        SCENARIO_FILE,
        OVERRIDES,
        Param(
            "arm",
            "string",
            "",
            "this arm's name in the scenario (run the node as arm_module_<arm>)",
            lambda v, scn: None if v in scn.arms else f"must be one of {', '.join(scn.arms)}",
            default_doc="(required)",
        ),
        TIMING,
        Param("stale_after_s", "double", 0.05, "realtime: coordinator output older than this is stale", positive),
        Param(
            "command_timeout_s",
            "double",
            0.0,
            "lockstep: a wall-clock backstop on the wait for the coordinator's output, then the grasp hold; 0: none "
            "(the wait ends when the coordinator is lost: DDS liveliness, or its publisher leaving the graph)",
            nonnegative,
        ),
        settle(0.2),
        RECORD_DIR,
        DIAGNOSTIC_PERIOD,
        driver_lost("the driver's joint states stop"),
    ),
    example="--ros-args -r __node:=arm_module_left -p scenario_file:=two_arm_transport -p arm:=left",
)


class ArmModuleNode(Node):
    PARAMETERS = PARAMETERS

    def __init__(self, node_name: str = "arm_module", **kwargs):
        super().__init__(node_name, **kwargs)
        p = declare_parameters(self, PARAMETERS)
        scn = p.scenario
        self.arm = p.arm
        timing = p.timing
        stale = p.stale_after_s
        self.timeout = p.command_timeout_s
        self.gate = PeerGate(p.start_settle_s)
        self.driver, self.finished = DriverWatch(p.driver_lost_s), Future()  # done: the driver is gone
        q_rest = initial_joint_positions(scn, self.arm)
        self.core = ArmModuleCore(scn, self.arm, timing == "lockstep", stale, q_rest=q_rest)
        a = self.arm
        self.command_topic = topic(a, scn.arms[a].hardware.command_topic)  # the driver's effort controller
        self.rejections = Rejections(self.get_logger())
        self.contact_pub = self.create_publisher(JointState, topic(a, "contact_state"), CONTACT_STATE_QOS)
        self.cmd_pub = None  # created once the coordinator is seen: the bridge waits for it
        # Capacities alpha (32) at a low rate: force along / moment about world x, y, z (N, N*m).
        self.capacity_pub = self.create_publisher(WrenchStamped, topic(a, "capacity"), CONTROL_QOS)
        self._capacity_every = max(1, int(round(scn.distribution.capacity_period_s / scn.dt)))
        self._capacity = WrenchStamped()
        self._capacity.header.frame_id = WORLD_FRAME
        self._states = 0
        self._capacity_due: int | None = None  # the state whose torque the next capacity is sent with
        # The control path as CDR bytes (coord_ros.cdr): no rclpy message objects per step.
        sub_qos = control_sub_qos(timing)  # realtime: the newest only
        js_sub = self.create_subscription(JointState, topic(a, "joint_states"), self._on_joint_state, sub_qos, raw=True)
        self.command_sub = self.create_subscription(
            JointState, topic(a, "command"), self._on_command, sub_qos, raw=True
        )
        # Who may speak (docs/safety.md): one driver, one coordinator.
        self._js_speakers = TopicSpeakers(self, js_sub)
        self._command_speakers = TopicSpeakers(self, self.command_sub)
        # Is the coordinator alive (lockstep waits for it while it is)?
        self.coordinator = PublisherLiveliness(
            self, DiagnosticArray, COORDINATOR_WATCHED_TOPIC, self._on_coordinator_lost, self._on_coordinator_alive
        )
        self._js_decoder, self._command_decoder = JointStateDecoder(), JointStateDecoder()
        self._js_topic, self._command_in_topic = f"{a}/joint_states", f"{a}/command"  # as rejections name them
        self._contact = contact_state_encoder()
        self._effort = Float64ArrayEncoder(self.core.n)
        self._pending_since = None
        self._last_mode = None
        # Mode switching (45)-(46), docs/modes.md.
        self.rec = rec = NodeRecording(self, p.record_dir)
        self._rec_contact = rec.channel(topic(a, "contact_state"), JointState, CONTROL_QOS)
        self._rec_effort = rec.channel(self.command_topic, Float64MultiArray, CONTROL_QOS)
        self._rec_capacity = rec.channel(topic(a, "capacity"), WrenchStamped, CONTROL_QOS)
        self._rec_mode = rec.channel(topic(a, "mode"), String, STATE_QOS)
        self.mode_pub = self.create_publisher(String, topic(a, "mode"), STATE_QOS)
        self._published_mode = None
        self._publish_mode()
        self.path_time_pub = self.create_publisher(TimeReference, topic(a, "path_time"), STATE_QOS)
        self._rec_path_time = rec.channel(topic(a, "path_time"), TimeReference, STATE_QOS)
        self.path_time_state = ""
        self._publish_path_time(PATH_IDLE)
        self.create_subscription(PoseStamped, topic(a, "tool_target"), self._on_target, CONTROL_QOS)
        grasp_sub = self.create_subscription(Bool, topic(a, "grasp_state"), self._on_grasp_state, STATE_SUB_QOS)
        group_sub = self.create_subscription(DiagnosticArray, "coordinator/group", self._on_group, STATE_SUB_QOS)
        self._grasp_speakers = TopicSpeakers(self, grasp_sub, strict=True)
        self._group_speakers = TopicSpeakers(self, group_sub, owner="coordinator", strict=True)
        self.create_timer(0.01, self._poll, clock=steady_clock())  # wall time: runs before any /clock
        self.diag_updater = NodeDiagnostics(  # /diagnostics at 1 Hz, from the core's counters
            self,
            lambda: arm_module_health(
                self.core, self.rejections.by_topic, self.cmd_pub is not None, self._states, self.coordinator.alive
            ),
            a,
            lambda: self.core.last_state_ns,
            rec,
        )

    # ------------------------------------------------------------------ start and timeouts
    def _poll(self) -> None:
        now = time.monotonic()
        self.coordinator.poll()
        if self.driver.lost(now) and not self.finished.done():
            self.get_logger().error(f"driver lost: no joint state for {self.driver.silence(now):.1f} s: exiting")
            self.finished.set_result(True)
        if self.cmd_pub is None:
            ready = self.command_sub.get_publisher_count() >= 1 and self.contact_pub.get_subscription_count() >= 1
            if self.gate.update(ready, now):
                self.cmd_pub = self.create_publisher(Float64MultiArray, self.command_topic, CONTROL_QOS)
                self.get_logger().info("coordinator present: commanding")
            return
        if (
            self.timeout > 0
            and self.core.lockstep  # realtime waits only for a first command, within stale_after_s
            and self.core.pending is not None
            and self._pending_since
            and now - self._pending_since > self.timeout
        ):
            self._send(self.core.on_timeout())

    def _publish_path_time(self, state: str) -> None:
        """<arm>/path_time: idle, commanded, or held at the path time of the last command used."""
        msg = TimeReference()
        stamp, path_t = self.core.applied_path_time or (0, 0.0)
        if state == PATH_HELD and self.core.applied_path_time is None:
            state = PATH_IDLE  # no command was ever used: nothing to resume
        path_time_fill(msg, state, stamp, path_t)
        self.path_time_pub.publish(msg)
        self.rec.record(self._rec_path_time, msg, self.core.last_state_ns or 0)
        self.path_time_state = state

    def _on_coordinator_lost(self, how: str) -> None:
        hold = "holding the grasp" if self.core.can_hold_grasp() else "holding the joints"
        self.get_logger().error(f"coordinator lost ({how}): {hold} until its commands return")
        self._publish_path_time(PATH_HELD)
        if self.core.lockstep:
            self._send(self.core.on_coordinator_lost())

    def _on_coordinator_alive(self) -> None:
        if self.coordinator.lost_count:
            self.get_logger().info("coordinator alive again: holding until its first command")
        self.core.on_coordinator_alive()

    # ------------------------------------------------------------------ modes
    def _publish_mode(self) -> None:
        mode = self.core.control_mode
        if mode != self._published_mode:
            msg = String(data=mode)
            self.mode_pub.publish(msg)
            self.rec.record(self._rec_mode, msg, self.core.last_state_ns or 0)
            if self._published_mode is not None:
                self.get_logger().info(f"control mode {self._published_mode} -> {mode}")
            self._published_mode = mode

    def _on_target(self, msg: PoseStamped) -> None:
        try:
            if msg.header.frame_id not in ("", WORLD_FRAME):
                raise InputError(f"frame {msg.header.frame_id!r}: targets are in {WORLD_FRAME!r}")
            X = msg_to_pose(msg.pose)
            T = self.core.set_target(X)
        except (InputError, ValueError) as exc:
            self.rejections.reject(f"{self.arm}/tool_target", exc, "the arm keeps its target")
            return
        self.get_logger().info(f"moving to the tool target in {T:.2f} s")

    def _spoken_by_owner(self, speakers: TopicSpeakers, what: str, consequence: str) -> bool:
        if speakers.trusted():
            return True
        self.rejections.reject(what, speakers.why_not(), consequence)
        return False

    def _on_grasp_state(self, msg: Bool) -> None:
        if self._spoken_by_owner(self._grasp_speakers, f"{self.arm}/grasp_state", "the gripper state stays as it was"):
            self.core.on_grasp_state(msg.data)

    def _on_group(self, msg: DiagnosticArray) -> None:
        if not self._spoken_by_owner(self._group_speakers, "coordinator/group", "the arm keeps its mode"):
            return
        try:
            ns, group = msg_to_group(msg)
        except ValueError as exc:
            self._reject("coordinator/group", exc)
            return
        mine = group.get(self.arm)
        if mine is None:
            return
        res = self.core.on_group(GroupNotice(ns, mine["status"], mine["can_leave"], mine["note"]))
        self._publish_mode()
        self._send(res)

    # ------------------------------------------------------------------ inputs
    def _reject(self, what: str, exc: Exception) -> None:
        self.rejections.reject(what, exc, "the last safe command stays in force")

    def _on_joint_state(self, data: bytes) -> None:
        self.driver.last = time.monotonic()
        if not self._spoken_by_owner(self._js_speakers, self._js_topic, "no torque sent for it"):
            return
        try:
            ns, _, names, position, velocity, _ = self._js_decoder.decode(data)
            q, v = self.core.parse_joint_state(names, position, velocity)
            res = self.core.on_joint_state(ns, q, v)
        except (InputError, CdrError) as exc:
            self._reject(self._js_topic, exc)
            return
        X, tw = self.core.contact_state()
        data = self._contact.encode(ns, contact_state_values(X, tw))
        self.contact_pub.publish(data)
        self.rec.record_raw(self._rec_contact, data, ns)
        if self._states % self._capacity_every == 0:
            self._capacity_due = ns  # sent with this state's torque (_send): from that torque, every run
        self._states += 1
        if res is None:
            self._pending_since = time.monotonic()
        self._publish_mode()
        self._send(res)

    def _on_command(self, data: bytes) -> None:
        if not self._spoken_by_owner(self._command_speakers, self._command_in_topic, "the last safe command stays"):
            return
        try:
            ns, psi, f_s, path_t = decode_command(self._command_decoder, data)
            res = self.core.on_command(ns, psi, f_s, path_t)
        except (InputError, ValueError) as exc:
            self._reject(self._command_in_topic, exc)
            return
        if self.path_time_state != PATH_COMMANDED:
            self._publish_path_time(PATH_COMMANDED)
        self._publish_mode()
        self._send(res)

    # ------------------------------------------------------------------ output
    def _send(self, res: StepResult | None) -> None:
        if res is None:
            return
        if self._capacity_due is not None:
            set_stamp(self._capacity.header.stamp, self._capacity_due)
            vec6_to_msg(self.core.capacity(), self._capacity.wrench.force, self._capacity.wrench.torque)
            self.capacity_pub.publish(self._capacity)
            self.rec.record(self._rec_capacity, self._capacity)
            self._capacity_due = None
        if self.cmd_pub is None:
            return
        self._pending_since = None
        if res.rejected:
            self.rejections.reject(f"{self.arm}/command", res.rejected, "the last plausible command used")
        if res.mode != self._last_mode:
            text = f"mode {res.mode}" + (f": {res.reason}" if res.reason else "")
            if res.mode in (HOLD, GRASP_HOLD):
                self.get_logger().warning(text)
            else:
                self.get_logger().info(text)
            self._last_mode = res.mode
        data = self._effort.encode(self.core.to_driver(res.tau))
        self.cmd_pub.publish(data)
        self.rec.record_raw(self._rec_effort, data, self.core.last_state_ns or 0)


    def destroy_node(self):
        # The final counters, in the recording: the report takes the slew and hold counts from them.
        self.diag_updater.update(publish=self.context.ok())
        self.rec.close()
        return super().destroy_node()


def main(argv: list[str] | None = None) -> int:
    from coord_ros.node_main import spin_node

    return spin_node(ArmModuleNode, argv, until=lambda node: node.finished)


if __name__ == "__main__":
    sys.exit(main())
