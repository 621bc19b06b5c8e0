"""Topic names, QoS, stamps and message <-> numpy conversions shared by every node.

Topics, relative (a cell namespace moves the whole graph; an arm module runs in
its arm's namespace <arm>). REP 103 frames, SI units:
  <arm>/joint_states                sensor_msgs/JointState       driver (bridge) -> arm module
  <arm>/effort_controller/commands  std_msgs/Float64MultiArray   arm module -> driver (bridge)
  <arm>/contact_state               sensor_msgs/JointState       arm module -> coordinator (CONTACT_STATE)
  <arm>/command                     sensor_msgs/JointState       coordinator -> arm module (COMMAND)
  <arm>/capacity                    geometry_msgs/WrenchStamped  arm module -> coordinator, decimated
  <arm>/grasp                       std_srvs/SetBool             bridge service (the gripper)
  <arm>/grasp_wrench_truth          geometry_msgs/WrenchStamped  bridge, evaluation only (recorded every step)
  object/odom_truth                 nav_msgs/Odometry            bridge, evaluation only (recorded every step)
  object/joint_states_truth         sensor_msgs/JointState       bridge, evaluation only: object joints
  object/<joint>/wrench             geometry_msgs/WrenchStamped  bridge: a junction's F/T sensor (recorded every step)
  coordinator/object_estimate       sensor_msgs/JointState       coordinator: its x, xd (objects with joints)
  coordinator/junction_wrenches     sensor_msgs/JointState       coordinator: predicted junction wrenches, decimated
  object/odom                       nav_msgs/Odometry            optional external estimate
  coordinator/error                 geometry_msgs/TwistStamped   coordinator diagnostics, decimated
  coordinator/internal_force        sensor_msgs/JointState       F_Ic commanded, 6 per arm, decimated
  /clock                            rosgraph_msgs/Clock          bridge, when a node needs sim time
Mode switching (docs/modes.md):
  <arm>/set_cooperative             std_srvs/SetBool             coordinator service (it decides the group)
  <arm>/tool_target                 geometry_msgs/PoseStamped    -> arm module (independent mode)
  <arm>/mode                        std_msgs/String              arm module, transient local depth 1
  <arm>/path_time                   sensor_msgs/TimeReference    arm module, transient local depth 1 (modes.PATH_STATES)
  <arm>/grasp_state                 std_msgs/Bool                bridge (the gripper), transient local depth 1
  coordinator/group                 diagnostic_msgs/DiagnosticArray  coordinator, transient local depth 1
  sequencer/events                  diagnostic_msgs/DiagnosticArray  sequencer, transient local depth 100
  /diagnostics                      diagnostic_msgs/DiagnosticArray  every node, 1 Hz (coord_ros.diagnostics)
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

from coord_common.modes import PATH_STATES
from coord_common.se3 import all_finite, pose_from_wire, pose_to_wire
from coord_ros.cdr import CdrError, JointStateDecoder, JointStateEncoder

WORLD_FRAME = "world"
OBJECT_JOINTS_TRUTH = "object/joint_states_truth"  # a parts-matching object's joints, from the simulator
OBJECT_ESTIMATE = "coordinator/object_estimate"  # the coordinator's x and xd (state_to_world's form)
JUNCTION_PREDICTION = "coordinator/junction_wrenches"  # the coordinator's predicted junction wrenches


def junction_wrench_topic(junction: str) -> str:
    """A junction's force/torque sensor: geometry_msgs/WrenchStamped, [f; m] the parent part applies
    to the child at the junction frame (frame_id the joint's name), docs/junctions.md."""
    return f"object/{junction}/wrench"


def junction_prediction_names(junctions: list[str], squeezes: list[str]) -> list[str]:
    """The entries of coordinator/junction_wrenches: each junction's predicted [f; m], then the
    size of each junction squeeze's F_Ic, `squeeze<i>/<junction>` (i among the junction squeezes)."""
    parts = ("f_x", "f_y", "f_z", "m_x", "m_y", "m_z")
    return [f"{j}/{c}" for j in junctions for c in parts] + [f"squeeze{i}/{j}" for i, j in enumerate(squeezes)]

# Reliable, and deep enough that a subscriber lagging under load (the recorder on
# 2 busy cores) loses nothing: with depth 10 it sometimes dropped a sample.
CONTROL_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=200,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
# Realtime: a controller takes the newest sample, and never works off a backlog that a
# loaded machine builds up (ros2_control's controllers keep only the newest command, in
# a realtime buffer): the control path's subscriptions keep the last one.
NEWEST_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


# Lockstep: keep all. A flood of bad messages on a control topic (10 kHz here) overran a
# KEEP_LAST 200 reader while the node was busy, and the good message of a step was
# displaced: 6 steps missed in 4000. With KEEP_ALL a full reader refuses what comes, it
# never drops what it holds; a reliable writer (every node of the graph) resends later.
LOCKSTEP_SUB_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_ALL,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


def control_sub_qos(timing: str) -> QoSProfile:
    """The control path's subscriptions: every message in lockstep, the newest in realtime."""
    return LOCKSTEP_SUB_QOS if timing == "lockstep" else NEWEST_QOS


# Liveliness of the arm modules' contact states (docs/modes.md, "A lost arm"): the DDS
# participant of a live publisher asserts it (AUTOMATIC) at least every lease; a process
# killed stops asserting, and the coordinator's subscription hears of it once the lease
# has run out (about 0.45 s after a kill -9 with a 0.3 s lease, seen here). The
# subscription must ask for a finite lease no shorter than the publisher's: with the
# default (infinite) it gets no event. A default-QoS subscriber (ros2 topic echo, the
# recorder) still matches: AUTOMATIC with any lease offers what it asks for.
LIVELINESS_LEASE_S = 0.3


def _with_liveliness(profile: QoSProfile) -> QoSProfile:
    return QoSProfile(
        history=profile.history,
        depth=profile.depth,
        reliability=profile.reliability,
        durability=profile.durability,
        liveliness=LivelinessPolicy.AUTOMATIC,
        liveliness_lease_duration=Duration(nanoseconds=int(LIVELINESS_LEASE_S * 1e9)),
    )


CONTACT_STATE_QOS = _with_liveliness(CONTROL_QOS)  # <arm>/contact_state's publisher (the arm module)


def contact_sub_qos(timing: str) -> QoSProfile:
    """The coordinator's <arm>/contact_state subscription: control_sub_qos with the
    liveliness lease, so that it is told when an arm module's process is gone."""
    return _with_liveliness(control_sub_qos(timing))


LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
# Publishers of latched state (/<arm>/mode, /coordinator/group): depth 1 as tf_static,
# so a late subscriber (`ros2 topic echo --once`) gets the current value, not the oldest.
STATE_QOS = LATCHED_QOS
# Subscribers of state that act on live changes only (arm modules, coordinator): volatile,
# so a publisher with the CLI's default QoS (reliable, volatile) matches too; a
# transient-local subscription never matches one (rclpy then logs "incompatible QoS",
# and no message arrives). The latch is not needed there: every node starts from the
# scenario's modes and grasps. Depth 20: a burst of changes is not cut to its last.
STATE_SUB_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=20,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
# A log of state changes, for consumers that need every one, including those before
# they joined: /sequencer/events (one message per event) and the recorder's state
# subscriptions (mode switches, group history). Transient local, deep.
STATE_LOG_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


def topic(arm: str, name: str) -> str:
    """An arm's topic as a node outside the arm's namespace names it (relative)."""
    return f"{arm}/{name}"


# ---------------------------------------------------------------- stamps
def stamp_ns(msg_stamp) -> int:
    return msg_stamp.sec * 1_000_000_000 + msg_stamp.nanosec


def set_stamp(msg_stamp, ns: int) -> None:
    msg_stamp.sec, msg_stamp.nanosec = divmod(int(ns), 1_000_000_000)


# ---------------------------------------------------------------- conversions
def pose_to_msg(X: pin.SE3, pose_msg) -> None:
    t, q = pose_to_wire(X)
    pose_msg.position.x, pose_msg.position.y, pose_msg.position.z = float(t[0]), float(t[1]), float(t[2])
    o = pose_msg.orientation
    o.x, o.y, o.z, o.w = float(q[0]), float(q[1]), float(q[2]), float(q[3])


def msg_to_pose(pose_msg) -> pin.SE3:
    p, o = pose_msg.position, pose_msg.orientation
    return pose_from_wire((p.x, p.y, p.z), (o.x, o.y, o.z, o.w))


def vec6_to_msg(v: np.ndarray, lin_msg, ang_msg) -> None:
    lin_msg.x, lin_msg.y, lin_msg.z = float(v[0]), float(v[1]), float(v[2])
    ang_msg.x, ang_msg.y, ang_msg.z = float(v[3]), float(v[4]), float(v[5])


def msg_to_vec6(lin_msg, ang_msg) -> np.ndarray:
    return np.array([lin_msg.x, lin_msg.y, lin_msg.z, ang_msg.x, ang_msg.y, ang_msg.z])


def group_to_msg(msg, ns: int, status: dict[str, dict], levels: dict[str, int] | None = None) -> None:
    """/coordinator/group as diagnostic_msgs/DiagnosticArray: the stamp is the first
    step the membership applies to; one status per arm, `message` its status
    (out | joining | cooperative | leaving | lost), values can_leave, share_scale, note;
    `level` per arm from `levels` (OK when not given; coord_coordinator.health)."""
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

    set_stamp(msg.header.stamp, ns)
    levels = levels or {}
    msg.status = [
        DiagnosticStatus(
            level=bytes([levels.get(a, 0)]),
            name=a,
            message=st["status"],
            values=[
                KeyValue(key="can_leave", value=str(bool(st["can_leave"])).lower()),
                KeyValue(key="share_scale", value=f"{st['share_scale']:.6f}"),
                KeyValue(key="note", value=st["note"]),
            ],
        )
        for a, st in status.items()
    ]


def msg_to_group(msg) -> tuple[int, dict[str, dict]]:
    out = {}
    for st in msg.status:
        kv = {v.key: v.value for v in st.values}
        out[st.name] = {
            "status": st.message,
            "can_leave": kv.get("can_leave") == "true",
            "share_scale": float(kv.get("share_scale", "nan")),
            "note": kv.get("note", ""),
        }
    return stamp_ns(msg.header.stamp), out


# ---------------------------------------------------------------- the control path: one message per hop
# Both hops carry a stamped vector in sensor_msgs/JointState's `position` (the cheapest
# standard type with a header, measured by coord_bringup.bench_messages), each entry
# named, so `ros2 topic echo` shows what it is and a wrong layout is refused. The nodes
# send and take them as CDR bytes (coord_ros.cdr): the typed helpers below are for
# tools and tests.
CONTACT_STATE = ("x", "y", "z", "qx", "qy", "qz", "qw", "vx", "vy", "vz", "wx", "wy", "wz")
# path_t: the path time x_d was sampled at for the step (coord_common.path_clock), which an arm
# module reports when its coordinator is lost, so that a restarted one resumes from there.
COMMAND = (
    "psi_x", "psi_y", "psi_z", "psi_rx", "psi_ry", "psi_rz", "f_x", "f_y", "f_z", "m_x", "m_y", "m_z", "path_t"
)


def contact_state_encoder() -> JointStateEncoder:
    return JointStateEncoder(WORLD_FRAME, CONTACT_STATE, len(CONTACT_STATE))


def command_encoder() -> JointStateEncoder:
    return JointStateEncoder(WORLD_FRAME, COMMAND, len(COMMAND))


def contact_state_values(X: pin.SE3, twist: np.ndarray) -> list[float]:
    """The tool (grasp) frame's pose in `world` and its twist [v; w] at the tool
    origin, world axes, as `position` carries them (pose_to_wire's numbers)."""
    q = pin.Quaternion(X.rotation)
    return [*X.translation.tolist(), q.x, q.y, q.z, q.w, *np.asarray(twist, dtype=float).tolist()]


def parse_contact_state(frame: str, names, position) -> tuple[pin.SE3, np.ndarray]:
    """(pose, twist) of a contact state; ValueError on a wrong layout, frame,
    quaternion or a non-finite value."""
    _check_layout(frame, names, position, CONTACT_STATE, "contact state")
    p = np.asarray(position, dtype=float)
    if not all_finite(p):
        raise ValueError("non-finite pose or twist")
    return pose_from_wire(p[:3], p[3:7]), p[7:]


def parse_command(frame: str, names, position) -> tuple[np.ndarray, np.ndarray, float]:
    """(psi, f_s, path_t); ValueError on a wrong layout or frame (values are the core's to check)."""
    _check_layout(frame, names, position, COMMAND, "command")
    p = np.asarray(position, dtype=float)
    return p[:6], p[6:12], float(p[12])


def decode_contact_state(decoder: JointStateDecoder, data: bytes) -> tuple[int, pin.SE3, np.ndarray]:
    try:
        ns, frame, names, position, _, _ = decoder.decode(data)
    except CdrError as exc:
        raise ValueError(f"not a sensor_msgs/JointState: {exc}") from None
    if not decoder.same_layout(names):
        _check_layout(frame, names, position, CONTACT_STATE, "contact state")
        decoder.checked = names
    if not all_finite(position):
        raise ValueError("non-finite pose or twist")
    return ns, pose_from_wire(position[:3], position[3:7]), position[7:]


def decode_command(decoder: JointStateDecoder, data: bytes) -> tuple[int, np.ndarray, np.ndarray, float]:
    try:
        ns, frame, names, position, _, _ = decoder.decode(data)
    except CdrError as exc:
        raise ValueError(f"not a sensor_msgs/JointState: {exc}") from None
    if not decoder.same_layout(names):
        _check_layout(frame, names, position, COMMAND, "command")
        decoder.checked = names
    return ns, position[:6], position[6:12], float(position[12])


def _check_layout(frame: str, names, position, expected: tuple[str, ...], what: str) -> None:
    if frame != WORLD_FRAME:
        raise ValueError(f"{what} in frame {frame!r}, expected {WORLD_FRAME!r}")
    if len(position) != len(expected) or tuple(names) != expected:
        raise ValueError(f"{what}: expected positions named {', '.join(expected)}; got {len(position)} values")


def contact_state_fill(msg, ns: int, X: pin.SE3, twist: np.ndarray) -> None:
    """A typed contact state (tools, tests)."""
    set_stamp(msg.header.stamp, ns)
    msg.header.frame_id = WORLD_FRAME
    msg.name = list(CONTACT_STATE)
    msg.position = contact_state_values(X, twist)


def msg_to_contact_state(msg) -> tuple[int, pin.SE3, np.ndarray]:
    return (stamp_ns(msg.header.stamp), *parse_contact_state(msg.header.frame_id, msg.name, msg.position))


# <arm>/path_time (docs/interfaces.md): `source` one of coord_common.modes.PATH_STATES;
# `time_ref` the path time of the last command used and header.stamp that command's stamp.


def path_time_fill(msg, state: str, stamp: int = 0, path_t: float = 0.0) -> None:
    if state not in PATH_STATES:
        raise ValueError(f"path time state {state!r}: one of {', '.join(PATH_STATES)}")
    set_stamp(msg.header.stamp, stamp)
    msg.header.frame_id = ""
    ns = int(round(path_t * 1e9))
    msg.time_ref.sec, msg.time_ref.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
    msg.source = state


def msg_to_path_time(msg) -> tuple[str, int, float]:
    """(state, stamp of the last command used, its path time); ValueError on an unknown state."""
    if msg.source not in PATH_STATES:
        raise ValueError(f"source {msg.source!r}: expected one of {', '.join(PATH_STATES)}")
    return msg.source, stamp_ns(msg.header.stamp), msg.time_ref.sec + msg.time_ref.nanosec * 1e-9


def command_fill(msg, ns: int, psi: np.ndarray, f_s: np.ndarray, path_t: float = 0.0) -> None:
    """A typed command (tools, tests)."""
    set_stamp(msg.header.stamp, ns)
    msg.header.frame_id = WORLD_FRAME
    msg.name = list(COMMAND)
    msg.position = [*np.asarray(psi, dtype=float).tolist(), *np.asarray(f_s, dtype=float).tolist(), float(path_t)]


def msg_to_command(msg) -> tuple[int, np.ndarray, np.ndarray, float]:
    return (stamp_ns(msg.header.stamp), *parse_command(msg.header.frame_id, msg.name, msg.position))


def object_estimate_names(joint_names: list[str]) -> list[str]:
    """The entries of coordinator/object_estimate: the root's world position and rotation
    vector (coord_common.object_model.state_to_world), then each object joint."""
    return ["x", "y", "z", "rx", "ry", "rz", *joint_names]
