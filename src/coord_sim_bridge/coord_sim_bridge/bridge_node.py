"""sim_bridge: PyBullet standing in for the hardware, with ros2_control's topics.

Per arm it publishes /<arm>/joint_states and subscribes
/<arm>/effort_controller/commands (`arms.<a>.hardware.command_topic`), as
joint_state_broadcaster and a forward_command_controller on the effort interface
do. With `driver_profile` (or `arms.<a>.hardware`) and `sim.clock` it behaves like
a real driver: prefixed names and gripper joints, gravity compensated on the robot
side, its own clock and cycle (emulation.py, docs/hardware.md). Evaluation-only
truth topics and the /<arm>/grasp service are extra, and so is a force/torque
sensor at each junction between the object's parts (object/<joint>/wrench, as a
real sensor's driver would publish it). Parameters: docs/interfaces.md.
"""

from __future__ import annotations

import json
import math
import sys
import time

from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray
from std_srvs.srv import SetBool

from coord_common.cell import initial_joint_positions
from coord_common.counts import CYCLE_MAX_S, CYCLE_MIN_S, DurationCounts
from coord_common.input_checks import torque_plausible
from coord_common.se3 import all_finite, pose_to_wire
from coord_common.stamps import StepClock
from coord_ros.cdr import (
    ODOMETRY_COVARIANCE,
    CdrError,
    Float64ArrayDecoder,
    JointStateEncoder,
    encode_clock,
    odometry_encoder,
    wrench_stamped_encoder,
)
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
from coord_ros.peers import PeerGate, TopicSpeakers, steady_clock
from coord_ros.recording import NodeRecording
from coord_ros.rejections import Rejections, Throttle
from coord_ros.ros_io import (
    CONTROL_QOS,
    LATCHED_QOS,
    OBJECT_JOINTS_TRUTH,
    WORLD_FRAME,
    control_sub_qos,
    junction_wrench_topic,
    set_stamp,
    topic,
    vec6_to_msg,
)
from coord_sim_bridge.driver import DriverStandIn
from coord_sim_bridge.emulation import ArmEmulation, clock_base_ns
from coord_sim_bridge.health import bridge_health
from coord_sim_bridge.scene import SceneRecording
from coord_sim_bridge.sim import PyBulletCell

# Realtime: a command this old stops the arm, before the coordinator (stall_after_steps, 20 ms)
# has brought the path to rest, so the arm stopped is not dragged on (docs/hardware.md).
WATCHDOG_REALTIME_S = 0.025

PARAMETERS = NodeParameters(
    node="sim_bridge",
    package="coord_sim_bridge",
    executable="sim_bridge",
    summary="PyBullet standing in for the cell's hardware behind ros2_control's topics (joint_states, "
    "effort_controller/commands), and the evaluation-only truth.",
    params=(
        SCENARIO_FILE,
        OVERRIDES,
        TIMING,
        Param(
            "command_timeout_s",
            "double",
            0.5,
            "lockstep: wall time to wait for an arm's command whose arm module is gone from the graph "
            "(then the step is counted missed and taken with the last); a present one is waited for",
            positive,
        ),
        Param(
            "lockstep_wait_limit_s",
            "double",
            2.0,
            "lockstep: the longest wall time to wait for a present arm module's command (a busy or "
            "stalled one; DDS notices a killed process after its participant lease, about 20 s); "
            "then it is not waited for until it answers again. Keep it below the other nodes' "
            "driver_lost_s (3 s): a wait that long makes them exit",
            positive,
        ),
        Param(
            "realtime_start_wait_s",
            "double",
            2.0,
            "realtime: the longest wall time the cell stays at rest after its first state, until every arm "
            "has sent a command (a robot on its brakes before its controller runs); then it starts, "
            "holding an arm that has none. It publishes nothing meanwhile: keep it below the other nodes' "
            "driver_lost_s (3 s)",
            positive,
        ),
        Param(
            "watchdog_steps",
            "integer",
            -1,
            "an arm whose newest command answers a state older than this many steps is held (brake-like); "
            "-1: the steps in 25 ms in realtime (a driver's receive timeout), 100 in lockstep",
            lambda v, scn: None if v >= 1 or v == -1 else "must be >= 1, or -1",
        ),
        Param("publish_truth", "bool", True, "publish the evaluation-only topics, every `truth_period_s`"),
        Param(
            "truth_period_s",
            "double",
            0.02,
            "period of the live evaluation-only topics (the recording has every step)",
            positive,
        ),
        RECORD_DIR,
        Param(
            "tf_period_s",
            "double",
            0.01,
            "period (sim time) of the recorded /tf of every arm link and object part, for a 3D replay of the bag; "
            "0: none",
            nonnegative,
        ),
        Param(
            "wait_for_subscribers",
            "string_array",
            [""],
            "topics that need a subscriber before the first step (the demo waits for the recorder)",
        ),
        Param(
            "attach_at_start", "bool", True, "grasp the object at start where the scenario says (`arms.<a>.grasped`)"
        ),
        settle(0.3),
        Param("summary_file", "string", "", "if set, the run's counters as JSON when done (diagnostics, command ages)"),
        Param(
            "gui",
            "bool",
            lambda scn: bool(scn.sim.gui),
            "PyBullet GUI instead of DIRECT",
            default_doc="scenario `sim.gui`",
        ),
        DIAGNOSTIC_PERIOD,
    ),
    example="--ros-args -p scenario_file:=two_arm_transport -p timing:=lockstep",
)


class SimBridgeNode(Node):
    PARAMETERS = PARAMETERS

    def __init__(self, **kwargs):
        super().__init__("sim_bridge", **kwargs)
        p = declare_parameters(self, PARAMETERS)
        self.scenario = scn = p.scenario
        self.timing = p.timing
        self.command_timeout = p.command_timeout_s
        self.wait_limit = p.lockstep_wait_limit_s
        self.start_wait = p.realtime_start_wait_s
        self._released = False  # realtime: the first commands have come (or the start wait ran out)
        self.long_waits = 0  # lockstep steps whose commands took longer than command_timeout_s
        watchdog = p.watchdog_steps
        if watchdog < 0:
            watchdog = max(2, StepClock(scn.dt).steps_in(WATCHDOG_REALTIME_S)) if self.timing == "realtime" else 100
        self.publish_truth = p.publish_truth
        self._truth_every = max(1, int(round(p.truth_period_s / scn.dt)))
        self.wait_for = p.wait_for_subscribers
        self.attach_at_start = p.attach_at_start
        self.gate = PeerGate(p.start_settle_s)
        self.summary_file = p.summary_file
        gui = p.gui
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
        self.driver = DriverStandIn(scn, watchdog)
        self.published_step = -1  # the newest state published (any arm)
        self.published = {a: -1 for a in self.names}  # each arm's newest state published
        self.received: set[str] = set()
        self._js_msgs = {}
        # How each arm's driver looks (names, stamps, cycle): emulation.py; `ideal` is the plain bridge.
        self.clock_base_ns = clock_base_ns(scn)
        self.emu = {a: ArmEmulation(scn, a, self.joint_names[a], self.clock_base_ns) for a in self.names}
        self._held = {a: None for a in self.names}  # realtime: the torque held between an arm's driver cycles
        self.steps_per_tick = math.gcd(*(e.every for e in self.emu.values()))
        self._torque_limits = {a: self.cell.arms[a]["limits"] for a in self.names}
        self._command_speakers: dict[str, TopicSpeakers] = {}
        for a in self.names:
            self.js_pub[a] = self.create_publisher(JointState, topic(a, "joint_states"), CONTROL_QOS)
            self.cmd_sub[a] = self.create_subscription(
                Float64MultiArray,
                topic(a, scn.arms[a].hardware.command_topic),
                lambda msg, a=a: self._on_command(a, msg),
                control_sub_qos(self.timing),  # realtime: the newest, as a driver's realtime buffer
                raw=True,  # CDR bytes (coord_ros.cdr): no rclpy message objects per step
            )
            self._command_speakers[a] = TopicSpeakers(self, self.cmd_sub[a])  # one controller per arm
            self.wrench_pub[a] = self.create_publisher(WrenchStamped, topic(a, "grasp_wrench_truth"), CONTROL_QOS)
            self.create_service(SetBool, topic(a, "grasp"), lambda req, resp, a=a: self._on_grasp(a, req, resp))
            self.grasp_pub[a] = self.create_publisher(Bool, topic(a, "grasp_state"), LATCHED_QOS)
            self.grasp_pub[a].publish(Bool(data=self.cell.is_attached(a)))
            n = len(self.emu[a].names)
            self._js_msgs[a] = JointStateEncoder("", self.emu[a].names, n, n, n)
        self._command_decoder = {a: Float64ArrayDecoder(len(self.joint_names[a])) for a in self.names}
        self.odom_pub = self.create_publisher(Odometry, "object/odom_truth", CONTROL_QOS)
        # A parts-matching object: each moving joint's position and velocity (evaluation only).
        self.object_joint_names = list(scn.object.joint_names)
        self.joints_pub = None
        if self.object_joint_names:
            self.joints_pub = self.create_publisher(JointState, OBJECT_JOINTS_TRUTH, CONTROL_QOS)
            nj = len(self.object_joint_names)
            self._joints_enc = JointStateEncoder("", self.object_joint_names, nj, nj)
        # Each junction's force/torque sensor: recorded every step; published every step for the coordinator
        # when a squeeze in measured mode uses it, else with the live truth.
        self.junction_names = list(scn.object.tree.junction_names)
        self.sensed_junctions = {s.junction for s in scn.controller.squeeze if s.junction and s.mode == "measured"}
        self.junction_pub = {
            j: self.create_publisher(WrenchStamped, junction_wrench_topic(j), CONTROL_QOS) for j in self.junction_names
        }
        self._junction_msg = {}
        for j in self.junction_names:
            msg = WrenchStamped()
            msg.header.frame_id = j
            self._junction_msg[j] = msg
        self.clock_pub = self.create_publisher(Clock, "/clock", CONTROL_QOS)
        # The recording: every published step, and the truth the evaluation needs, in-process.
        self.rec = rec = NodeRecording(self, p.record_dir)
        self._rec_js = {a: rec.channel(topic(a, "joint_states"), JointState, CONTROL_QOS) for a in self.names}
        self._rec_wrench = {a: rec.channel(topic(a, "grasp_wrench_truth"), WrenchStamped) for a in self.names}
        self._rec_grasp = {a: rec.channel(topic(a, "grasp_state"), Bool, LATCHED_QOS) for a in self.names}
        self._rec_odom = rec.channel("object/odom_truth", Odometry)
        self._rec_clock = rec.channel("/clock", Clock, CONTROL_QOS)
        if self.joints_pub is not None:
            self._rec_joints = rec.channel(OBJECT_JOINTS_TRUTH, JointState, CONTROL_QOS)
        self._rec_junction = {
            j: rec.channel(junction_wrench_topic(j), WrenchStamped, CONTROL_QOS) for j in self.junction_names
        }
        for a in self.names:
            rec.record(self._rec_grasp[a], Bool(data=self.cell.is_attached(a)), 0)
        # /tf and the URDFs, for a 3D replay of the bag (recorded only, decimated).
        self.scene = SceneRecording(rec, scn, self.cell, int(round(p.tf_period_s / scn.dt)))
        self._odom_cdr = odometry_encoder(WORLD_FRAME, "object")  # the truth as CDR bytes: no message objects per step
        self._wrench_cdr = wrench_stamped_encoder(WORLD_FRAME)

        self.missed_steps = 0
        self._waiting_step = -1
        self.unresponsive: set[str] = set()  # lockstep: present arm modules silent past the wait limit
        self.rejections = Rejections(self.get_logger())
        self.diag_updater = NodeDiagnostics(  # /diagnostics at 1 Hz, and once more when done
            self,
            lambda: bridge_health(
                self.diagnostics(), self.driver, self.rejections.by_topic, self.started, self.n_steps, self.timing
            ),
            "pybullet",
            lambda: self.clock.stamp(max(self.published_step, 0)),
            rec,
        )
        self.cycles = DurationCounts(CYCLE_MIN_S, CYCLE_MAX_S)  # constant memory: a run may last hours
        self._t_pub = 0.0
        self._sensed = None  # the junction wrenches read for the control path, reused for the truth
        self._wall0 = None
        self.create_timer(0.005, self._poll, clock=steady_clock())  # wall time: it runs before any /clock
        self.get_logger().info(
            f"{scn.name}: {len(self.names)} arms, dt = {scn.dt * 1e3:g} ms, {self.n_steps} steps, {self.timing}"
        )
        drivers = {a: scn.arms[a].hardware for a in self.names}
        if any(hw.profile != "ideal" for hw in drivers.values()) or scn.sim.clock.stamps != "sim":
            c = scn.sim.clock
            self.get_logger().info(
                "behaving like a driver: "
                + "; ".join(
                    f"{a}: {hw.profile}, {'gravity compensated, ' if hw.gravity_compensated else ''}"
                    f"names {self.emu[a].names[0]}…, "
                    + (f"{hw.rate_hz:g} Hz" if hw.rate_hz else "every step")
                    + (" (lockstep: every step)" if hw.rate_hz and self.timing == "lockstep" else "")
                    for a, hw in drivers.items()
                )
                + f"; stamps {c.stamps} from {self.clock_base_ns} ns, jitter {c.jitter_s * 1e6:g} us"
            )

    # ------------------------------------------------------------------ start
    def _peers_ready(self) -> bool:
        for a in self.names:
            if self.cmd_sub[a].get_publisher_count() < 1 or self.js_pub[a].get_subscription_count() < 1:
                return False
        # count_subscribers does not remap: resolve first (a cell remaps /clock).
        return all(self.count_subscribers(self.resolve_topic_name(t)) >= 1 for t in self.wait_for)

    def _poll(self) -> None:
        now = time.monotonic()
        if not self.started:
            if not self.gate.update(self._peers_ready(), now):
                return
            self.started = True
            self._wall0 = now
            self.get_logger().info("all peers present: stepping")
            # The first state; in realtime the cell stays at rest until each arm answers it
            # (_realtime_tick): a first held step would let the object sag under holds that do
            # not carry it, then the switch to the commands is slew-limited (2 mm at dt 2 ms).
            self._publish_state()
            if self.timing == "realtime":  # a driver's cycle: wall time, whatever /clock says
                period = self.steps_per_tick * self.scenario.dt
                self.create_timer(period, self._realtime_tick, clock=steady_clock())
            return
        if self.timing == "lockstep" and not self.done and self._all_in():
            self._step()  # every arm left is held by the watchdog: nothing to wait for
            return
        if self.timing == "lockstep" and not self.done and now - self._t_pub > self.command_timeout:
            missing = sorted(set(self.names) - self.received)
            # Wait on the data, not on the wall clock: a busy machine only delays a present
            # arm module. One silent for lockstep_wait_limit_s is not waited for again until
            # it answers (a killed process stays in the graph for DDS's participant lease).
            present = [
                a for a in missing if a not in self.unresponsive and self.cmd_sub[a].get_publisher_count() >= 1
            ]
            waited = now - self._t_pub
            if present and waited < self.wait_limit:
                if self._waiting_step != self.k:
                    self._waiting_step = self.k
                    self.long_waits += 1
                if self._throttle("waiting"):
                    self.get_logger().warning(
                        f"step {self.k}: waiting {waited:.1f} s for the command of {present} "
                        f"(present; lockstep_wait_limit_s {self.wait_limit:g})"
                    )
                return
            for a in present:
                self.unresponsive.add(a)
                self.get_logger().error(
                    f"{a}: no command for {waited:.1f} s (lockstep_wait_limit_s): not waited for until it answers"
                )
            self.missed_steps += 1
            n = self._throttle("missed")
            if n:
                self.get_logger().error(
                    f"step {self.k}: no command from {missing} within "
                    f"{self.command_timeout:g} s; stepping with the last ({n} missed)"
                )
            self._step()

    # ------------------------------------------------------------------ io
    def _on_command(self, arm: str, data: bytes) -> None:
        """An arm module's effort command: checked as a driver would, then kept."""
        try:
            tau = self._command_decoder[arm].decode(data)
        except CdrError as exc:
            tau = None
            problem = f"not a std_msgs/Float64MultiArray: {exc}"
        n = len(self.joint_names[arm])
        if tau is None:
            pass
        elif tau.shape != (n,):
            problem = f"{len(tau)} values for {n} joints"
        elif not all_finite(tau):
            problem = "non-finite values"
        else:  # as a driver's limits: far beyond them is a fault, not a command to clip
            problem = torque_plausible(tau, self._torque_limits[arm], self.scenario.input_checks.torque_reject_factor)
        if problem is None and not self._command_speakers[arm].trusted():
            problem = self._command_speakers[arm].why_not()
        if problem:
            self.rejections.reject(
                topic(arm, self.scenario.arms[arm].hardware.command_topic),
                problem,
                "the last safe command stays in force",
            )
            return
        self.driver.on_command(arm, tau, self.published[arm])
        if arm in self.unresponsive:
            self.unresponsive.discard(arm)
            self.get_logger().info(f"{arm}: answering again: waited for")
        if self.timing == "lockstep" and self.started and not self.done:
            self.received.add(arm)
            if self._all_in():
                self._step()

    def _all_in(self) -> bool:
        """Lockstep: every arm's command for the published state has come; an arm the
        watchdog holds (its commands stopped) is not waited for."""
        return all(a in self.received or self.driver.tripped(a) or a in self.unresponsive for a in self.names)

    def _on_grasp(self, arm: str, req, resp):
        """The gripper (the cell's rules): close only near the grasp frame, or open."""
        resp.success, resp.message = self.cell.grip(arm, bool(req.data))
        state = Bool(data=self.cell.is_attached(arm))
        self.grasp_pub[arm].publish(state)
        # Served between steps: the measurements change from the state after the next step on.
        self.rec.record(self._rec_grasp[arm], state, self.clock.stamp(self.published_step + 1))
        if resp.success:
            self.get_logger().info(resp.message)
        else:
            self.get_logger().warning(resp.message)
        return resp

    def _due(self, arm: str) -> bool:
        """Does the arm's driver cycle begin at this step (realtime; lockstep: every step)?"""
        return self.timing == "lockstep" or self.emu[arm].due(self.k)

    def _publish_state(self) -> None:
        self._publish_control()
        self._publish_truth()

    def _publish_control(self) -> None:
        """State k on the control path: the due arms' joint states (and the junction
        sensors a measured squeeze waits for)."""
        ns = self.clock.stamp(self.k)
        self.published_step = self.k
        # Joint states first: they start the critical path (arm modules).
        rec = self.rec
        for a in self.names:
            if not self._due(a):
                continue
            emu = self.emu[a]
            q, v, eff = self.cell.joint_state(a)
            data = self._js_msgs[a].encode(emu.stamp(self.k), *emu.arrays(q, v, eff))
            self.published[a] = self.k
            self.js_pub[a].publish(data)
            rec.record_raw(self._rec_js[a], data, ns)  # log time: the simulator's k·dt (the evaluation maps stamps)
        W = None
        if self.sensed_junctions:  # on the control path: the coordinator's measured mode waits for them
            W = self.cell.junction_wrenches()
            for r, j in enumerate(self.junction_names):
                if j in self.sensed_junctions:
                    msg = self._junction_msg[j]
                    set_stamp(msg.header.stamp, self.clock_base_ns + ns)  # the drivers' time base, as a sensor's
                    vec6_to_msg(W[r], msg.wrench.force, msg.wrench.torque)
                    self.junction_pub[j].publish(msg)
        self._sensed = W
        self._t_pub = time.monotonic()

    def _publish_truth(self) -> None:
        """State k's /clock, and the truth the evaluation needs (recorded; published
        decimated for live viewers)."""
        ns = self.clock.stamp(self.k)
        W, self._sensed = self._sensed, None
        rec = self.rec
        base = self.clock_base_ns + ns  # /clock: the drivers' time base
        clock = encode_clock(base)  # CDR bytes: no rclpy message per step
        self.clock_pub.publish(clock)
        live = self.publish_truth and self.k % self._truth_every == 0
        if not (rec or live):
            return
        if self.junction_names:
            W = self.cell.junction_wrenches() if W is None else W
            for r, j in enumerate(self.junction_names):
                msg = self._junction_msg[j]
                set_stamp(msg.header.stamp, ns)
                vec6_to_msg(W[r], msg.wrench.force, msg.wrench.torque)
                rec.record(self._rec_junction[j], msg)
                if live and j not in self.sensed_junctions:
                    self.junction_pub[j].publish(msg)
        rec.record_raw(self._rec_clock, clock, ns)
        X, tw = self.cell.object_state()
        t, q = pose_to_wire(X)
        cov = ODOMETRY_COVARIANCE
        odom = self._odom_cdr.encode(ns, [*t.tolist(), *q.tolist(), *cov, *tw.tolist(), *cov])
        rec.record_raw(self._rec_odom, odom, ns)
        if live:
            self.odom_pub.publish(odom)
        if self.joints_pub is not None:
            q, v = self.cell.object_joint_state()
            data = self._joints_enc.encode(ns, q, v)
            rec.record_raw(self._rec_joints, data, ns)
            if live:
                self.joints_pub.publish(data)
        for a in self.names:
            wrench = self._wrench_cdr.encode(ns, self.cell.grasp_wrench(a).tolist())
            rec.record_raw(self._rec_wrench[a], wrench, ns)
            if live:
                self.wrench_pub[a].publish(wrench)
        # /tf last: its forward kinematics refreshes PyBullet's cached link frames, and the
        # grasp wrench's moment is read in the frames of the step's solve (the cache before).
        self.scene.step(self.k, ns)

    def _actuate(self) -> None:
        """The torques for the step from state k: each arm's newest command, or a hold;
        between an arm's driver cycles (realtime) the torque of its last cycle."""
        for a in self.names:
            if not self._due(a) and self._held[a] is not None:
                self.cell.apply_torques(a, self._held[a])
                continue
            q, v, _ = self.cell.joint_state(a)
            tau, what = self.driver.torque(a, self.k, q, v)
            if what.startswith("hold: ") and self._throttle(f"hold_{a}"):
                self.get_logger().error(f"{a}: {what[6:]}")
            elif what.startswith("command: "):
                self.get_logger().info(f"{a}: {what[9:]}")
            self._held[a] = tau
            self.cell.apply_torques(a, tau)

    def _step(self) -> None:
        """Lockstep: every arm's command for the published state has come (or timed out)."""
        now = time.monotonic()
        self.cycles.add(now - self._t_pub)
        self._actuate()
        self.cell.step()
        self.k += 1
        self.received.clear()
        if self.k >= self.n_steps:
            self._finish()
            return
        self._publish_state()
        self._progress()

    def _realtime_tick(self) -> None:
        """Realtime, as a driver's cycle: the current state goes out, and the torque for
        the coming step is whatever has arrived (it answers an earlier state). A tick
        is the drivers' common period (`steps_per_tick` steps, each arm at its rate)."""
        if self.done:
            return
        now = time.monotonic()
        if not self._released and not self._release(now):
            return
        self.cycles.add(now - (self._wall0 + self.k * self.scenario.dt))  # how late this tick is
        for _ in range(self.steps_per_tick):
            # The state first, then the torques: no command can come in between (one
            # callback), and the arm modules get the state sooner (the actuation took
            # 100-200 us here).
            fresh = self.published_step != self.k  # state 0 went out at the start
            if fresh:
                self._publish_control()
            self._actuate()
            if fresh:
                self._publish_truth()
            self.cell.step()
            self.k += 1
            if self.k >= self.n_steps:
                self._finish()
                return
            self._progress()

    def _release(self, now: float) -> bool:
        """Realtime start: step once every arm has a command, or the start wait has run out
        (an arm without one is then held by the watchdog). The cycle's clock starts here."""
        waiting = [a for a in self.names if self.driver.arms[a].command is None]
        if waiting and now - self._wall0 < self.start_wait:
            return False
        if waiting:
            self.get_logger().error(
                f"no first command from {waiting} within {self.start_wait:g} s (realtime_start_wait_s): "
                "starting, those arms held"
            )
        self._released = True
        self._wall0 = now
        return True

    def _progress(self) -> None:
        if self.k % max(1, self.n_steps // 10) == 0:
            self.get_logger().info(f"t = {self.k * self.scenario.dt:.2f} s")

    def _finish(self) -> None:
        self._publish_state()  # the final state, for the recorder
        self.done = True
        self.diag_updater.update()  # the final counters, at once
        self.finished.set_result(True)
        d = self.diagnostics(late_steps=True)
        if self.summary_file:
            with open(self.summary_file, "w") as f:
                json.dump(d, f, indent=2)
        self.get_logger().info(
            f"done: {self.k} steps in {d['wall_time_s']:.2f} s ({self.k / max(d['wall_time_s'], 1e-9):.0f} steps/s), "
            f"{self.missed_steps} missed"
        )

    def diagnostics(self, late_steps: bool = False) -> dict:
        wall = (time.monotonic() - self._wall0) if self._wall0 else 0.0
        return {
            "steps": self.k,
            "missed_steps": self.missed_steps,
            "long_waits": self.long_waits,
            "rejected_commands": self.rejections.total,
            "command_age_steps": self.driver.summary(late_steps),
            "drivers": {a: self.scenario.arms[a].hardware.profile for a in self.names},
            "use_sim_time": bool(self.get_parameter("use_sim_time").value),
            **self.cell.actuation_summary(),
            "wall_time_s": wall,
            "done": self.done,
            "cycle_median_us": self.cycles.percentile_us(50) or 0.0,
            "cycle_p99_us": self.cycles.percentile_us(99) or 0.0,
        }

    def destroy_node(self):
        self.rec.close()
        self.cell.close()
        return super().destroy_node()


def main(argv: list[str] | None = None) -> int:
    from coord_ros.node_main import spin_node

    return spin_node(SimBridgeNode, argv, until=lambda n: n.finished)


if __name__ == "__main__":
    sys.exit(main())
