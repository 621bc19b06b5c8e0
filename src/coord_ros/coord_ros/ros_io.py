"""Topic names, QoS, stamps and message <-> numpy conversions shared by every node.

Topics (per arm namespace /<arm>; REP 103 frames, SI units):
  /<arm>/joint_states                sensor_msgs/JointState       bridge -> arm module
  /<arm>/effort_controller/commands  std_msgs/Float64MultiArray   arm module -> bridge
  /<arm>/contact_odom                nav_msgs/Odometry            arm module -> coordinator
  /<arm>/psi                         geometry_msgs/AccelStamped   coordinator -> arm module
  /<arm>/f_s                         geometry_msgs/WrenchStamped  coordinator -> arm module
  /<arm>/grasp                       std_srvs/SetBool             bridge service
  /<arm>/grasp_wrench_truth          geometry_msgs/WrenchStamped  bridge, evaluation only
  /object/odom_truth                 nav_msgs/Odometry            bridge, evaluation only
  /object/joint_states_truth         sensor_msgs/JointState       bridge, evaluation only: object joints
  /coordinator/object_estimate       sensor_msgs/JointState       coordinator: its x, xd (objects with joints)
  /object/odom                       nav_msgs/Odometry            optional external estimate
  /coordinator/error                 geometry_msgs/TwistStamped   coordinator diagnostics
  /coordinator/internal_force        std_msgs/Float64MultiArray   F_Ic commanded (6k)
  /sim/diagnostics                   diagnostic_msgs/DiagnosticArray  bridge counters
  /clock                             rosgraph_msgs/Clock          bridge
Mode switching (docs/modes.md):
  /<arm>/set_cooperative             std_srvs/SetBool             arm module service
  /<arm>/tool_target                 geometry_msgs/PoseStamped    -> arm module (independent mode)
  /<arm>/mode                        std_msgs/String              arm module, transient local
  /<arm>/grasp_state                 std_msgs/Bool                bridge (the gripper), transient local
  /coordinator/group                 diagnostic_msgs/DiagnosticArray  coordinator, transient local
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from coord_common.se3 import pose_from_wire, pose_to_wire

WORLD_FRAME = "world"
OBJECT_JOINTS_TRUTH = "/object/joint_states_truth"  # a parts-matching object's joints, from the simulator
OBJECT_ESTIMATE = "/coordinator/object_estimate"  # the coordinator's x and xd (state_to_world's form)

# Reliable, and deep enough that a subscriber lagging under load (the recorder on
# 2 busy cores) loses nothing: with depth 10 it sometimes dropped a sample.
CONTROL_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=200,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
# Transient local, and deep enough that no change of a burst is lost to a live subscriber.
STATE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=20,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


def topic(arm: str, name: str) -> str:
    return f"/{arm}/{name}"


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


def odom_fill(msg, ns: int, child: str, X: pin.SE3, twist: np.ndarray) -> None:
    """nav_msgs/Odometry: pose of `child` in world, twist at its origin. We use
    world-aligned axes for the twist (stated in docs/interfaces.md) since that
    is what the control law consumes."""
    set_stamp(msg.header.stamp, ns)
    msg.header.frame_id = WORLD_FRAME
    msg.child_frame_id = child
    pose_to_msg(X, msg.pose.pose)
    vec6_to_msg(twist, msg.twist.twist.linear, msg.twist.twist.angular)


def group_to_msg(msg, ns: int, status: dict[str, dict]) -> None:
    """/coordinator/group as diagnostic_msgs/DiagnosticArray: the stamp is the first
    step the membership applies to; one status per arm, `message` its status
    (out | joining | cooperative | leaving), values can_leave, share_scale, note."""
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

    set_stamp(msg.header.stamp, ns)
    msg.status = [
        DiagnosticStatus(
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


def object_estimate_names(joint_names: list[str]) -> list[str]:
    """The entries of /coordinator/object_estimate: the root's world position and rotation
    vector (coord_common.object_model.state_to_world), then each object joint."""
    return ["x", "y", "z", "rx", "ry", "rz", *joint_names]
