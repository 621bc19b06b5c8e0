"""Grouping contact states into steps (drivers are never in step), the time base
(only differences of stamps count), and the coordinator running every n-th step."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from conftest import scenario_path
from coord_arm_module.arm_module import ArmModuleCore
from coord_common.cell import initial_grasp_pose, initial_joint_positions
from coord_common.config import load_scenario
from coord_coordinator.coordinator import CoordinatorCore
from coord_coordinator.sync import StepSync

DT = 1_000_000


def test_states_within_the_tolerance_form_a_step():
    s = StepSync(tolerance_ns=DT // 2)
    s.add("left", 1000, "L0", needed=True)
    assert s.next_step(["left", "right"]) is None  # right has not reported
    s.add("right", 1000 + 200_000, "R0", needed=True)  # 0.2 ms of skew
    step = s.next_step(["left", "right"])
    assert step == {"left": (1000, "L0"), "right": (201_000, "R0")}
    assert s.next_step(["left", "right"]) is None


def test_a_state_left_behind_is_dropped_and_counted():
    s = StepSync(tolerance_ns=DT // 2)
    s.add("left", 0, "L0", needed=True)
    s.add("left", DT, "L1", needed=True)
    s.add("right", DT, "R1", needed=True)  # right's state of step 0 never came
    step = s.next_step(["left", "right"])
    assert step == {"left": (DT, "L1"), "right": (DT, "R1")}
    assert s.dropped == {"left": 1}


def test_old_states_are_refused_and_idle_sources_are_not_kept():
    s = StepSync(tolerance_ns=DT // 2)
    s.add("left", DT, "L1", needed=True)
    s.add("right", DT, "R1", needed=True)
    assert s.next_step(["left", "right"])
    with pytest.raises(ValueError, match="not newer"):
        s.add("left", DT, "again", needed=True)
    s.add("front", 5 * DT, "F5", needed=False)  # not in the group: nothing kept
    s.add("left", 6 * DT, "L6", needed=True)
    s.add("front", 6 * DT, "F6", needed=True)
    assert s.next_step(["left", "front"]) == {"left": (6 * DT, "L6"), "front": (6 * DT, "F6")}
    assert s.origin["front"] == 5 * DT


def _run(core, scn, stamps_of, steps):
    """Feed the transport's arms at rest; stamps_of(arm, k) gives each arm's stamp."""
    X = {a: initial_grasp_pose(scn, a) for a in scn.arm_names}
    outs = []
    for k in range(steps):
        out = None
        for a in scn.arm_names:
            out = core.on_contact(a, stamps_of(a, k), X[a], np.zeros(6)) or out
        outs.append(out)
    return outs


def test_the_motion_does_not_depend_on_where_stamps_start_or_on_skew(transport):
    """Trajectory time is the reference arm's stamp minus its first: an offset clock
    (a real driver's) and a skew between two drivers give the same commands."""
    ideal = _run(CoordinatorCore(transport), transport, lambda a, k: k * DT, 600)
    offset = 1_765_432_101_234_567_890 // 1000  # any epoch
    skewed = _run(
        CoordinatorCore(transport), transport, lambda a, k: offset + k * DT + (200_000 if a == "right" else 0), 600
    )
    assert all(o is not None for o in ideal + skewed)
    for a, b in zip(ideal, skewed):
        np.testing.assert_array_equal(a.f_s, b.f_s)
        np.testing.assert_array_equal(a.psi, b.psi)
    assert np.linalg.norm(ideal[-1].accel) > 0.1  # the lift has begun: time matters


def test_the_coordinator_computes_every_nth_step_and_the_arms_wait_for_that(transport):
    scn = load_scenario(scenario_path("two_arm_transport"), ["coordinator.period_steps=3"])
    outs = _run(CoordinatorCore(scn), scn, lambda a, k: k * DT, 10)
    assert [o is not None for o in outs] == [k % 3 == 0 for k in range(10)]
    arm = ArmModuleCore(scn, "left", lockstep=True, q_rest=initial_joint_positions(scn, "left"))
    wanted = [arm.wanted_stamp(k * DT) for k in range(8)]
    assert wanted == [0, 0, 0, 0, 3 * DT, 3 * DT, 3 * DT, 6 * DT]  # the newest computed one step before


def test_delay_compensation_evaluates_the_law_where_the_command_will_act(transport):
    """predict_delay_steps = 1 and sample_mid_step: the law at the state predicted for
    one step on plus half the held period (the last commanded acceleration acting
    meanwhile), and at that time. Both off, the law of the state itself."""
    scn = load_scenario(
        scenario_path("two_arm_transport"),
        ["coordinator.predict_delay_steps=1", "coordinator.sample_mid_step=true", "coordinator.period_steps=2"],
    )
    core = CoordinatorCore(scn)
    twist = np.array([0.05, -0.02, 0.1, 0.0, 0.0, 0.3])  # every grasp moving with the object
    X0 = scn.object.initial_pose.se3()
    k = 600  # stamps start anywhere: here, in the lift
    outs = []
    for step in (k - 2, k):  # two computed steps: the second knows the first's acceleration
        for a in scn.arm_names:
            Xg = X0 * scn.object.grasps[scn.arms[a].grasp].se3()
            r = Xg.translation - X0.translation
            tw = np.concatenate([twist[:3] + np.cross(twist[3:], r), twist[3:]])
            out = core.on_contact(a, step * DT, Xg, tw)
        outs.append(out)
    q, v = core._last_state
    dt = scn.dt
    h = dt + 0.5 * 2 * dt  # one step of delay, then half the 2-step period
    a_prev = outs[0].accel
    q_pred = pin.integrate(core.law.model.model, q, v * h + 0.5 * h * h * a_prev)
    v_pred = v + h * a_prev
    t = 2 * dt  # the run started with the first state, two steps before
    ref = core.law.compute(t + h, q_pred, v_pred)
    np.testing.assert_allclose(outs[1].psi, ref.psi, atol=1e-12)
    np.testing.assert_allclose(outs[1].f_s, ref.f_s, atol=1e-9)
    plain = core.law.compute(t, q, v)
    assert np.abs(outs[1].psi - plain.psi).max() > 1e-4  # it does change the command
