"""Mode switching (45)-(46) in the ROS-free cores: the arm module's modes and
refusals, and the coordinator's group membership and ramps (docs/modes.md)."""

from __future__ import annotations

import copy
import os

import numpy as np
import pinocchio as pin
import pytest
import yaml

from conftest import scenario_path
from coord_arm_module.arm_module import ArmModuleCore, GroupNotice, InputError
from coord_common.arm_model import ArmModel
from coord_common.cell import initial_joint_positions, initial_tool_pose
from coord_common.config import ConfigError, load_scenario, parse_scenario
from coord_common.distribution import capacity_alpha
from coord_coordinator.coordinator import CoordinatorCore

DT = 1_000_000


@pytest.fixture
def handover():
    return load_scenario(scenario_path("handover"))


def arm_core(scn, arm="left"):
    core = ArmModuleCore(scn, arm, lockstep=True, q_rest=initial_joint_positions(scn, arm))
    q = initial_joint_positions(scn, arm)
    return core, q, np.zeros(core.n)


def test_schedule_and_modes_are_validated(handover):
    assert [e.action for e in handover.schedule][:3] == ["target", "target", "cooperative"]
    path = scenario_path("handover")
    with open(path) as f:
        raw = yaml.safe_load(f)

    def edit(fn):
        r = copy.deepcopy(raw)
        fn(r)
        return r

    bad = [
        ("schedule[0].arm", lambda r: r["schedule"][0].update(arm="nobody")),
        ("schedule[0]", lambda r: r["schedule"][0].update(grasp=True)),  # two actions
        ("schedule[0].target.grasp", lambda r: r["schedule"][0]["target"].update(grasp="top_face")),
        ("schedule[0].time", lambda r: r["schedule"][0].update(time=99.0)),  # after the end
        ("arms.left.start_mode", lambda r: r["arms"]["left"].update(start_mode="cooperative")),  # not grasping
        ("modes.leave_utilization_max", lambda r: r["modes"].update(leave_utilization_max=1.5)),
        ("environment.table.size", lambda r: r["environment"]["table"].update(size=[1, 1])),
    ]
    for key, fn in bad:
        with pytest.raises(ConfigError) as exc:
            parse_scenario(edit(fn), os.path.dirname(path), path)
        assert exc.value.key == key, (key, str(exc.value))


def test_independent_mode_tracks_its_target_and_refuses_bad_ones(handover):
    core, q, v = arm_core(handover)
    assert core.control_mode == "independent"
    res = core.on_joint_state(0, q, v)  # no coordinator needed: (46) at once
    assert res is not None and res.mode == "independent"
    # At rest on its start pose the law is gravity compensation.
    np.testing.assert_allclose(res.tau, core.model.N, atol=1e-6)
    X = initial_tool_pose(handover, "left")
    T = core.set_target(pin.SE3(X.rotation, X.translation + np.array([0.0, 0.0, 0.1])))
    assert T == pytest.approx(0.5)  # 0.1 m at 0.2 m/s
    with pytest.raises(InputError, match="non-finite"):
        core.set_target(pin.SE3(X.rotation, np.array([np.nan, 0.0, 0.0])))
    with pytest.raises(InputError, match="out of reach"):
        core.set_target(pin.SE3(X.rotation, np.array([3.0, 0.0, 0.5])))
    core.on_grasp_state(True)
    with pytest.raises(InputError, match="gripper holds the object"):
        core.set_target(X)


def test_the_arm_module_follows_the_coordinators_group(handover):
    """Membership is the coordinator's (it answers set_cooperative); the arm module
    follows the group notices, and ignores one its own state contradicts."""
    core, q, v = arm_core(handover)
    core.on_joint_state(0, q, v)
    core.on_group(GroupNotice(0, "joining", False, ""))
    assert core.control_mode == "independent" and core.ignored_notices == 1  # not grasping
    core.on_grasp_state(True)
    core.on_group(GroupNotice(DT, "joining", False, ""))
    assert core.control_mode == "joining"
    # The coordinator's first command takes it in.
    core.on_command(0, np.zeros(6), np.zeros(6))
    assert core.control_mode == "cooperative"
    with pytest.raises(InputError, match="coordinator drives it"):
        core.set_target(initial_tool_pose(handover, "left"))
    core.on_group(GroupNotice(2 * DT, "leaving", False, ""))
    assert core.control_mode == "leaving"


def test_a_leaving_arm_waits_in_lockstep_until_the_coordinator_drops_it(handover):
    core, q, v = arm_core(handover)
    core.on_grasp_state(True)
    core.on_group(GroupNotice(0, "joining", False, ""))
    core.on_joint_state(0, q, v)  # joining: (46), no wait
    core.on_command(0, np.zeros(6), np.zeros(6))
    assert core.on_joint_state(DT, q, v).mode == "cooperative"  # uses the command of t0
    core.on_group(GroupNotice(DT, "leaving", False, ""))
    assert core.on_joint_state(2 * DT, q, v) is None  # leaving: still (44), waits for t1
    res = core.on_group(GroupNotice(DT, "out", False, ""))  # dropped from t1 on
    assert res is not None and res.mode == "independent"
    assert core.control_mode == "independent"
    # Independent from here, holding the tool where it was.
    assert core.on_joint_state(3 * DT, q, v).mode == "independent"
    assert [(a, b) for _, a, b in core.mode_changes] == [
        ("independent", "joining"),
        ("joining", "cooperative"),
        ("cooperative", "leaving"),
        ("leaving", "independent"),
    ]


def _coordinator_with_capacities(scn):
    core = CoordinatorCore(scn)
    for a in scn.arm_names:
        m = ArmModel(scn.arms[a], scn.gravity)
        m.update(initial_joint_positions(scn, a), np.zeros(m.n))
        core.on_capacity(a, capacity_alpha(m.J, m.N, m.torque_limits))
    return core


def _contacts(scn, core, ns, arms):
    out = None
    X0 = scn.object.initial_pose.se3()
    for a in arms:
        X = X0 * scn.object.grasps[scn.arms[a].grasp].se3()
        out = core.on_contact(a, ns, X, np.zeros(6)) or out
    return out


def test_coordinator_group_membership_and_ramps():
    # Heavier than the scenario's box: here the capacities are those of the start poses.
    # Stamps here leap whole ramps ahead: the stamp guard is widened for that.
    scn = load_scenario(scenario_path("handover"), ["object.mass=15.0", "input_checks.max_ahead_steps=1000000"])
    core = _coordinator_with_capacities(scn)
    arms = scn.arm_names
    assert core.members == []
    with pytest.raises(ValueError, match="unknown mode"):
        core.on_mode("left", "flying")
    with pytest.raises(ValueError, match="unknown arm"):
        core.on_mode("nobody", "joining")
    with pytest.raises(ValueError, match="unknown arm"):
        core.request_cooperative("nobody", True)
    assert _contacts(scn, core, 0, arms) is None  # no group: nothing computed
    ok, msg = core.request_cooperative("left", True)
    assert not ok and "not grasping" in msg
    for a in ("left", "right"):
        core.on_grasp_state(a, True)
        ok, msg = core.request_cooperative(a, True)
        assert ok and "joining" in msg
    out = _contacts(scn, core, DT, arms)
    assert core.members == ["left", "right"] and out is not None
    # A group formed from no arm takes the load up from the table: ~0 at first.
    assert np.linalg.norm(out.f_s) < 1e-6
    T = int(round(scn.modes.transition_s * 1e9))
    out = _contacts(scn, core, DT + T, arms)
    G = core.law.model.grasp_map()
    f = core.law.model.nonlinear_effects()
    np.testing.assert_allclose(G @ out.f_s, f, atol=1e-9)  # the whole load now
    # A third arm joins with ~zero share, the others keep carrying all of it.
    core.on_grasp_state("front", True)
    assert core.request_cooperative("front", True)[0]
    out = _contacts(scn, core, 2 * DT + T, arms)
    ok, msg = core.request_cooperative("front", False)
    assert not ok and "joining is in progress" in msg and core.group.status["front"] == "joining"
    assert core.members == arms and core.group.status["front"] == "joining"
    assert np.linalg.norm(out.f_s[12:18]) < 1e-3
    np.testing.assert_allclose(core.law.model.grasp_map() @ out.f_s, f, atol=1e-9)
    out = _contacts(scn, core, 2 * DT + 2 * T, arms)
    assert core.group.status["front"] == "cooperative" and abs(out.f_s[14]) > 10.0
    # Leaving: refused when the rest could not hold the load, ramped out otherwise.
    ok, msg = core.request_cooperative("left", False)
    assert ok, msg
    # What is accepted happens (at the next stamp); what is refused changes nothing.
    ok, msg = core.request_cooperative("right", False)  # front alone could not carry it
    assert not ok and "front would need" in msg and "of its torque capacity" in msg
    _contacts(scn, core, 3 * DT + 2 * T, arms)
    assert core.group.status["left"] == "leaving" and core.group.status["right"] == "cooperative"
    assert core.request_cooperative("left", True) == (False, "left: refused: leaving the group is in progress")
    out = _contacts(scn, core, 3 * DT + 3 * T, arms)
    assert core.members == ["right", "front"] and core.group.status["left"] == "out"
    np.testing.assert_allclose(core.law.model.grasp_map() @ out.f_s, f, atol=1e-9)
    # Losing the grasp drops an arm at once.
    core.on_grasp_state("front", False)
    _contacts(scn, core, 4 * DT + 3 * T, arms)
    assert core.members == ["right"]
    changes = [(a, b, c) for _, a, b, c in core.group.changes]
    assert changes == [
        ("left", "out", "cooperative"),
        ("right", "out", "cooperative"),
        ("front", "out", "joining"),
        ("front", "joining", "cooperative"),
        ("left", "cooperative", "leaving"),
        ("left", "leaving", "out"),
        ("front", "cooperative", "out"),
    ]


def test_all_cooperative_scenarios_are_unchanged_by_modes(transport):
    """A group that starts whole stays whole: every step is the plain law (40)-(43),
    with no ramp, no load take-up and no membership change."""
    core = CoordinatorCore(transport)
    assert core.members == transport.arm_names and core.group.group_from is None
    law = core.law
    for k in range(5):
        out = _contacts(transport, core, k * DT, transport.arm_names)
        assert out is not None and core.members == transport.arm_names
        assert core.group.ramped(k * DT) == (1.0, None)
        ref = law.compute(k * DT * 1e-9, *core._last_state)
        np.testing.assert_array_equal(out.f_s, ref.f_s)
        np.testing.assert_array_equal(out.psi, ref.psi)
    assert core.group.changes == [] and core.group.version == 0


def test_leave_replies_are_the_truth():
    """A reply of success means it happens; anything the coordinator would not carry
    out is refused in the reply (issue 17)."""
    transport = load_scenario(scenario_path("two_arm_transport"), ["input_checks.max_ahead_steps=1000000"])
    core = _coordinator_with_capacities(transport)
    arms = transport.arm_names
    _contacts(transport, core, 0, arms)
    _contacts(transport, core, 1000 * DT, arms)  # 1 s: mid-carry
    for a in arms:
        ok, msg = core.request_cooperative(a, False)
        assert not ok and "moves on its path" in msg and a in msg
    _contacts(transport, core, 1001 * DT, arms)
    assert core.members == arms and core.group.changes == []
    # At rest (after the path has ended), one arm may go; then the last may not.
    end = int(round((core.law.trajectory.end_time + 0.1) * 1e9))
    _contacts(transport, core, end, arms)
    ok, msg = core.request_cooperative("left", False)
    assert ok, msg
    ok, msg = core.request_cooperative("right", False)
    assert not ok and "no arm would be left" in msg
    _contacts(transport, core, end + DT, arms)
    assert core.group.status == {"left": "leaving", "right": "cooperative"}
