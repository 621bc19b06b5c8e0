"""coordinator: the object-level half of the decentralized law (40)-(43).

Subscribes each arm's <arm>/contact_state (and object/odom when state_source =
object_odom); publishes <arm>/command (psi_i and F_s,i in one message) with that
arm's own stamp of the state they were computed from, the group, and decimated
diagnostics. An arm whose contact_state loses liveliness, or whose stamps stop
(`lost_after_steps`), is lost; one that lags a few steps in realtime stalls
(`stall_after_steps`: the path comes to rest without waiting for it; docs/modes.md); when the driver's /clock and every
contact state stop for `driver_lost_s`, the node exits. Started mid-run (a restart), it
takes the path over where the arms hold it (their latched <arm>/path_time; docs/modes.md
"A coordinator restarted"). Parameters: docs/interfaces.md.
"""

from __future__ import annotations

import sys
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, TimeReference
from std_msgs.msg import Bool, String
from std_srvs.srv import SetBool

from coord_common.hardware import JointMap
from coord_common.modes import LOST
from coord_common.object_model import state_to_world
from coord_common.se3 import norm
from coord_common.stamps import StepClock, seconds
from coord_coordinator.coordinator import CoordinatorCore
from coord_coordinator.health import coordinator_health, group_levels
from coord_ros.cdr import JointStateDecoder, JointStateEncoder
from coord_ros.coordinator_liveliness import GROUP_PUB_QOS, publisher_in_this_participant
from coord_ros.diagnostics import DIAGNOSTIC_PERIOD, NodeDiagnostics
from coord_ros.params import (
    OVERRIDES,
    RECORD_DIR,
    SCENARIO_FILE,
    TIMING,
    NodeParameters,
    Param,
    declare_parameters,
    one_of,
    positive,
)
from coord_ros.peers import DriverWatch, TopicSpeakers, driver_lost, steady_clock
from coord_ros.recording import NodeRecording
from coord_ros.rejections import Rejections, Throttle
from coord_ros.ros_io import (
    CONTROL_QOS,
    JUNCTION_PREDICTION,
    LATCHED_QOS,
    NEWEST_QOS,
    OBJECT_ESTIMATE,
    STATE_QOS,
    STATE_SUB_QOS,
    WORLD_FRAME,
    command_encoder,
    contact_sub_qos,
    decode_contact_state,
    group_to_msg,
    junction_prediction_names,
    junction_wrench_topic,
    msg_to_path_time,
    msg_to_pose,
    msg_to_vec6,
    object_estimate_names,
    set_stamp,
    stamp_ns,
    topic,
    vec6_to_msg,
)

LOST_AFTER_STEPS = {"lockstep": 5, "realtime": 250}  # lost_after_steps = -1, by timing
STALL_AFTER_S = 0.02  # stall_after_steps = -1 in realtime: the steps in this (the arm modules' stale_after_s is 0.05)
CLOCK_WATCH_AFTER_S = 0.5  # contact states silent this long: /clock is subscribed, the driver may still run

PARAMETERS = NodeParameters(
    node="coordinator",
    package="coord_coordinator",
    executable="coordinator",
    summary="The coordinator of Hsu's decentralized law (40)-(43): each arm's psi and F_s (one command), "
    "the group, the load distribution.",
    params=(
        SCENARIO_FILE,
        OVERRIDES,
        Param(
            "state_source",
            "string",
            "contact_odom",
            "object state from `contact_odom` (the arms' contact states) or `object_odom` (object/odom, "
            "e.g. motion capture)",
            one_of("contact_odom", "object_odom"),
            constraints="contact_odom | object_odom",
        ),
        TIMING,
        RECORD_DIR,
        Param(
            "diagnostics_period_s",
            "double",
            0.02,
            "period of the decimated diagnostics (coordinator/error)",
            positive,
        ),
        Param(
            "lost_after_steps",
            "integer",
            -1,
            "a member whose newest contact state lags another member's by more than this many steps is lost "
            "(docs/modes.md); -1: 5 in lockstep (the bridge waits for every arm, so a lag means a dead module), "
            "250 in realtime; 0: off (liveliness alone)",
            lambda v, _: None if v >= -1 else "must be >= -1",
        ),
        Param(
            "stall_after_steps",
            "integer",
            -1,
            "a member whose newest contact state lags another member's by more than this many steps stalls: the "
            "steps go on with its state predicted and the path comes to rest until it is in step again "
            "(docs/modes.md); -1: the steps in 20 ms in realtime, 0 (off) in lockstep (the bridge waits for every "
            "arm); 0: off",
            lambda v, _: None if v >= -1 else "must be >= -1",
        ),
        Param(
            "resume_from_arms",
            "bool",
            True,
            "compute nothing until each arm of the group has sent its latched <arm>/path_time; then start the "
            "path where the arms hold it (a restart mid-run), or from 0 (a fresh run); false: start from 0 at once",
        ),
        driver_lost("neither the driver's /clock nor any contact state has come"),
        DIAGNOSTIC_PERIOD,
    ),
    example="--ros-args -p scenario_file:=two_arm_transport",
)


class CoordinatorNode(Node):
    PARAMETERS = PARAMETERS

    def __init__(self, **kwargs):
        super().__init__("coordinator", **kwargs)
        p = declare_parameters(self, PARAMETERS)
        scn = p.scenario
        source = p.state_source
        lost_after = p.lost_after_steps
        if lost_after < 0:
            lost_after = LOST_AFTER_STEPS[p.timing]
        stall_after = p.stall_after_steps
        if stall_after < 0:
            stall_after = max(2, StepClock(scn.dt).steps_in(STALL_AFTER_S)) if p.timing == "realtime" else 0
        self.core = CoordinatorCore(
            scn, source, lost_after, await_path_times=p.resume_from_arms, stall_after_steps=stall_after
        )
        self.rec = NodeRecording(self, p.record_dir)
        self._rec_group = self.rec.channel("coordinator/group", DiagnosticArray, STATE_QOS)
        self.names = self.core.all_arms
        self._log = Throttle(1.0)
        self._log_slow = Throttle(10.0)
        self.rejections = Rejections(self.get_logger())
        self._diag_every = max(1, int(round(p.diagnostics_period_s / scn.dt)))
        self._computed = 0
        # The control path as CDR bytes (coord_ros.cdr): no rclpy message objects per step.
        self.command_pub = {}
        self._command = command_encoder()
        self._contact_decoder = {}
        for a in self.names:
            self.command_pub[a] = self.create_publisher(JointState, topic(a, "command"), CONTROL_QOS)
            self._contact_decoder[a] = JointStateDecoder()
        # Who may speak (docs/safety.md): each arm's own module, one gripper per arm.
        self._speakers: dict[str, TopicSpeakers] = {}
        self._contact_topic = {a: topic(a, "contact_state") for a in self.names}
        self._contact_sub: dict = {}
        self.ignored_local_losses = 0  # liveliness losses of a publisher in this process (not a death)
        for a in self.names:
            sub = self.create_subscription(
                JointState,
                topic(a, "contact_state"),
                lambda m, a=a: self._on_contact(a, m),
                contact_sub_qos(p.timing),  # realtime: the newest only; with the liveliness lease
                raw=True,
                event_callbacks=SubscriptionEventCallbacks(liveliness=lambda info, a=a: self._on_liveliness(a, info)),
            )
            self._speakers[topic(a, "contact_state")] = TopicSpeakers(self, sub)
            self._contact_sub[a] = sub
        for a in self.names:  # capacities: P (33) when configured so, and the leave check always
            module = f"arm_module_{a}"
            sub = self.create_subscription(
                WrenchStamped, topic(a, "capacity"), lambda m, a=a: self._on_capacity(a, m), CONTROL_QOS
            )
            self._speakers[topic(a, "capacity")] = TopicSpeakers(self, sub, owner=module, strict=True)
            sub = self.create_subscription(String, topic(a, "mode"), lambda m, a=a: self._on_mode(a, m), STATE_SUB_QOS)
            self._speakers[topic(a, "mode")] = TopicSpeakers(self, sub, owner=module, strict=True)
            sub = self.create_subscription(
                Bool, topic(a, "grasp_state"), lambda m, a=a: self._on_grasp(a, m), STATE_SUB_QOS
            )
            self._speakers[topic(a, "grasp_state")] = TopicSpeakers(self, sub, strict=True)
            # Latched: a coordinator started mid-run learns where the arms hold the path.
            sub = self.create_subscription(
                TimeReference, topic(a, "path_time"), lambda m, a=a: self._on_path_time(a, m), LATCHED_QOS
            )
            self._speakers[topic(a, "path_time")] = TopicSpeakers(self, sub, owner=module, strict=True)
        # Its liveliness is how the arm modules know the coordinator lives (coord_ros.coordinator_liveliness).
        self.group_pub = self.create_publisher(DiagnosticArray, "coordinator/group", GROUP_PUB_QOS)
        self._group_version = -1
        self._publish_group()
        self._dropped = 0  # contact states the step grouping left behind, logged so far
        self._blocked_since: float | None = None  # the first contact state before the start
        for a in self.names:  # membership is decided here, where the group is (docs/modes.md)
            self.create_service(
                SetBool, topic(a, "set_cooperative"), lambda req, resp, a=a: self._on_set_cooperative(a, req, resp)
            )
        if self.core.split.arm_states is not None:
            self._joint_maps = {}
            for a in self.names:
                hw = scn.arms[a].hardware
                names = self.core.split.arm_states.models[a].joint_names
                self._joint_maps[a] = JointMap([hw.joint_prefix + n for n in names], hw.ignore_joints)
                self.create_subscription(
                    JointState, topic(a, "joint_states"), lambda m, a=a: self._on_js(a, m), CONTROL_QOS
                )
        if source == "object_odom":
            self.create_subscription(Odometry, "object/odom", self._on_object, CONTROL_QOS)
        # A squeeze at a junction in measured mode (memo 3.3, solution 1): the junction's sensor, every step.
        for j in sorted({s.junction for s in scn.controller.squeeze if s.junction and s.mode == "measured"}):
            self.create_subscription(
                WrenchStamped, junction_wrench_topic(j), lambda m, j=j: self._on_junction(j, m), CONTROL_QOS
            )
        self.err_pub = self.create_publisher(TwistStamped, "coordinator/error", CONTROL_QOS)
        # F_Ic of the step, 6 per scenario arm (zero outside the group), named <arm>/f_x ... <arm>/m_z.
        self.fi_pub = self.create_publisher(JointState, "coordinator/internal_force", CONTROL_QOS)
        parts = ("f_x", "f_y", "f_z", "m_x", "m_y", "m_z")
        self._fi = JointStateEncoder(WORLD_FRAME, [f"{a}/{c}" for a in self.names for c in parts], 6 * len(self.names))
        self._err = TwistStamped()
        self._err.header.frame_id = WORLD_FRAME
        rec = self.rec
        self._rec_command = {a: rec.channel(topic(a, "command"), JointState, CONTROL_QOS) for a in self.names}
        self._rec_fi = rec.channel("coordinator/internal_force", JointState, CONTROL_QOS)
        self._rec_err = rec.channel("coordinator/error", TwistStamped, CONTROL_QOS)
        self.estimate_pub = None  # a parts-matching object: x and xd as estimated, for the report
        if scn.object.joint_names:
            names = object_estimate_names(scn.object.joint_names)
            self.estimate_pub = self.create_publisher(JointState, OBJECT_ESTIMATE, CONTROL_QOS)
            self._estimate = JointStateEncoder(WORLD_FRAME, names, len(names), len(names))
            self._rec_estimate = rec.channel(OBJECT_ESTIMATE, JointState, CONTROL_QOS)
        self.prediction_pub = None  # an object with junctions: their predicted wrenches under F_s
        junctions = scn.object.tree.junction_names
        if junctions:
            squeezed = [s.junction for s in scn.controller.squeeze if s.junction is not None]
            names = junction_prediction_names(junctions, squeezed)
            self.prediction_pub = self.create_publisher(JointState, JUNCTION_PREDICTION, CONTROL_QOS)
            self._prediction = JointStateEncoder(WORLD_FRAME, names, len(names))
            self._rec_prediction = rec.channel(JUNCTION_PREDICTION, JointState, CONTROL_QOS)
        self.diag_updater = NodeDiagnostics(  # /diagnostics at 1 Hz, from the core's counters
            self,
            lambda: coordinator_health(self.core, self.rejections.by_topic, self._computed),
            scn.name,
            lambda: self.core.last_stamp,
            rec,
        )
        # The driver: its /clock (the bridge's, a cell's), or the contact states its joint states cause.
        self.finished = Future()  # done when the driver is lost: the node's main returns
        self.driver = DriverWatch(p.driver_lost_s)
        # /clock only once the contact states have stopped (every arm module gone, the driver
        # perhaps not): subscribed from the start it cost an executor event per step.
        self._clock_sub = None
        lost_s = p.driver_lost_s
        self._clock_watch_after_s = min(CLOCK_WATCH_AFTER_S, lost_s / 4) if lost_s else CLOCK_WATCH_AFTER_S
        self.create_timer(0.1, self._watch_driver, clock=steady_clock())
        self.get_logger().info(f"{scn.name}: coordinating {', '.join(self.names)} (state from {source})")

    def _spoken_by_owner(self, name: str, consequence: str = "") -> bool:
        speakers = self._speakers[name]
        if speakers.trusted():
            return True
        self.rejections.reject(name, speakers.why_not(), consequence)
        return False

    def _on_junction(self, junction: str, msg: WrenchStamped) -> None:
        try:
            if msg.header.frame_id != junction:
                raise ValueError(f"in frame {msg.header.frame_id!r}, expected the junction frame {junction!r}")
            wrench = msg_to_vec6(msg.wrench.force, msg.wrench.torque)
            out = self.core.on_junction_wrench(junction, stamp_ns(msg.header.stamp), wrench)
        except ValueError as exc:
            self.rejections.reject(junction_wrench_topic(junction), exc)
            return
        self._publish(out)

    def _on_clock(self, _data: bytes) -> None:
        self.driver.last = time.monotonic()

    def _watch_driver(self) -> None:
        if self.finished.done():
            return
        silent = self.driver.silence()
        if self._clock_sub is None and silent > self._clock_watch_after_s:
            self._clock_sub = self.create_subscription(Clock, "/clock", self._on_clock, NEWEST_QOS, raw=True)
        if self.driver.lost():
            self.get_logger().error(
                f"driver lost: no /clock and no contact state for {silent:.1f} s (driver_lost_s "
                f"{self.driver.lost_s:g}) after the last step at t = {seconds(self.core.last_stamp or 0):.3f} s: "
                "exiting"
            )
            self.finished.set_result(True)
        elif self.driver.lost_s == 0.0 and silent > 10.0 and self._log_slow("driver_wait"):
            self.get_logger().warning(f"no /clock and no contact state for {silent:.0f} s: waiting (driver_lost_s 0)")

    def _on_liveliness(self, arm: str, info) -> None:
        """DDS liveliness of the arm module's contact_state publisher (coord_ros.ros_io.CONTACT_STATE_QOS)."""
        was, alive = self.core.alive[arm], info.alive_count > 0
        if not alive and publisher_in_this_participant(self, self._contact_sub[arm]):
            self.ignored_local_losses += 1  # one process: a silent live publisher is reported lost
            return
        self.core.on_liveliness(arm, alive)
        if was and not alive:
            self.get_logger().warning(f"{arm}/contact_state: liveliness lost (no live publisher)")
        elif was is False and alive:
            lost = self.core.group.status[arm] == LOST
            self.get_logger().info(
                f"{arm}/contact_state: liveliness regained" + (" (lost: it may ask to join again)" if lost else "")
            )

    def _drain_faults(self) -> None:
        for line in self.core.fault_log:
            self.get_logger().error(line)
        self.core.fault_log.clear()
        for line in self.core.notices:
            self.get_logger().warning(line)
        self.core.notices.clear()

    def _on_contact(self, arm: str, data: bytes) -> None:
        self.driver.last = time.monotonic()
        if not self._spoken_by_owner(self._contact_topic[arm]):
            return
        try:
            out = self.core.on_contact(arm, *decode_contact_state(self._contact_decoder[arm], data))
        except ValueError as exc:
            self.rejections.reject(f"{arm}/contact_state", exc)
            return
        finally:
            for what, why in self.core.input_rejections:
                self.rejections.reject(what, why, "the step used its state predicted from the last plausible one")
            self.core.input_rejections.clear()
            if self.core.fault_log or self.core.notices:
                self._drain_faults()
        if not self.core.started:
            now = time.monotonic()
            self._blocked_since = self._blocked_since or now
            if now - self._blocked_since > 1.0 and self._log_slow("not_started"):  # a latched sample is late
                self.get_logger().warning(f"not computing yet: {self.core.start_blocked()}")
        dropped = self.core.sync.dropped
        if sum(dropped.values()) > self._dropped:
            self._log_dropped(dropped)
        self._publish(out)

    def _log_dropped(self, dropped: dict[str, int]) -> None:
        """States older than a partner can match (drivers are never in step): dropped, never waited for."""
        n = self._log("dropped")
        if n:
            self._dropped = sum(dropped.values())
            tol = self.core.sync.tolerance_ns * 1e-6
            self.get_logger().warning(
                f"contact states dropped, no other arm's within {tol:g} ms (coordinator.sync_tolerance_steps): "
                + ", ".join(f"{a} {k}" for a, k in sorted(dropped.items()))
                + " so far"
            )

    def _on_capacity(self, arm: str, msg: WrenchStamped) -> None:
        if not self._spoken_by_owner(topic(arm, "capacity")):
            return
        try:
            alpha = msg_to_vec6(msg.wrench.force, msg.wrench.torque)
            changed = self.core.on_capacity(arm, alpha, stamp_ns(msg.header.stamp))
            self._publish_group()
            if changed:
                self._log_weights()
        except ValueError as exc:
            self.rejections.reject(f"{arm}/capacity", exc)

    def _log_weights(self) -> None:
        if self._log("weights"):
            self.get_logger().info(f"P from capacities (diagonal): {np.round(self.core.weights, 6).tolist()}")

    def _on_mode(self, arm: str, msg: String) -> None:
        if not self._spoken_by_owner(topic(arm, "mode"), "the group stays as it was"):
            return
        try:
            self.core.on_mode(arm, msg.data)
        except ValueError as exc:
            self.rejections.reject(f"{arm}/mode", exc)
        self._publish_group()

    def _on_set_cooperative(self, arm: str, req, resp):
        resp.success, resp.message = self.core.request_cooperative(arm, bool(req.data))
        if resp.success:  # rclpy: one severity per logging call site
            self.get_logger().info(resp.message)
        else:
            self.get_logger().warning(resp.message)
        return resp

    def _on_path_time(self, arm: str, msg: TimeReference) -> None:
        if not self._spoken_by_owner(topic(arm, "path_time"), "not used to start the path"):
            return
        try:
            state, stamp, path_t = msg_to_path_time(msg)
            out = self.core.on_path_time(arm, state, stamp, path_t)
        except ValueError as exc:
            self.rejections.reject(f"{arm}/path_time", exc)
            return
        self._drain_faults()
        self._publish(out)

    def _on_grasp(self, arm: str, msg: Bool) -> None:
        if self._spoken_by_owner(topic(arm, "grasp_state"), "the group stays as it was"):
            self.core.on_grasp_state(arm, msg.data)

    def _publish_group(self) -> None:
        group = self.core.group
        if group.version == self._group_version:
            return
        self._group_version = group.version
        msg = DiagnosticArray()
        status = group.group_status()
        group_to_msg(msg, group.stamp, status, group_levels(self.core, status))
        self.group_pub.publish(msg)
        self.rec.record(self._rec_group, msg, group.stamp)
        text = ", ".join(f"{a} {st['status']}" for a, st in status.items())
        self.get_logger().info(f"group at t = {seconds(group.stamp):.3f} s: {text}")

    def _on_js(self, arm: str, msg: JointState) -> None:
        try:
            q, v = self._joint_maps[arm].order(msg.name, msg.position, msg.velocity)
        except ValueError as exc:
            self.rejections.reject(f"{arm}/joint_states", exc)
            return
        self.core.on_joint_state(arm, q, v)

    def _on_object(self, msg: Odometry) -> None:
        try:
            X = msg_to_pose(msg.pose.pose)
            tw = msg_to_vec6(msg.twist.twist.linear, msg.twist.twist.angular)
            if msg.header.frame_id != WORLD_FRAME or not np.all(np.isfinite(tw)):
                raise ValueError(f"expected a finite twist in frame {WORLD_FRAME!r}")
            out = self.core.on_object_odom(stamp_ns(msg.header.stamp), X, tw)
        except ValueError as exc:
            self.rejections.reject("object/odom", exc)
            return
        self._publish(out)

    def _publish(self, out) -> None:
        self._publish_group()  # membership first: a dropped arm waits for this or a command
        if self.core.weights_changed:
            self.core.weights_changed = False
            self._log_weights()
        if out is None:
            return
        dropped = norm(out.f_not_internal)
        if dropped > 1e-6 and self._log("not_internal"):
            self.get_logger().warning(
                f"the squeeze request is not all internal: {dropped:.3g} (N, N*m) of it dropped (36)-(39)"
            )
        if self.core.qp_fallbacks and self._log("qp_fallback"):
            self.get_logger().warning(
                f"torque-limited QP infeasible {self.core.qp_fallbacks} times so far: "
                "used G_P^+ instead (the arms clip what exceeds their limits)"
            )
        stamps = self.core.step_stamps
        rec = self.rec
        path_t = self.core.path_time
        for i, a in enumerate(self.core.members):  # each arm's command in that arm's own stamp
            if a not in stamps:  # stalled: no state of its own in the step (it stays on its last command)
                continue
            values = [*out.psi[6 * i : 6 * i + 6].tolist(), *out.f_s[6 * i : 6 * i + 6].tolist(), path_t]
            data = self._command.encode(stamps[a], values)
            self.command_pub[a].publish(data)
            rec.record_raw(self._rec_command[a], data, stamps[a])
        live = self._computed % self._diag_every == 0
        self._computed += 1
        if not (rec or live):
            return
        ns = self.core.last_stamp
        fi = np.zeros(6 * len(self.names))
        for i, a in enumerate(self.core.members):
            j = self.names.index(a)
            fi[6 * j : 6 * j + 6] = out.f_internal[6 * i : 6 * i + 6]
        fi_data = self._fi.encode(ns, fi)
        set_stamp(self._err.header.stamp, ns)
        vec6_to_msg(out.error, self._err.twist.linear, self._err.twist.angular)
        rec.record_raw(self._rec_fi, fi_data, ns)
        rec.record(self._rec_err, self._err)
        estimate = None
        if self.estimate_pub is not None:
            position, velocity = state_to_world(*self.core.last_estimate[1:])
            estimate = self._estimate.encode(ns, position, velocity)
            rec.record_raw(self._rec_estimate, estimate, ns)
        prediction = None
        if self.prediction_pub is not None:
            values = np.concatenate([out.junction_wrenches.ravel(), out.junction_squeeze])
            prediction = self._prediction.encode(ns, values)
            rec.record_raw(self._rec_prediction, prediction, ns)
        if live:
            self.fi_pub.publish(fi_data)
            self.err_pub.publish(self._err)
            if estimate is not None:
                self.estimate_pub.publish(estimate)
            if prediction is not None:
                self.prediction_pub.publish(prediction)

    def destroy_node(self):
        self.rec.close()
        return super().destroy_node()


def main(argv: list[str] | None = None) -> int:
    from coord_ros.node_main import spin_node

    return spin_node(CoordinatorNode, argv, until=lambda node: node.finished)


if __name__ == "__main__":
    sys.exit(main())
