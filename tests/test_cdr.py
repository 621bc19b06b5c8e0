"""The hand-written CDR codec of the control path's messages gives exactly rclpy's
bytes, and decodes rclpy's bytes exactly (property tests over random messages)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from coord_ros.cdr import (
    CdrError,
    Float64ArrayDecoder,
    Float64ArrayEncoder,
    JointStateDecoder,
    JointStateEncoder,
    decode_float64_array,
    decode_joint_state,
    encode_clock,
    encode_float64_array,
    encode_joint_state,
)

text = st.text(alphabet=st.characters(min_codepoint=1, max_codepoint=0x2FF), max_size=12)  # C strings: no NUL
names = st.lists(text, max_size=9)
floats = st.floats(allow_nan=False, width=64)
stamps = st.integers(min_value=0, max_value=2**31 * 1_000_000_000 - 1)


@settings(max_examples=300, deadline=None)
@given(
    stamp=stamps,
    frame=text,
    nm=names,
    pos=st.lists(floats, max_size=9),
    vel=st.lists(floats, max_size=9),
    eff=st.lists(floats, max_size=9),
)
def test_joint_state_both_ways(stamp, frame, nm, pos, vel, eff):
    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
    m.header.frame_id = frame
    m.name, m.position, m.velocity, m.effort = nm, pos, vel, eff
    ref = serialize_message(m)
    ours = encode_joint_state(stamp, frame, nm, pos, vel, eff)
    assert len(ours) % 4 == 0
    s, f, n, p, v, e = decode_joint_state(ref)
    assert (s, f, n) == (stamp, frame, nm)
    for a, b in ((p, pos), (v, vel), (e, eff)):
        np.testing.assert_array_equal(a, np.asarray(b, dtype=float))
    back = deserialize_message(ours, JointState)
    assert (back.header.stamp.sec, back.header.stamp.nanosec) == divmod(stamp, 1_000_000_000)
    assert back.header.frame_id == frame and list(back.name) == nm
    for a, b in ((back.position, pos), (back.velocity, vel), (back.effort, eff)):
        assert list(a) == list(b)


@settings(max_examples=200, deadline=None)
@given(data=st.lists(floats, max_size=12), labels=st.lists(text, max_size=3), offset=st.integers(0, 9))
def test_float64_array_both_ways(data, labels, offset):
    assert list(deserialize_message(encode_float64_array(data), Float64MultiArray).data) == list(data)
    m = Float64MultiArray(data=data)
    m.layout.dim = [MultiArrayDimension(label=s, size=i, stride=2 * i) for i, s in enumerate(labels)]
    m.layout.data_offset = offset
    np.testing.assert_array_equal(decode_float64_array(serialize_message(m)), np.asarray(data, dtype=float))


@pytest.mark.parametrize(
    "bad", [b"", b"\x00\x01\x00\x00", b"\x01\x00\x00\x00" + bytes(40), b"\x00\x01\x00\x00\xff\xff"]
)
def test_bad_bytes_raise_a_cdr_error(bad):
    with pytest.raises(CdrError):
        decode_joint_state(bad)
    with pytest.raises(CdrError):
        decode_float64_array(bad if bad else b"")


def test_a_truncated_message_is_refused():
    good = encode_joint_state(5, "world", ["a", "b"], [1.0, 2.0], [3.0, 4.0], [])
    for cut in (6, 20, len(good) - 3):
        with pytest.raises(CdrError):
            decode_joint_state(good[:cut])


@settings(max_examples=150, deadline=None)
@given(
    stamps_=st.lists(stamps, min_size=1, max_size=4),
    frame=text,
    nm=names,
    n=st.tuples(st.integers(0, 8), st.integers(0, 8), st.integers(0, 8)),
    seed=st.integers(0, 2**31),
)
def test_the_fixed_layout_encoder_and_the_caching_decoder_agree_with_rclpy(stamps_, frame, nm, n, seed):
    rng = np.random.default_rng(seed)
    enc = JointStateEncoder(frame, nm, *n)
    dec = JointStateDecoder()
    for stamp in stamps_:
        p, v, e = (rng.normal(size=k) for k in n)
        ours = enc.encode(stamp, p, v, e)
        back = deserialize_message(ours, JointState)
        assert list(back.position) == list(p) and list(back.velocity) == list(v) and list(back.effort) == list(e)
        assert list(back.name) == nm and back.header.frame_id == frame
        m = back
        for data in (ours, serialize_message(m)):  # our bytes, and rclpy's (other padding)
            s, f, nn, p2, v2, e2 = dec.decode(data)
            assert (s, f, nn) == (stamp, frame, nm)
            for a, b in ((p2, p), (v2, v), (e2, e)):
                np.testing.assert_array_equal(a, b)


def test_the_caching_decoder_notices_a_new_layout():
    dec = JointStateDecoder()
    a = encode_joint_state(1, "world", ["x"], [1.0, 2.0], [], [])
    b = encode_joint_state(2, "world", ["x"], [], [1.0, 2.0], [])  # same size, other arrays
    assert dec.decode(a)[3].tolist() == [1.0, 2.0]
    out = dec.decode(b)
    assert out[3].tolist() == [] and out[4].tolist() == [1.0, 2.0]
    c = encode_joint_state(3, "world", ["y"], [5.0, 6.0], [], [])
    assert dec.decode(c)[2] == ["y"]


@settings(max_examples=100, deadline=None)
@given(st.integers(min_value=0, max_value=9), st.integers(min_value=0, max_value=2**32 - 1))
def test_the_fixed_length_float64_codec_is_rclpys(n, seed):
    """The arm modules' effort commands and the bridge's reading of them: rclpy's bytes
    both ways, and anything else (another length, a layout) read field by field."""
    x = np.random.default_rng(seed).normal(size=n) * 100.0
    data = Float64ArrayEncoder(n).encode(x)
    assert data == encode_float64_array(x)
    assert np.array_equal(deserialize_message(data, Float64MultiArray).data, x)
    out = Float64ArrayDecoder(n).decode(serialize_message(Float64MultiArray(data=x.tolist())))
    assert out.dtype == np.float64 and out.flags.writeable and np.array_equal(out, x)
    assert np.array_equal(Float64ArrayDecoder(n + 1).decode(data), x)  # another length: the general path
    msg = Float64MultiArray(data=x.tolist())
    msg.layout.dim = [MultiArrayDimension(label="joints", size=n, stride=n)]
    assert np.array_equal(Float64ArrayDecoder(n).decode(serialize_message(msg)), x)
    assert Float64ArrayEncoder(n).encode(list(x) + [1.0]) == encode_float64_array(list(x) + [1.0])


@given(st.integers(min_value=0, max_value=2**31 * 1_000_000_000 - 1))
def test_the_clock_bytes_are_rclpys(ns):
    from rosgraph_msgs.msg import Clock

    msg = deserialize_message(encode_clock(ns), Clock)
    assert msg.clock.sec * 1_000_000_000 + msg.clock.nanosec == ns
    assert encode_clock(ns) == serialize_message(msg)


@settings(max_examples=100, deadline=None)
@given(stamps, text, text, st.integers(min_value=0, max_value=2**32 - 1))
def test_the_truth_encoders_give_rclpys_messages(ns, frame, child, seed):
    """The bridge's recorded truth (WrenchStamped, Odometry) as bytes: rclpy reads back
    every field, from as many bytes as its own (its padding bytes are not set: the bytes
    themselves differ there)."""
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry

    from coord_ros.cdr import ODOMETRY_COVARIANCE, odometry_encoder, wrench_stamped_encoder

    x = np.random.default_rng(seed).normal(size=13) * 10.0
    w = deserialize_message(wrench_stamped_encoder(frame).encode(ns, x[:6].tolist()), WrenchStamped)
    assert w.header.stamp.sec * 1_000_000_000 + w.header.stamp.nanosec == ns and w.header.frame_id == frame
    f, t = w.wrench.force, w.wrench.torque
    assert [f.x, f.y, f.z, t.x, t.y, t.z] == x[:6].tolist()
    assert len(wrench_stamped_encoder(frame).encode(ns, x[:6].tolist())) == len(serialize_message(w))
    values = [*x[:7], *ODOMETRY_COVARIANCE, *x[7:13], *ODOMETRY_COVARIANCE]
    o = deserialize_message(odometry_encoder(frame, child).encode(ns, values), Odometry)
    assert o.header.stamp.sec * 1_000_000_000 + o.header.stamp.nanosec == ns
    assert (o.header.frame_id, o.child_frame_id) == (frame, child)
    pp, q, v = o.pose.pose.position, o.pose.pose.orientation, o.twist.twist
    assert [pp.x, pp.y, pp.z, q.x, q.y, q.z, q.w] == x[:7].tolist()
    assert [v.linear.x, v.linear.y, v.linear.z, v.angular.x, v.angular.y, v.angular.z] == x[7:13].tolist()
    assert len(odometry_encoder(frame, child).encode(ns, values)) == len(serialize_message(o))
