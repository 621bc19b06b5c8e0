"""The control path's two messages (one per hop, sensor_msgs/JointState with named
positions) round-trip exactly through DDS serialization, and a wrong layout or
frame is refused."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState, TimeReference

from coord_ros.ros_io import (
    COMMAND,
    CONTACT_STATE,
    command_fill,
    contact_state_fill,
    msg_to_command,
    msg_to_contact_state,
    msg_to_path_time,
    path_time_fill,
)


def wire(msg):
    return deserialize_message(serialize_message(msg), type(msg))


def test_contact_state_round_trips_exactly(rng):
    X = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3))
    twist = rng.normal(size=6)
    m = JointState()
    contact_state_fill(m, 1_234_567_890_123, X, twist)
    ns, X2, tw2 = msg_to_contact_state(wire(m))
    assert ns == 1_234_567_890_123
    np.testing.assert_array_equal(X2.translation, X.translation)
    np.testing.assert_allclose(X2.rotation, X.rotation, atol=1e-15)  # through the quaternion
    np.testing.assert_array_equal(tw2, twist)
    assert tuple(m.name) == CONTACT_STATE and m.header.frame_id == "world"


def test_command_round_trips_exactly(rng):
    psi, f_s = rng.normal(size=6), rng.normal(size=6) * 100
    m = JointState()
    command_fill(m, 42, psi, f_s, 3.25)
    ns, psi2, f2, path_t = msg_to_command(wire(m))
    assert ns == 42 and path_t == 3.25
    np.testing.assert_array_equal(psi2, psi)
    np.testing.assert_array_equal(f2, f_s)
    assert tuple(m.name) == COMMAND


@pytest.mark.parametrize("state", ["idle", "commanded", "held"])
def test_a_path_time_round_trips_and_an_unknown_state_is_refused(state):
    m = TimeReference()
    path_time_fill(m, state, 1_234_567_890_123, 4.567)
    got_state, ns, path_t = msg_to_path_time(wire(m))
    assert (got_state, ns) == (state, 1_234_567_890_123) and abs(path_t - 4.567) < 1e-9
    m.source = "running"
    with pytest.raises(ValueError, match="source 'running'"):
        msg_to_path_time(m)


@pytest.mark.parametrize(
    "spoil, match",
    [
        (lambda m: setattr(m, "position", list(m.position)[:-1]), "expected positions named"),
        (lambda m: setattr(m, "name", list(reversed(m.name))), "expected positions named"),
        (lambda m: setattr(m.header, "frame_id", "tool0"), "frame 'tool0'"),
        (lambda m: setattr(m, "name", []), "expected positions named"),
    ],
)
def test_a_wrong_layout_is_refused(spoil, match):
    c = JointState()
    command_fill(c, 1, np.zeros(6), np.zeros(6))
    s = JointState()
    contact_state_fill(s, 1, pin.SE3.Identity(), np.zeros(6))
    for m, parse in ((c, msg_to_command), (s, msg_to_contact_state)):
        spoil(m)
        with pytest.raises(ValueError, match=match):
            parse(m)


def test_a_contact_state_with_a_bad_quaternion_or_a_nan_is_refused():
    s = JointState()
    contact_state_fill(s, 1, pin.SE3.Identity(), np.zeros(6))
    p = list(s.position)
    s.position = p[:6] + [0.5] + p[7:]
    with pytest.raises(ValueError, match="norm"):
        msg_to_contact_state(s)
    s.position = p[:8] + [float("nan")] + p[9:]
    with pytest.raises(ValueError, match="non-finite"):
        msg_to_contact_state(s)
