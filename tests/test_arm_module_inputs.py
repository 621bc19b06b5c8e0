"""The arm module rejects bad input and keeps lockstep timing deterministic
(ROS-free core; the node only converts messages)."""

from __future__ import annotations

import numpy as np
import pytest

from coord_arm_module.arm_module import ArmModuleCore, InputError
from coord_common.cell import initial_joint_positions

DT = 1_000_000


@pytest.fixture
def core(transport):
    return ArmModuleCore(transport, "left", lockstep=True, q_rest=initial_joint_positions(transport, "left"))


def state(core):
    return list(core.joint_names), [0.1] * core.n, [0.0] * core.n


def test_joint_state_checks(core):
    names, q, v = state(core)
    with pytest.raises(InputError, match="7 names, 6 positions"):
        core.parse_joint_state(names, q[:6], v)
    with pytest.raises(InputError, match="unknown joint 'elbow'"):
        core.parse_joint_state(names[:-1] + ["elbow"], q, v)
    with pytest.raises(InputError, match="non-finite"):
        core.parse_joint_state(names, q[:-1] + [float("nan")], v)
    with pytest.raises(InputError, match="expected joints"):
        core.parse_joint_state(names[:-1] + [names[0]], q, v)
    # A reordered message is put back in the arm's order.
    qq = np.arange(core.n, dtype=float)
    q2, _ = core.parse_joint_state(names[::-1], qq[::-1].tolist(), v)
    np.testing.assert_array_equal(q2, qq)


def test_out_of_order_and_future_messages_are_rejected(core):
    q = np.full(core.n, 0.1)
    v = np.zeros(core.n)
    core.on_command(0, np.zeros(6), np.zeros(6))
    assert core.on_joint_state(0, q, v) is not None
    with pytest.raises(InputError, match="not newer"):
        core.on_joint_state(0, q, v)
    with pytest.raises(InputError, match="from the future"):
        core.on_command(5 * DT, np.zeros(6), np.zeros(6))
    with pytest.raises(InputError, match="6 finite"):
        core.on_command(0, np.full(6, np.inf), np.zeros(6))
    with pytest.raises(InputError, match="6 finite"):
        core.on_command(0, np.zeros(5), np.zeros(6))


def test_lockstep_uses_the_previous_steps_command_and_waits_for_it(core):
    q = np.full(core.n, 0.1)
    v = np.zeros(core.n)
    assert core.on_joint_state(0, q, v) is None  # waits for the output of state 0
    res = core.on_command(0, np.zeros(6), np.zeros(6))
    assert res is not None and res.mode == "cooperative"
    assert core.on_joint_state(DT, q, v) is not None  # command(0) is there: no wait
    assert core.on_joint_state(2 * DT, q, v) is None  # command(1) is not
    core.on_command(2 * DT, np.ones(6), np.zeros(6))  # a newer one does not stand in for it
    assert core.pending is not None
    res = core.on_command(DT, np.ones(6), np.zeros(6))
    assert res is not None and core.pending is None
    assert core.on_joint_state(3 * DT, q, v).mode == "cooperative"  # command(2), stored before
    # No command at all: hold with gravity compensation after the timeout.
    assert core.on_joint_state(4 * DT, q, v) is None
    res = core.on_timeout()
    assert res.mode == "hold" and "timed out" in res.reason
    np.testing.assert_allclose(res.tau, core.model.N, atol=1e-9)  # at rest and at q_hold: N only


def test_realtime_holds_when_the_coordinator_is_stale(transport):
    core = ArmModuleCore(transport, "left", lockstep=False, stale_after_s=0.01)
    q, v = np.full(core.n, 0.1), np.zeros(core.n)
    assert core.on_joint_state(0, q, v).mode == "hold"
    core.on_command(0, np.zeros(6), np.zeros(6))
    assert core.on_joint_state(5 * DT, q, v).mode == "cooperative"
    assert core.on_joint_state(50 * DT, q, v).mode == "hold"


def test_non_finite_law_output_never_leaves_the_module(core):
    q, v = np.full(core.n, 0.1), np.zeros(core.n)
    core.on_joint_state(0, q, v)
    res = core.on_command(0, np.full(6, 1e308), np.full(6, 1e308))
    assert res.mode == "hold" and np.all(np.isfinite(res.tau))
