"""Two runs' recorded time series, compared bit for bit (the benchmark's `cpu_hog` and
`flood` parts, coord_bringup.bench): is a lockstep run under load the same run?

A series is a topic's samples as (stamp_ns, float64 values): the bag's log time (the
header stamp, k dt) and the message's numbers (a JointState's position, velocity and
effort; an Odometry's pose and twist; a Float64MultiArray's data; a wrench). Samples
are paired by stamp (several at one stamp: in a fixed order); a pair differs when its
values are not the same bits, and a sample without a partner counts as differing.

Also: the per-topic rejection counters each node last reported on /diagnostics.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from coord_ros.bag import bag_topics, read_bag
from coord_ros.cdr import decode_float64_array, decode_joint_state

Sample = tuple[int, np.ndarray]


def compare_series(a: dict[str, list[Sample]], b: dict[str, list[Sample]]) -> dict:
    """Per topic (those of either side): samples on each side, `differing` samples
    (pairs not bit-identical, plus the unpaired), `unpaired`, and `max_abs_diff` over
    the pairs of one shape (inf where one is NaN and the other not; None without a
    pair); and over all topics `differing` and `max_abs_diff`."""
    out: dict = {"topics": {}}
    total, worst = 0, None
    for topic in sorted(set(a) | set(b)):
        ga, gb = _by_stamp(a.get(topic, [])), _by_stamp(b.get(topic, []))
        differing = unpaired = 0
        mx = None
        for stamp in set(ga) | set(gb):
            xa, xb = ga.get(stamp, []), gb.get(stamp, [])
            unpaired += abs(len(xa) - len(xb))
            for va, vb in zip(xa, xb):
                if va.shape != vb.shape:
                    differing += 1
                    continue
                if va.tobytes() != vb.tobytes():
                    differing += 1
                d = _max_abs_diff(va, vb)
                mx = d if mx is None else max(mx, d)
        differing += unpaired
        out["topics"][topic] = {
            "samples": [len(a.get(topic, [])), len(b.get(topic, []))],
            "differing": differing,
            "unpaired": unpaired,
            "max_abs_diff": mx,
        }
        total += differing
        if mx is not None:
            worst = mx if worst is None else max(worst, mx)
    out["differing"] = total
    out["max_abs_diff"] = worst
    return out


def _by_stamp(samples: list[Sample]) -> dict[int, list[np.ndarray]]:
    g: dict[int, list[np.ndarray]] = defaultdict(list)
    for stamp, v in samples:
        g[int(stamp)].append(np.ascontiguousarray(v, dtype=np.float64))
    for vs in g.values():
        vs.sort(key=lambda v: (v.shape, v.tobytes()))  # an order that does not depend on the bag's
    return g


def _max_abs_diff(va: np.ndarray, vb: np.ndarray) -> float:
    if va.size == 0:
        return 0.0
    na, nb = np.isnan(va), np.isnan(vb)
    if (na != nb).any():
        return float("inf")
    ok = ~na
    if not ok.any():
        return 0.0
    with np.errstate(invalid="ignore"):
        d = np.abs(va[ok] - vb[ok])
    d = np.where(np.isnan(d), np.inf, d)  # inf - inf
    return float(d.max())


def message_values(msgtype: str, data: bytes) -> np.ndarray:
    """A recorded message's numbers, from its CDR bytes (the types the control path, the
    truth and the coordinator's error use; stamps are the log time); a type not known
    here: its bytes, one value per byte (so its max_abs_diff is not a size)."""
    if msgtype == "sensor_msgs/msg/JointState":
        _, _, _, p, v, e = decode_joint_state(data)
        return np.concatenate([p, v, e])
    if msgtype == "std_msgs/msg/Float64MultiArray":
        return decode_float64_array(data)
    from rclpy.serialization import deserialize_message

    if msgtype == "nav_msgs/msg/Odometry":
        from nav_msgs.msg import Odometry

        m = deserialize_message(data, Odometry)
        p, o, t = m.pose.pose.position, m.pose.pose.orientation, m.twist.twist
        lin, ang = t.linear, t.angular
        return np.array([p.x, p.y, p.z, o.x, o.y, o.z, o.w, lin.x, lin.y, lin.z, ang.x, ang.y, ang.z])
    if msgtype == "geometry_msgs/msg/WrenchStamped":
        from geometry_msgs.msg import WrenchStamped

        w = deserialize_message(data, WrenchStamped).wrench
        return np.array([w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z])
    if msgtype == "geometry_msgs/msg/TwistStamped":
        from geometry_msgs.msg import TwistStamped

        t = deserialize_message(data, TwistStamped).twist
        return np.array([t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z])
    return np.frombuffer(data, dtype=np.uint8).astype(np.float64)


def read_series(bag_dir: str, topics) -> dict[str, list[Sample]]:
    """The wanted topics of a bag (those present) as series."""
    present = bag_topics(bag_dir)
    wanted = [t for t in topics if t in present]
    out: dict[str, list[Sample]] = {t: [] for t in wanted}
    for m in read_bag(bag_dir, wanted, decode="raw"):
        out[m.topic].append((m.log_time_ns, message_values(m.type, m.msg)))
    return out


def compare_bags(bag_a: str, bag_b: str, topics) -> dict:
    """compare_series of two bags' wanted topics."""
    return compare_series(read_series(bag_a, topics), read_series(bag_b, topics))


def last_rejections(bag_dir: str) -> dict[str, dict[str, int]]:
    """Each node's per-topic rejection counters (`rejected/<topic>` values) in the last
    status it recorded on /diagnostics: the bridge's and the arm modules' are final
    (written as they finish), the coordinator's up to one period old."""
    out: dict[str, dict[str, int]] = {}
    if "/diagnostics" not in bag_topics(bag_dir):
        return out
    for m in read_bag(bag_dir, ["/diagnostics"], decode="rclpy"):
        for st in m.msg.status:
            out[st.name] = status_rejections(st)
    return out


def status_rejections(status) -> dict[str, int]:
    """A diagnostic_msgs/DiagnosticStatus's per-topic rejection counters (`rejected/<topic>`)."""
    counts = {}
    for kv in status.values:
        if kv.key.startswith("rejected/"):
            try:
                counts[kv.key[len("rejected/") :]] = int(kv.value)
            except ValueError:
                pass
    return counts
