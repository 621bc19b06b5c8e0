"""In-process recording and the run's rosbag2: record real rclpy messages, merge
the parts, read the bag back with rosbags; a part cut mid-record still merges;
the metadata has what `ros2 bag info` reads; /tf from link poses."""

from __future__ import annotations

import json
import math
import os
import time

import pytest
import yaml
from geometry_msgs.msg import TransformStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.rosbag2 import Reader
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from conftest import REPO
from coord_ros.bag import bag_topics, merge_recordings, read_bag, typestore
from coord_ros.recording import (
    MAGIC,
    TF_MESSAGE,
    TF_QOS,
    Recorder,
    TransformData,
    link_transforms,
    qos_to_dict,
    read_part,
    tf_message_cdr,
)
from coord_ros.ros_io import CONTROL_QOS, STATE_QOS, set_stamp

DT_NS = 1_000_000
STEPS = 50
JOINTS = [f"lbr_iiwa_joint_{i}" for i in range(1, 8)]


def joint_state(k: int) -> JointState:
    m = JointState()
    set_stamp(m.header.stamp, k * DT_NS)
    m.name = JOINTS
    m.position = [0.01 * k + i for i in range(7)]
    m.velocity = [0.1 * i for i in range(7)]
    m.effort = [-1.5 * i for i in range(7)]
    return m


def wrench(k: int) -> WrenchStamped:
    m = WrenchStamped()
    set_stamp(m.header.stamp, k * DT_NS)
    m.header.frame_id = "left_grasp"
    m.wrench.force.x, m.wrench.torque.z = 1.0 + k, -0.5 * k
    return m


def odom(k: int) -> Odometry:
    m = Odometry()
    set_stamp(m.header.stamp, k * DT_NS)
    m.header.frame_id, m.child_frame_id = "world", "object"
    m.pose.pose.position.z = 0.5 + 1e-4 * k
    m.pose.pose.orientation.w = 1.0
    return m


def poses(k: int) -> dict:
    return {
        "link_1": ((0.0, 0.0, 0.1575), (0.0, 0.0, 0.0, 1.0)),
        "link_2": ((0.0, 0.0, 0.36 + 1e-3 * k), (0.0, 0.0, math.sin(0.01 * k), math.cos(0.01 * k))),
    }


def record_a_run(d, kill_after: int | None = None) -> None:
    """Two nodes' recordings: a bridge (states, truth, clock, /tf, robot_description)
    and a coordinator (a header-less array, given its stamp)."""
    bridge = Recorder(d, "/sim_bridge", flush_every=16)
    coord = Recorder(d, "/coordinator", flush_every=16)
    js = bridge.channel("/left/joint_states", JointState, CONTROL_QOS)
    gw = bridge.channel("/left/grasp_wrench_truth", WrenchStamped, None)
    ot = bridge.channel("/object/odom_truth", Odometry, CONTROL_QOS)
    clk = bridge.channel("/clock", Clock, CONTROL_QOS)
    tf = bridge.channel("/tf", TF_MESSAGE, TF_QOS)
    bridge.robot_description("<robot name='cell'/>")
    fi = coord.channel("/coordinator/internal_force", Float64MultiArray, CONTROL_QOS)
    for k in range(STEPS):
        if kill_after is not None and k == kill_after:
            return  # neither closed nor flushed: what a SIGKILL leaves
        bridge.record(js, joint_state(k))
        bridge.record(gw, wrench(k))
        bridge.record(ot, odom(k))
        c = Clock()
        set_stamp(c.clock, k * DT_NS)
        bridge.record(clk, c, k * DT_NS)
        if k % 10 == 0:
            bridge.record_tf(tf, link_transforms(k * DT_NS, poses(k), prefix="left/"))
        coord.record(fi, Float64MultiArray(data=[float(k)] * 12), k * DT_NS)
    bridge.close()
    coord.close()


EXPECTED = {
    "/left/joint_states": STEPS,
    "/left/grasp_wrench_truth": STEPS,
    "/object/odom_truth": STEPS,
    "/clock": STEPS,
    "/tf": STEPS // 10,
    "/robot_description": 1,
    "/coordinator/internal_force": STEPS,
}


@pytest.fixture
def bag(tmp_path):
    record_a_run(tmp_path / "rec")
    result = merge_recordings(tmp_path / "rec", tmp_path / "bag")
    return tmp_path / "bag", result


def test_merged_bag_has_every_topic_and_count(bag):
    bag_dir, result = bag
    assert result.topics == EXPECTED and result.message_count == sum(EXPECTED.values())
    assert not result.incomplete
    with Reader(bag_dir) as reader:  # rosbags itself, not our wrapper
        counts = {c.topic: c.msgcount for c in reader.connections}
        types = {c.topic: c.msgtype for c in reader.connections}
        assert reader.message_count == sum(EXPECTED.values())
    assert counts == EXPECTED
    assert types["/tf"] == "tf2_msgs/msg/TFMessage" and types["/robot_description"] == "std_msgs/msg/String"
    info = bag_topics(bag_dir)
    assert {t: i.count for t, i in info.items()} == EXPECTED
    assert info["/robot_description"].qos[0]["durability"] == "transient_local"
    assert info["/left/joint_states"].qos[0]["depth"] == CONTROL_QOS.depth


def test_log_times_are_header_stamps_in_order(bag):
    bag_dir, _ = bag
    last = -1
    seen = 0
    for m in read_bag(bag_dir):
        assert m.log_time_ns >= last
        last = m.log_time_ns
        header = getattr(m.msg, "header", None)
        if header is not None:
            assert header.stamp.sec * 1_000_000_000 + header.stamp.nanosec == m.log_time_ns, m.topic
        if m.topic == "/tf":
            for t in m.msg.transforms:
                assert t.header.stamp.sec * 1_000_000_000 + t.header.stamp.nanosec == m.log_time_ns
        if m.topic == "/clock":
            assert m.msg.clock.sec * 1_000_000_000 + m.msg.clock.nanosec == m.log_time_ns
        seen += 1
    assert seen == sum(EXPECTED.values())


def test_decoded_messages_equal_the_recorded_ones(bag):
    bag_dir, _ = bag
    got = {(m.topic, m.log_time_ns): m for m in read_bag(bag_dir)}
    assert got[("/left/joint_states", 7 * DT_NS)].msg == joint_state(7)  # rclpy __eq__: field by field
    assert got[("/left/grasp_wrench_truth", 3 * DT_NS)].msg == wrench(3)
    assert got[("/object/odom_truth", 49 * DT_NS)].msg == odom(49)
    assert list(got[("/coordinator/internal_force", 5 * DT_NS)].msg.data) == [5.0] * 12
    assert got[("/robot_description", 0)].msg.data == "<robot name='cell'/>"
    tf = got[("/tf", 20 * DT_NS)]
    assert tf.type == TF_MESSAGE  # no tf2_msgs here: rosbags' dataclass
    assert [t.child_frame_id for t in tf.msg.transforms] == ["left/link_1", "left/link_2"]
    t2 = tf.msg.transforms[1]
    assert t2.header.frame_id == "world"
    assert t2.transform.translation.z == pytest.approx(0.38)
    assert t2.transform.rotation.z == pytest.approx(math.sin(0.2))
    # Only some topics, and the rosbags decoding too.
    only = list(read_bag(bag_dir, topics=["/clock"], decode="rosbags"))
    assert len(only) == STEPS and only[3].msg.clock.nanosec == 3 * DT_NS


def test_metadata_has_what_ros2_bag_info_reads(bag):
    bag_dir, result = bag
    meta = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["relative_file_paths"] == [os.path.basename(result.mcap_file)]
    assert (bag_dir / meta["relative_file_paths"][0]).read_bytes()[:8] == b"\x89MCAP0\r\n"
    assert meta["message_count"] == sum(EXPECTED.values())
    assert meta["starting_time"]["nanoseconds_since_epoch"] == 0
    assert meta["duration"]["nanoseconds"] == (STEPS - 1) * DT_NS
    assert meta["compression_format"] == "" and meta["compression_mode"] == ""
    assert meta["files"][0]["message_count"] == meta["message_count"]
    hashes = {}
    for entry in meta["topics_with_message_count"]:
        tm = entry["topic_metadata"]
        assert set(tm) >= {"name", "type", "serialization_format", "offered_qos_profiles", "type_description_hash"}
        assert tm["serialization_format"] == "cdr"
        assert entry["message_count"] == EXPECTED[tm["name"]]
        (qos,) = tm["offered_qos_profiles"]  # v9: a list of mappings, not a YAML string
        assert set(qos) == set(qos_to_dict(CONTROL_QOS))
        hashes[tm["type"]] = tm["type_description_hash"]
    # The schema hashes are the installed Jazzy interfaces' own (tf2_msgs: rosbags' copy).
    share = os.path.join(os.environ.get("VIRTUAL_ENV", os.path.join(REPO, ".venv")), "share")
    for ty in ("sensor_msgs/msg/JointState", "nav_msgs/msg/Odometry", "std_msgs/msg/String"):
        with open(os.path.join(share, f"{ty}.json")) as f:
            assert hashes[ty] == json.load(f)["type_hashes"][0]["hash_string"], ty
    assert hashes[TF_MESSAGE].startswith("RIHS01_")
    assert "sim_bridge.coordrec" in meta["custom_data"]["coord.parts"]


def test_a_part_cut_mid_record_still_merges(tmp_path):
    rec = tmp_path / "rec"
    record_a_run(rec)
    part = rec / "sim_bridge.coordrec"
    whole = part.read_bytes()
    full = read_part(part)
    part.write_bytes(whole[: len(whole) // 2 + 3])  # cut inside some record
    cut = read_part(part)
    assert not cut.complete and 0 < cut.cut_bytes and cut.problem.startswith("cut inside")
    assert 0 < len(cut.messages) < len(full.messages)
    assert cut.messages == full.messages[: len(cut.messages)]  # a prefix, intact
    result = merge_recordings(rec, tmp_path / "bag")
    assert [os.path.basename(p.path) for p in result.incomplete] == ["sim_bridge.coordrec"]
    assert "bytes cut" in result.summary()
    assert result.topics["/coordinator/internal_force"] == STEPS  # the other part whole
    assert result.message_count == len(cut.messages) + STEPS
    assert sum(1 for _ in read_bag(tmp_path / "bag")) == result.message_count


def test_a_killed_node_leaves_its_flushed_prefix(tmp_path):
    """No close(), no final flush: what was flushed (every 16 records here) merges."""
    rec = tmp_path / "rec"
    record_a_run(rec, kill_after=30)
    part = read_part(rec / "sim_bridge.coordrec")
    assert not part.complete and part.cut_bytes == 0
    assert len(part.messages) >= 30 * 4 - 16
    result = merge_recordings(rec, tmp_path / "bag")
    assert "not closed" in result.summary()
    assert result.topics["/left/joint_states"] >= 30 - 4


def test_a_node_restarted_in_the_run_adds_a_part_of_its_own(tmp_path):
    """A coordinator brought back mid-run records beside the first one's part (not over it)."""
    rec = tmp_path / "rec"
    for k in range(2):
        with Recorder(rec, "/coordinator") as r:
            ch = r.channel("/coordinator/internal_force", Float64MultiArray, CONTROL_QOS)
            r.record(ch, Float64MultiArray(data=[float(k)]), k * DT_NS)
    assert sorted(p.name for p in rec.iterdir()) == ["coordinator.2.coordrec", "coordinator.coordrec"]
    result = merge_recordings(rec, tmp_path / "bag")
    assert result.topics["/coordinator/internal_force"] == 2


def test_bad_parts_and_existing_bags_are_refused_clearly(tmp_path):
    rec = tmp_path / "rec"
    rec.mkdir()
    with pytest.raises(FileNotFoundError, match="no recordings"):
        merge_recordings(rec, tmp_path / "bag")
    (rec / "junk.coordrec").write_bytes(b"not a recording")
    (rec / "empty.coordrec").write_bytes(b"")
    assert read_part(rec / "junk.coordrec").problem.startswith("not a coord recording")
    assert read_part(rec / "empty.coordrec").problem == "empty file"
    with Recorder(rec, "ok") as r:
        r.record(r.channel("/clock", Clock), Clock(), 0)
    result = merge_recordings(rec, tmp_path / "bag")
    assert result.message_count == 1 and len(result.incomplete) == 2
    with pytest.raises(FileExistsError):
        merge_recordings(rec, tmp_path / "bag")
    assert merge_recordings(rec, tmp_path / "bag", overwrite=True).message_count == 1
    with pytest.raises(ValueError, match="package/msg/Name"):
        Recorder(rec, "bad").channel("/x", "tf2_msgs/TFMessage")


def test_tf_cdr_is_what_rosbags_serializes(tmp_path):
    """The hand-written TFMessage CDR is byte for byte what rosbags writes, and
    rclpy (rmw_fastrtps) reads rosbags' geometry_msgs as written."""
    ts = typestore()
    T = ts.types
    transforms = link_transforms(1_500_000_001, poses(17), prefix="right/") + [
        TransformData(1_500_000_001, "world", "object", (0.1, -0.2, 0.3), (0.0, 0.0, 0.6, 0.8))
    ]
    msg = T[TF_MESSAGE](
        [
            T["geometry_msgs/msg/TransformStamped"](
                T["std_msgs/msg/Header"](T["builtin_interfaces/msg/Time"](1, 500_000_001), t.parent),
                t.child,
                T["geometry_msgs/msg/Transform"](
                    T["geometry_msgs/msg/Vector3"](*t.translation), T["geometry_msgs/msg/Quaternion"](*t.rotation)
                ),
            )
            for t in transforms
        ]
    )
    assert tf_message_cdr(transforms) == bytes(ts.serialize_cdr(msg, TF_MESSAGE))
    one = TransformStamped()
    one.header.stamp.sec, one.header.stamp.nanosec, one.header.frame_id = 1, 500_000_001, "world"
    one.child_frame_id = "object"
    one.transform.translation.x, one.transform.rotation.w = 0.1, 1.0
    theirs = ts.serialize_cdr(
        T["geometry_msgs/msg/TransformStamped"](
            T["std_msgs/msg/Header"](T["builtin_interfaces/msg/Time"](1, 500_000_001), "world"),
            "object",
            T["geometry_msgs/msg/Transform"](
                T["geometry_msgs/msg/Vector3"](0.1, 0.0, 0.0), T["geometry_msgs/msg/Quaternion"](0.0, 0.0, 0.0, 1.0)
            ),
        ),
        "geometry_msgs/msg/TransformStamped",
    )
    # Field by field: rmw_fastrtps leaves its alignment padding uninitialized, so bytes differ there.
    assert deserialize_message(bytes(theirs), TransformStamped) == one
    assert len(serialize_message(one)) == len(theirs)


def test_link_transforms_from_poses():
    ts = link_transforms(42, {"link_1": ((1, 2, 3), (0, 0, 0, 2)), "tool": ((0, 0, 1), (0, 1, 0, 0))}, prefix="left/")
    assert [(t.parent, t.child) for t in ts] == [("world", "left/link_1"), ("world", "left/tool")]
    assert ts[0].stamp_ns == 42 and ts[0].translation == (1.0, 2.0, 3.0)
    assert ts[0].rotation == (0.0, 0.0, 0.0, 1.0)  # normalized
    assert ts[1].rotation == (0.0, 1.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="link_1"):
        link_transforms(0, {"link_1": ((0, 0, 0), (0, 0, 0, 0))})
    assert tf_message_cdr([]) == b"\x00\x01\x00\x00" + bytes(4)


def test_record_is_cheap(tmp_path):
    """record() of a small message: one serialization and an append (README: measured)."""
    rec = Recorder(tmp_path, "bench")
    js, wr = rec.channel("/js", JointState, CONTROL_QOS), rec.channel("/w", WrenchStamped, STATE_QOS)
    m1, m2 = joint_state(1), wrench(1)
    n = 5000
    best = math.inf
    for _ in range(3):  # best of three: the 2 cores are shared
        t0 = time.perf_counter()
        for _ in range(n):
            rec.record(js, m1)
            rec.record(wr, m2)
        best = min(best, (time.perf_counter() - t0) / (2 * n))
    rec.close()
    assert read_part(rec.path).complete
    assert best < 30e-6, f"{best * 1e6:.1f} us per record()"  # loose: a loaded CI machine
    assert (tmp_path / "bench.coordrec").read_bytes().startswith(MAGIC)
