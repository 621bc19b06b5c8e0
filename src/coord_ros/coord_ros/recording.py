"""In-process recording: each node appends what it publishes (and evaluation-only
truth it never publishes) to a part file of its own, serialized at once, with no
DDS traffic; after the run coord_ros.bag merges the parts into one rosbag2.

Per-message DDS costs dominate this system (50-135 us of CPU per message sent or
received in rclpy here), so evaluation must not subscribe per step; a record()
costs one rclpy serialization (about 5 us for a 7-joint JointState) and a list
append.

    rec = Recorder(out_dir / "recording", "sim_bridge")
    js = rec.channel("/left/joint_states", JointState, CONTROL_QOS)
    rec.record(js, msg)                      # log time = msg.header.stamp
    rec.record(clock_ch, clock_msg, k_ns)    # messages without a header: give the stamp
    tf = rec.channel("/tf", TF_MESSAGE, TF_QOS)
    rec.record_tf(tf, link_transforms(k_ns, poses))
    rec.robot_description(urdf_text)
    rec.close()

Part file (`<node>.coordrec`, little endian), append-only so that a node killed
with SIGKILL leaves a readable prefix of whole records:

    b"COORDREC1\\n"
    record := kind:u8 length:u32 payload[length]
      kind 1 channel: JSON {"id", "topic", "type", "qos"}
      kind 2 message: channel:u16 log_time_ns:i64 CDR bytes (with their 4-byte encapsulation header)
      kind 3 end:     JSON {"messages"}  (written by close(): the part is complete)
"""

from __future__ import annotations

import json
import math
import os
import re
import struct
from collections.abc import Iterable, Mapping, Sequence
from typing import Any, NamedTuple

from rclpy.duration import Duration
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy
from rclpy.type_support import check_for_type_support

MAGIC = b"COORDREC1\n"
PART_SUFFIX = ".coordrec"
KIND_CHANNEL, KIND_MESSAGE, KIND_END = 1, 2, 3
RECORD_HEAD = struct.Struct("<BI")  # kind, payload length
MESSAGE_HEAD = struct.Struct("<BIHq")  # kind, length, channel, log time
MESSAGE_PREFIX = MESSAGE_HEAD.size - RECORD_HEAD.size  # channel + log time inside the payload

TF_MESSAGE = "tf2_msgs/msg/TFMessage"  # not installed here: recorded as hand-written CDR
ROBOT_DESCRIPTION = "/robot_description"
TF_TOPIC, TF_STATIC_TOPIC = "/tf", "/tf_static"

# As tf2_ros publishes: /tf reliable volatile depth 100; /tf_static and /robot_description
# (robot_state_publisher) transient local depth 1, so a late subscriber gets them.
TF_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
LATCHED_DESCRIPTION_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
TF_STATIC_QOS = LATCHED_DESCRIPTION_QOS  # as tf2_ros' StaticTransformBroadcaster
# What a channel recorded with qos=None offers in the bag: rclpy's default profile.
DEFAULT_QOS = QoSProfile(depth=10)


def type_name(msg_type: Any) -> str:
    """'pkg/msg/Name' of an rclpy message class, or the string itself."""
    if isinstance(msg_type, str):
        if not re.fullmatch(r"[A-Za-z0-9_]+/msg/[A-Za-z0-9_]+", msg_type):
            raise ValueError(f"message type {msg_type!r}: expected 'package/msg/Name'")
        return msg_type
    return f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"


def _duration(d: Duration) -> dict[str, int]:
    sec, nsec = divmod(int(d.nanoseconds), 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def qos_to_dict(qos: QoSProfile) -> dict[str, Any]:
    """A QoS profile as rosbag2 (metadata version 9) writes offered_qos_profiles."""
    return {
        "history": HistoryPolicy(qos.history).name.lower(),
        "depth": int(qos.depth),
        "reliability": ReliabilityPolicy(qos.reliability).name.lower(),
        "durability": DurabilityPolicy(qos.durability).name.lower(),
        "deadline": _duration(qos.deadline),
        "lifespan": _duration(qos.lifespan),
        "liveliness": LivelinessPolicy(qos.liveliness).name.lower(),
        "liveliness_lease_duration": _duration(qos.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(qos.avoid_ros_namespace_conventions),
    }


def part_file_name(node_name: str) -> str:
    """'/left/arm_module' -> 'left__arm_module.coordrec'."""
    safe = re.sub(r"[^A-Za-z0-9_.-]+", "__", node_name.strip("/")) or "node"
    return safe + PART_SUFFIX


class _Channel(NamedTuple):
    topic: str
    type: str
    msg_class: Any  # None for raw / hand-written CDR channels


class Recorder:
    """Buffers serialized messages of one node and appends them to its part file
    every `flush_every` messages or `flush_bytes` bytes, whichever comes first."""

    def __init__(
        self, directory: str | os.PathLike, node_name: str, flush_every: int = 500, flush_bytes: int = 1 << 20
    ):
        os.makedirs(directory, exist_ok=True)
        # A node restarted within the run (a coordinator brought back) adds a part of its own.
        self.path = os.path.join(os.fspath(directory), part_file_name(node_name))
        restart = 1
        while os.path.exists(self.path):
            restart += 1
            self.path = os.path.join(os.fspath(directory), part_file_name(f"{node_name}.{restart}"))
        self.node_name = node_name
        self.flush_every = max(1, int(flush_every))
        self.flush_bytes = max(1, int(flush_bytes))
        self._fd: int | None = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self._buf: list[bytes] = [MAGIC]
        self._pending = 0
        self._bytes = len(MAGIC)
        self._channels: list[_Channel] = []
        self._by_key: dict[tuple[str, str], int] = {}
        self.messages = 0
        self._flush()  # the header at once: an empty run still leaves a valid part

    # ------------------------------------------------------------------ channels
    def channel(self, topic: str, msg_type: Any, qos: QoSProfile | None = None) -> int:
        """Register a topic; returns the id for record(). `msg_type` is an rclpy
        message class, or a 'pkg/msg/Name' string for types whose Python package
        is not installed (record those with record_raw or record_tf)."""
        name = type_name(msg_type)
        key = (topic, name)
        if key in self._by_key:
            return self._by_key[key]
        cls = None
        if not isinstance(msg_type, str):
            check_for_type_support(msg_type)  # once here, not per record()
            cls = msg_type
        cid = len(self._channels) + 1
        if cid > 0xFFFF:
            raise ValueError("too many channels in one recording")
        self._channels.append(_Channel(topic, name, cls))
        self._by_key[key] = cid
        meta = {"id": cid, "topic": topic, "type": name, "qos": qos_to_dict(qos if qos is not None else DEFAULT_QOS)}
        payload = json.dumps(meta).encode()
        self._append(RECORD_HEAD.pack(KIND_CHANNEL, len(payload)) + payload)
        return cid

    # ------------------------------------------------------------------ messages
    def record(self, channel_id: int, msg: Any, stamp_ns: int | None = None) -> None:
        """Serialize `msg` now (the caller may reuse it) and buffer it at log time
        `stamp_ns`; None takes the message's header stamp."""
        if stamp_ns is None:
            s = msg.header.stamp
            stamp_ns = s.sec * 1_000_000_000 + s.nanosec
        data = _rclpy.rclpy_serialize(msg, self._channels[channel_id - 1].msg_class)
        self._buf.append(MESSAGE_HEAD.pack(KIND_MESSAGE, MESSAGE_PREFIX + len(data), channel_id, stamp_ns))
        self._buf.append(data)
        self.messages += 1
        self._pending += 1
        self._bytes += len(data)
        if self._pending >= self.flush_every or self._bytes >= self.flush_bytes:
            self._flush()

    def record_raw(self, channel_id: int, cdr: bytes, stamp_ns: int) -> None:
        """Buffer an already serialized message (CDR with its encapsulation header)."""
        if len(cdr) < 4:
            raise ValueError("CDR data shorter than its encapsulation header")
        self._append(MESSAGE_HEAD.pack(KIND_MESSAGE, MESSAGE_PREFIX + len(cdr), channel_id, int(stamp_ns)) + cdr)
        self.messages += 1

    def record_tf(self, channel_id: int, transforms: Sequence[TransformData], stamp_ns: int | None = None) -> None:
        """A tf2_msgs/TFMessage of `transforms`; log time = the first one's stamp by default."""
        if stamp_ns is None:
            stamp_ns = transforms[0].stamp_ns if transforms else 0
        self.record_raw(channel_id, tf_message_cdr(transforms), stamp_ns)

    def robot_description(self, urdf: str, topic: str = ROBOT_DESCRIPTION, stamp_ns: int = 0) -> int:
        """The latched std_msgs/String a robot_state_publisher would offer."""
        from std_msgs.msg import String

        cid = self.channel(topic, String, LATCHED_DESCRIPTION_QOS)
        self.record(cid, String(data=urdf), stamp_ns)
        return cid

    # ------------------------------------------------------------------ files
    def _append(self, chunk: bytes) -> None:
        self._buf.append(chunk)
        self._pending += 1
        self._bytes += len(chunk)
        if self._pending >= self.flush_every or self._bytes >= self.flush_bytes:
            self._flush()

    def _flush(self) -> None:
        if self._fd is None or not self._buf:
            return
        data = b"".join(self._buf)
        self._buf.clear()
        self._pending = self._bytes = 0
        view = memoryview(data)
        while view:  # one write per flush: a SIGKILL cuts at most the record being written
            n = os.write(self._fd, view)
            view = view[n:]

    def flush(self) -> None:
        """Hand everything buffered to the OS (it survives the process from then on)."""
        self._flush()

    def close(self) -> None:
        """Flush and mark the part complete; further calls do nothing."""
        if self._fd is None:
            return
        payload = json.dumps({"messages": self.messages}).encode()
        self._buf.append(RECORD_HEAD.pack(KIND_END, len(payload)) + payload)
        self._flush()
        os.close(self._fd)
        self._fd = None

    @property
    def closed(self) -> bool:
        return self._fd is None

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ---------------------------------------------------------------------- reading parts
class PartChannel(NamedTuple):
    id: int
    topic: str
    type: str
    qos: dict[str, Any]


class Part(NamedTuple):
    path: str
    channels: dict[int, PartChannel]
    messages: list[tuple[int, int, bytes]]  # (log time, channel, CDR), in recording order
    complete: bool  # close() ran: an end record was found
    cut_bytes: int  # bytes after the last whole record (a record cut mid-write)
    problem: str  # why reading stopped early, or ""


def read_part(path: str | os.PathLike) -> Part:
    """Every whole record of a part file; tolerant of a file cut anywhere."""
    path = os.fspath(path)
    with open(path, "rb") as f:
        data = f.read()
    channels: dict[int, PartChannel] = {}
    messages: list[tuple[int, int, bytes]] = []
    if not data.startswith(MAGIC):
        problem = "empty file" if not data else "not a coord recording (bad magic)"
        return Part(path, channels, messages, False, len(data), problem)
    pos, end, complete, problem = len(MAGIC), len(data), False, ""
    head, mhead = RECORD_HEAD.size, MESSAGE_PREFIX
    while pos < end:
        if pos + head > end:
            problem = "cut inside a record header"
            break
        kind, length = RECORD_HEAD.unpack_from(data, pos)
        start, stop = pos + head, pos + head + length
        if stop > end:
            problem = "cut inside a record"
            break
        if kind == KIND_MESSAGE:
            if length < mhead + 4:
                problem = f"malformed message record at byte {pos}"
                break
            cid, stamp = struct.unpack_from("<Hq", data, start)
            if cid not in channels:
                problem = f"message on unknown channel {cid} at byte {pos}"
                break
            messages.append((stamp, cid, data[start + mhead : stop]))
        elif kind == KIND_CHANNEL:
            meta = json.loads(data[start:stop])
            channels[meta["id"]] = PartChannel(meta["id"], meta["topic"], meta["type"], meta["qos"])
        elif kind == KIND_END:
            complete = True
        else:
            problem = f"unknown record kind {kind} at byte {pos}"
            break
        pos = stop
    return Part(path, channels, messages, complete, end - pos, problem)


# ---------------------------------------------------------------------- /tf
class TransformData(NamedTuple):
    """A geometry_msgs/TransformStamped: `child` in `parent`, quaternion (x, y, z, w)."""

    stamp_ns: int
    parent: str
    child: str
    translation: tuple[float, float, float]
    rotation: tuple[float, float, float, float]


def link_transforms(
    stamp_ns: int,
    poses: Mapping[str, tuple[Sequence[float], Sequence[float]]],
    parent: str = "world",
    prefix: str = "",
) -> list[TransformData]:
    """world -> link transforms from per-link world poses {link: (position, quaternion xyzw)}
    (PyBullet's getLinkState gives exactly these). `prefix` names the frames apart per arm,
    e.g. 'left/'. Quaternions are normalized: tf2 rejects others."""
    out = []
    for link, (p, q) in poses.items():
        x, y, z, w = (float(c) for c in q)
        n = math.sqrt(x * x + y * y + z * z + w * w)
        if not n > 0.0 or not math.isfinite(n):
            raise ValueError(f"link {link}: quaternion {list(q)} cannot be normalized")
        out.append(
            TransformData(
                int(stamp_ns),
                parent,
                prefix + link,
                (float(p[0]), float(p[1]), float(p[2])),
                (x / n, y / n, z / n, w / n),
            )
        )
    return out


def _cdr_string(buf: bytearray, s: str) -> None:
    b = s.encode()
    buf += b"\0" * (-len(buf) % 4)
    buf += struct.pack("<I", len(b) + 1) + b + b"\0"


_TF_DOUBLES = struct.Struct("<7d")


def tf_message_cdr(transforms: Iterable[TransformData]) -> bytes:
    """tf2_msgs/msg/TFMessage in CDR (little endian, XCDR1, as rmw_fastrtps writes it);
    tf2_msgs is not installed here, so by hand. Alignment counts from after the
    4-byte encapsulation header."""
    ts = list(transforms)
    body = bytearray(struct.pack("<I", len(ts)))
    for t in ts:
        sec, nsec = divmod(int(t.stamp_ns), 1_000_000_000)
        body += b"\0" * (-len(body) % 4)
        body += struct.pack("<iI", sec, nsec)
        _cdr_string(body, t.parent)
        _cdr_string(body, t.child)
        body += b"\0" * (-len(body) % 8)
        body += _TF_DOUBLES.pack(*t.translation, *t.rotation)
    return b"\x00\x01\x00\x00" + bytes(body)


# ---------------------------------------------------------------------- nodes
class NodeRecording:
    """A node's recording, or nothing when its `record_dir` is empty: topics are
    registered by the node's fully qualified names (as `ros2 bag record` sees them)."""

    def __init__(self, node, directory: str):
        self.recorder = Recorder(directory, node.get_name()) if directory else None
        self._node = node

    def __bool__(self) -> bool:
        return self.recorder is not None

    def channel(self, topic: str, msg_type: Any, qos: QoSProfile | None = None) -> int:
        if self.recorder is None:
            return 0
        return self.recorder.channel(self._node.resolve_topic_name(topic), msg_type, qos)

    def record(self, channel_id: int, msg: Any, stamp_ns: int | None = None) -> None:
        if self.recorder is not None:
            self.recorder.record(channel_id, msg, stamp_ns)

    def record_raw(self, channel_id: int, cdr: bytes, stamp_ns: int) -> None:
        if self.recorder is not None:
            self.recorder.record_raw(channel_id, cdr, stamp_ns)

    def record_tf(self, channel_id: int, transforms: Sequence[TransformData], stamp_ns: int | None = None) -> None:
        if self.recorder is not None:
            self.recorder.record_tf(channel_id, transforms, stamp_ns)

    def robot_description(self, urdf: str, topic: str = ROBOT_DESCRIPTION, stamp_ns: int = 0) -> int:
        """The latched URDF string on `topic` (resolved like every channel: a relative
        name lands in the node's namespace)."""
        if self.recorder is None:
            return 0
        return self.recorder.robot_description(urdf, self._node.resolve_topic_name(topic), stamp_ns)

    def close(self) -> None:
        if self.recorder is not None:
            self.recorder.close()
