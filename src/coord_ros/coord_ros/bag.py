"""One rosbag2 of a run, merged from the nodes' in-process recordings
(coord_ros.recording), and read back for evaluation.

The bag is a rosbag2 directory in the Jazzy format (metadata.yaml version 9, one
MCAP file, CDR, ros2msg schemas): `ros2 bag info`, `ros2 bag play`, Foxglove and
PlotJuggler read it. Log time is the header stamp (sim time, t_k = k dt), so log
time and stamps agree and messages of one step share one log time.

Written and read with rosbags (pure Python, no ROS install needed): it writes
rosbag2 v9 metadata and MCAP itself, and carries the Jazzy message definitions,
so types whose Python package is missing here (tf2_msgs) still get schemas.
"""

from __future__ import annotations

import importlib
import os
import shutil
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from coord_ros.recording import PART_SUFFIX, Part, read_part

_TYPESTORE = None


def typestore():
    """The Jazzy message definitions (rosbags' own copy of common_interfaces, tf2_msgs included)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


def _known(store, name: str) -> bool:
    """Whether `name` is in the store; else try the installed .msg file (ament share)."""
    if name in store.types:
        return True
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
        from rosbags.typesys import get_types_from_msg

        pkg, _, base = name.split("/")
        path = Path(get_package_share_directory(pkg)) / "msg" / f"{base}.msg"
        store.register(get_types_from_msg(path.read_text(), name))
    except (ImportError, ValueError, OSError, PackageNotFoundError):
        return False
    return name in store.types


def _qos(d: dict[str, Any]) -> Qos:
    def t(x: dict[str, int]) -> QosTime:
        return QosTime(int(x["sec"]), int(x["nsec"]))

    return Qos(
        QosHistory[d["history"].upper()],
        int(d["depth"]),
        QosReliability[d["reliability"].upper()],
        QosDurability[d["durability"].upper()],
        t(d["deadline"]),
        t(d["lifespan"]),
        QosLiveliness[d["liveliness"].upper()],
        t(d["liveliness_lease_duration"]),
        bool(d["avoid_ros_namespace_conventions"]),
    )


@dataclass
class PartReport:
    path: str
    messages: int
    complete: bool
    cut_bytes: int
    problem: str

    def describe(self) -> str:
        name = os.path.basename(self.path)
        if self.complete and not self.cut_bytes and not self.problem:
            return f"{name}: {self.messages} messages"
        why = self.problem or "not closed (the node stopped without Recorder.close())"
        cut = f", {self.cut_bytes} bytes cut" if self.cut_bytes else ""
        return f"{name}: {self.messages} messages kept, {why}{cut}"


@dataclass
class MergeResult:
    bag_dir: str
    mcap_file: str
    message_count: int
    topics: dict[str, int]  # topic -> messages
    parts: list[PartReport] = field(default_factory=list)

    @property
    def incomplete(self) -> list[PartReport]:
        return [p for p in self.parts if not p.complete or p.cut_bytes or p.problem]

    def summary(self) -> str:
        lines = [f"{self.bag_dir}: {self.message_count} messages on {len(self.topics)} topics"]
        lines += ["  " + p.describe() for p in self.parts]
        return "\n".join(lines)


def part_files(parts: str | os.PathLike | Iterable[str | os.PathLike]) -> list[str]:
    """A directory's part files (sorted), or the given files."""
    if isinstance(parts, (str, os.PathLike)):
        p = os.fspath(parts)
        if os.path.isdir(p):
            return sorted(os.path.join(p, f) for f in os.listdir(p) if f.endswith(PART_SUFFIX))
        return [p]
    return [os.fspath(p) for p in parts]


def merge_recordings(
    parts: str | os.PathLike | Iterable[str | os.PathLike],
    bag_dir: str | os.PathLike,
    overwrite: bool = False,
) -> MergeResult:
    """Merge part files (or a directory of them) into the rosbag2 `bag_dir`, sorted
    by log time (ties: part, then recording order). A cut or unclosed part
    contributes its readable prefix and is named in the result and in the bag's
    custom_data (`coord.parts`)."""
    files = part_files(parts)
    if not files:
        raise FileNotFoundError(f"no recordings ({PART_SUFFIX}) in {os.fspath(parts)}")
    bag_dir = os.fspath(bag_dir)
    if os.path.exists(bag_dir):
        if not overwrite:
            raise FileExistsError(f"{bag_dir} exists (pass overwrite=True to replace it)")
        shutil.rmtree(bag_dir)

    loaded: list[Part] = [read_part(f) for f in files]
    store = typestore()
    # One connection per (topic, type); QoS profiles as offered by every recorder of it.
    conns: dict[tuple[str, str], list[dict]] = {}
    for part in loaded:
        for ch in part.channels.values():
            offered = conns.setdefault((ch.topic, ch.type), [])
            if ch.qos not in offered:
                offered.append(ch.qos)
    unknown = sorted({t for _, t in conns if not _known(store, t)})
    if unknown:
        raise ValueError(f"no message definition for {', '.join(unknown)}")

    order: list[tuple[int, int, int, tuple[str, str], bytes]] = []
    for pi, part in enumerate(loaded):
        keys = {cid: (ch.topic, ch.type) for cid, ch in part.channels.items()}
        order.extend((stamp, pi, i, keys[cid], data) for i, (stamp, cid, data) in enumerate(part.messages))
    order.sort(key=lambda m: (m[0], m[1], m[2]))

    reports = [PartReport(p.path, len(p.messages), p.complete, p.cut_bytes, p.problem) for p in loaded]
    counts: dict[str, int] = {}
    writer = Writer(bag_dir, version=Writer.VERSION_LATEST, storage_plugin=StoragePlugin.MCAP)
    writer.set_custom_data("coord.parts", "; ".join(r.describe() for r in reports))
    writer.open()
    try:
        handles = {
            key: writer.add_connection(key[0], key[1], typestore=store, offered_qos_profiles=[_qos(q) for q in qos])
            for key, qos in sorted(conns.items())
        }
        for stamp, _, _, key, data in order:
            writer.write(handles[key], stamp, data)
            counts[key[0]] = counts.get(key[0], 0) + 1
    except BaseException:
        writer.abort()
        raise
    writer.close()
    mcap = next(f for f in os.listdir(bag_dir) if f.endswith(".mcap"))
    return MergeResult(bag_dir, os.path.join(bag_dir, mcap), len(order), counts, reports)


# ---------------------------------------------------------------------- reading
class TopicInfo(NamedTuple):
    type: str
    count: int
    qos: list[dict[str, Any]]


class BagMessage(NamedTuple):
    topic: str
    type: str
    log_time_ns: int
    msg: Any


def _rclpy_class(name: str):
    """The rclpy message class of 'pkg/msg/Name', or None when its package is not installed."""
    pkg, _, base = name.split("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.msg"), base)
    except (ImportError, AttributeError):
        return None


def bag_topics(bag_dir: str | os.PathLike) -> dict[str, TopicInfo]:
    """Topic -> (type, message count, offered QoS) from the bag."""
    from rosbags.rosbag2.metadata import dump_qos_v9

    with Reader(bag_dir) as reader:
        return {
            c.topic: TopicInfo(c.msgtype, c.msgcount, dump_qos_v9(list(c.ext.offered_qos_profiles)))
            for c in reader.connections
        }


def read_bag(
    bag_dir: str | os.PathLike, topics: Iterable[str] | None = None, decode: str = "rclpy"
) -> Iterator[BagMessage]:
    """Messages in log-time order (within one log time the order is not specified).

    decode: "rclpy" gives rclpy message objects (the types the nodes use), falling
    back to rosbags' dataclasses for types not installed here (tf2_msgs);
    "rosbags" gives rosbags' dataclasses throughout; "raw" the CDR bytes."""
    from rclpy.serialization import deserialize_message

    if decode not in ("rclpy", "rosbags", "raw"):
        raise ValueError(f"decode={decode!r}: rclpy, rosbags or raw")
    wanted = None if topics is None else set(topics)
    store = typestore()
    with Reader(bag_dir) as reader:
        conns = [c for c in reader.connections if wanted is None or c.topic in wanted]
        classes = {c.id: (_rclpy_class(c.msgtype) if decode == "rclpy" else None) for c in conns}
        for conn, stamp, data in reader.messages(connections=conns):
            if decode == "raw":
                msg: Any = bytes(data)
            elif classes[conn.id] is not None:
                msg = deserialize_message(bytes(data), classes[conn.id])
            else:
                msg = store.deserialize_cdr(data, conn.msgtype)
            yield BagMessage(conn.topic, conn.msgtype, stamp, msg)
