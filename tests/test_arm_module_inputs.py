"""The arm module rejects bad input and keeps lockstep timing deterministic
(ROS-free core; the node only converts messages)."""

from __future__ import annotations

import numpy as np
import pytest

from coord_arm_module.arm_module import HOLD_BEFORE_FIRST_COMMAND, STALE, ArmModuleCore, GroupNotice, InputError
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
    for bad in (float("nan"), -1.0):
        with pytest.raises(InputError, match="path_t .* is not a finite time >= 0"):
            core.on_command(0, np.zeros(6), np.zeros(6), bad)


def test_lockstep_uses_the_previous_steps_command_and_waits_for_it(core):
    q = np.full(core.n, 0.1)
    v = np.zeros(core.n)
    assert core.on_joint_state(0, q, v) is None  # waits for the output of state 0
    res = core.on_command(0, np.zeros(6), np.zeros(6))
    assert res is not None and res.mode == "cooperative"
    assert core.on_joint_state(DT, q, v) is not None  # command(0) is there: no wait
    assert core.on_joint_state(2 * DT, q, v) is None  # command(1) is not
    # A newer one stands in: one publisher's commands arrive in order, so command(1) will not
    # come (a coordinator restarted mid-run answers from the states it has seen on).
    res = core.on_command(2 * DT, np.ones(6), np.zeros(6))
    assert res is not None and core.pending is None
    assert core.on_command(DT, np.ones(6), np.zeros(6)) is None  # late: kept, answers nothing
    assert core.on_joint_state(3 * DT, q, v).mode == "cooperative"  # command(2), stored before
    # No command at all after the (optional) wall-clock backstop: a grasping arm holds its grasp.
    assert core.on_joint_state(4 * DT, q, v) is None
    res = core.on_timeout()
    assert res.mode == "grasp_hold" and "timed out" in res.reason
    # An arm that does not grasp holds its joints, with gravity compensation.
    core.on_grasp_state(False)
    assert core.on_joint_state(5 * DT, q, v) is None
    res = core.on_timeout()
    assert res.mode == "hold" and "timed out" in res.reason
    for k in range(6, 9):  # the switch of law is slew limited: it ramps to the joint hold's torque
        core.on_joint_state(k * DT, q, v)
        res = core.on_timeout()
    np.testing.assert_allclose(res.tau, core.model.N, atol=1e-9)  # at rest and at q_hold: N only


def test_realtime_holds_when_the_coordinator_is_stale(transport):
    core = ArmModuleCore(transport, "left", lockstep=False, stale_after_s=0.01)
    q, v = np.full(core.n, 0.1), np.zeros(core.n)
    assert core.on_joint_state(0, q, v) is None  # waits for its first command
    assert core.on_command(0, np.zeros(6), np.zeros(6)).mode == "cooperative"
    assert core.on_joint_state(5 * DT, q, v).mode == "cooperative"
    modes = [core.on_joint_state(k * DT, q, v).mode for k in range(6, 50)]
    assert modes[:5] == ["cooperative"] * 5 and modes[-1] == "grasp_hold"  # older than 10 ms: the grasp held


def test_realtime_first_state_waits_for_the_first_command(transport):
    """Realtime, before any command: a state is answered by the first command when it
    comes (a newer state takes the waiting one's place), not by a hold that carries no
    load; after stale_after_s of stamps without one, the joints are held."""
    core = ArmModuleCore(transport, "left", lockstep=False, stale_after_s=0.01)
    q, v = np.full(core.n, 0.1), np.zeros(core.n)
    assert core.on_joint_state(0, q, v) is None
    assert core.on_joint_state(DT, q, v) is None and core.pending[0] == DT
    f_s = np.array([1.0, -2.0, 3.0, 0.1, 0.2, -0.3])
    res = core.on_command(0, np.zeros(6), f_s)
    assert res.mode == "cooperative" and core.pending is None
    ref = ArmModuleCore(transport, "left", lockstep=False, stale_after_s=0.01)
    ref.on_command(0, np.zeros(6), f_s)  # the same command there before the state
    np.testing.assert_array_equal(res.tau, ref.on_joint_state(DT, q, v).tau)

    late = ArmModuleCore(transport, "left", lockstep=False, stale_after_s=0.01)
    for k in range(10):
        assert late.on_joint_state(k * DT, q, v) is None  # within 10 ms of the first state
    res = late.on_joint_state(11 * DT, q, v)
    assert res.mode == "hold" and res.reason == HOLD_BEFORE_FIRST_COMMAND and late.pending is None


def test_realtime_first_command_answers_a_waiting_state_by_the_realtime_rules(transport):
    """The waiting state is answered as a state would be: not with a command older than
    stale_after_s, and not at all (the joint hold, no F_s) once dropped as lost."""
    q, v = np.full(7, 0.1), np.zeros(7)
    stale = ArmModuleCore(transport, "left", lockstep=False, stale_after_s=0.005)
    for k in range(5, 10):
        assert stale.on_joint_state(k * DT, q, v) is None
    res = stale.on_command(2 * DT, np.zeros(6), np.ones(6))  # 7 ms older than the waiting state
    assert res.mode in ("hold", "grasp_hold") and res.reason == STALE and stale.pending is None

    dropped = ArmModuleCore(transport, "left", lockstep=False, stale_after_s=0.01)
    assert dropped.on_joint_state(0, q, v) is None
    dropped.on_group(GroupNotice(0, "lost", False, "lost: its stamps stopped"))
    res = dropped.on_joint_state(DT, q, v)  # dropped: no waiting for a share that is the others' now
    assert res.mode == "hold" and res.reason == HOLD_BEFORE_FIRST_COMMAND and dropped.pending is None


def test_one_future_stamp_never_becomes_the_reference(core):
    """A joint state stamped +1000 s is held, not taken: the real stream goes on."""
    q, v = np.full(core.n, 0.1), np.zeros(core.n)
    core.on_command(0, np.zeros(6), np.zeros(6))
    core.on_joint_state(0, q, v)
    with pytest.raises(InputError, match="max_ahead_steps"):
        core.on_joint_state(1000 * 10**9, q, v)
    for k in range(1, 4):
        assert core.on_joint_state(k * DT, q, v).mode == "cooperative"  # with the command of k - 1
        core.on_command(k * DT, np.zeros(6), np.zeros(6))
    assert core.stamps.rejected == 1 and core.stamps.jumps == 0
    # A driver that really skipped ahead: taken once the next ones continue from it.
    with pytest.raises(InputError):
        core.on_joint_state(100 * DT, q, v)
    with pytest.raises(InputError):
        core.on_joint_state(101 * DT, q, v)
    assert core.on_joint_state(102 * DT, q, v) is None and core.stamps.jumps == 1  # taken: waits for its command
    assert core.on_command(101 * DT, np.zeros(6), np.zeros(6)).mode == "cooperative"


def test_implausible_joint_states_are_rejected(core):
    q, v = np.full(core.n, 0.1), np.zeros(core.n)
    bad = q.copy()
    bad[1] = 1e3
    with pytest.raises(InputError, match="outside its limits"):
        core.on_joint_state(0, bad, v)
    fast = v.copy()
    fast[0] = 1e3
    with pytest.raises(InputError, match="faster than"):
        core.on_joint_state(0, q, fast)
    assert core.last_state_ns is None  # nothing of them was taken


def test_a_command_asking_for_an_absurd_torque_is_not_used(core):
    """psi of 1e12: rejected, the last plausible command used instead: no torque step."""
    q, v = np.full(core.n, 0.1), np.zeros(core.n)
    core.on_command(0, np.zeros(6), np.zeros(6))
    good = core.on_joint_state(0, q, v)
    core.on_joint_state(DT, q, v)
    core.on_command(DT, np.full(6, 1e12), np.zeros(6))
    res = core.on_joint_state(2 * DT, q, v)
    assert res.mode == "cooperative" and "torque_reject_factor" in res.rejected
    np.testing.assert_allclose(res.tau, good.tau, atol=1e-9)  # the same state, the last plausible command
    assert core.rejected_commands == 1


def test_non_finite_law_output_never_leaves_the_module(core):
    q, v = np.full(core.n, 0.1), np.zeros(core.n)
    core.on_joint_state(0, q, v)
    res = core.on_command(0, np.full(6, 1e308), np.full(6, 1e308))
    assert res.mode == "hold" and np.all(np.isfinite(res.tau))
