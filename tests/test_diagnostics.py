"""/diagnostics: each node's status from its core's counters (levels OK, WARN when
degraded, ERROR when it cannot do its job), the group's levels, and the whole graph
in-process: every node's status arrives with its name and level, a bad message
turns its receiver to WARN, and the statuses are in the run's bag."""

from __future__ import annotations

import time

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from sensor_msgs.msg import JointState

from conftest import scenario_path
from coord_arm_module.arm_module import ArmModuleCore
from coord_arm_module.health import arm_module_health
from coord_common.cell import initial_joint_positions
from coord_common.config import load_scenario
from coord_common.health import ERROR, OK, WARN, Health
from coord_coordinator.coordinator import CoordinatorCore
from coord_coordinator.health import coordinator_health, group_levels
from coord_ros.diagnostics import health_to_status
from coord_sim_bridge.driver import DriverStandIn
from coord_sim_bridge.health import bridge_health

DT = 1_000_000


def test_health_level_is_the_worst_and_its_message_lists_the_worst_first():
    h = Health("thing", "fine")
    assert (h.level, h.message) == (OK, "fine")
    h.warn("a hold")
    h.error("no input")
    h.warn("a rejection")
    assert h.level == ERROR
    assert h.message == "no input; a hold; a rejection"
    h.add_all({"left": {"age": 1.5, "ok": True}, "n": None})
    assert h.values == {"left/age": "1.5", "left/ok": "true", "n": "none"}


def test_status_message_as_diagnostic_updater_names_it():
    h = Health("arm module")
    h.warn("held")
    h.add("steps", 3)
    st = health_to_status(h, "/cell1/arm_module_left", "left")
    assert st.name == "/cell1/arm_module_left: arm module" and st.hardware_id == "left"
    assert st.level == DiagnosticStatus.WARN == bytes([WARN])
    assert [(kv.key, kv.value) for kv in st.values] == [("steps", "3")]


def test_arm_module_levels(transport):
    core = ArmModuleCore(transport, "left", lockstep=True, q_rest=initial_joint_positions(transport, "left"))
    q, v = initial_joint_positions(transport, "left"), np.zeros(core.n)
    assert arm_module_health(core, {}, False, 0).level == OK
    core.on_joint_state(0, q, v)
    core.on_command(0, np.zeros(6), np.zeros(6))
    h = arm_module_health(core, {}, True, 1)
    assert (h.level, h.message) == (OK, "commanding")
    assert core.on_joint_state(DT, q, v) is not None  # answered with the command of state 0
    assert core.on_joint_state(2 * DT, q, v) is None  # waits for the command of state 1, which does not come
    assert core.on_timeout().mode == "grasp_hold"  # in the group and grasping: the grasp is held
    h = arm_module_health(core, {}, True, 3)
    assert h.level == ERROR and "holding the grasp" in h.message, h.message
    assert h.values["grasp_holds"] == "1" and h.values["grasp_hold_last_to_s"] == "none"
    core.on_joint_state(3 * DT, q, v)
    assert core.on_command(2 * DT, np.zeros(6), np.zeros(6)).mode == "cooperative"  # the hold is history
    h = arm_module_health(core, {"left/joint_states": 2}, True, 4)
    assert h.level == WARN and "held 1 steps" in h.message and "rejected 2" in h.message, h.message
    assert h.values["rejected/left/joint_states"] == "2"
    assert h.values["grasp_hold_last_to_s"] == "0.003"  # the hold ended with the command for state 3


def test_bridge_levels(transport):
    driver = DriverStandIn(transport, watchdog_steps=5)
    counters = {"steps": 10, "done": False, "missed_steps": 0, "saturated_steps": 0, "nonfinite_commands": 0}
    q, v = initial_joint_positions(transport, "left"), np.zeros(7)
    for a in driver.arms:
        driver.on_command(a, np.zeros(7), 0)
        driver.torque(a, 1, q, v)
    assert bridge_health(counters, driver, {}, True, 100, "lockstep").level == OK
    driver.torque("left", 20, q, v)  # 20 steps without a command: the watchdog holds it
    h = bridge_health(counters, driver, {}, True, 100, "lockstep")
    assert h.level == ERROR and "left held" in h.message, h.message
    driver.on_command("left", np.zeros(7), 20)
    driver.torque("left", 21, q, v)
    h = bridge_health({**counters, "missed_steps": 3}, driver, {"left/effort_controller/commands": 1}, True, 100, "x")
    assert h.level == WARN, h.message
    assert "3 steps taken without" in h.message and "watchdog tripped 1" in h.message and "rejected 1" in h.message


def test_bridge_error_for_an_arm_held_without_ever_commanding(transport):
    """The realtime start wait ran out with an arm silent: it is held, and says so."""
    driver = DriverStandIn(transport, watchdog_steps=5)
    counters = {"steps": 10, "done": False, "missed_steps": 0, "saturated_steps": 0, "nonfinite_commands": 0}
    q, v = initial_joint_positions(transport, "left"), np.zeros(7)
    driver.on_command("right", np.zeros(7), 0)
    driver.torque("right", 0, q, v)
    driver.torque("left", 0, q, v)  # no command from left at all
    h = bridge_health(counters, driver, {}, True, 100, "realtime")
    assert h.level == ERROR and "left held: no command from it yet" in h.message, h.message


def test_coordinator_and_group_levels():
    scn = load_scenario(scenario_path("hinged_fold"))
    core = CoordinatorCore(scn)
    status = core.group.group_status()
    assert group_levels(core, status) == {"left": OK, "right": OK}
    assert coordinator_health(core, {}, 0).level == OK
    core.on_grasp_state("left", False)  # left lets go without leaving: its plate has no arm
    core.group.apply_requests(5 * DT)
    status = core.group.group_status()
    assert group_levels(core, status) == {"left": WARN, "right": ERROR}
    h = coordinator_health(core, {"right/contact_state": 1}, 10)
    assert h.level == ERROR and h.message.startswith("no arm of the group holds part"), h.message
    assert "left dropped: not grasping" in h.message and "rejected 1" in h.message


# ---------------------------------------------------------------------- the graph
NODES = ("sim_bridge", "coordinator", "arm_module_left", "arm_module_right")
WHAT = {"sim_bridge": "hardware stand-in", "coordinator": "coordinator"}


@pytest.mark.slow
def test_every_node_reports_on_diagnostics_and_a_bad_message_warns(tmp_path):
    """The two-arm transport in-process, with a probe that listens to /diagnostics
    and, once the run is under way, publishes one joint state with a NaN on
    left/joint_states: every node reports OK until then, the left arm module WARNs
    after it (it rejected the message; the run goes on), and the bag has it all."""
    from coord_bringup.graph import run_in_process
    from coord_ros.bag import read_bag

    seen: list[tuple[float, DiagnosticArray]] = []
    injected: list[float] = []

    def probes(context):
        probe = rclpy.create_node("diagnostics_probe", context=context)
        bad = probe.create_publisher(JointState, "/left/joint_states", 10)
        scn = load_scenario(scenario_path("two_arm_transport"))
        names = ArmModuleCore(scn, "left", lockstep=True).joint_names

        def on_diagnostics(msg: DiagnosticArray) -> None:
            seen.append((time.monotonic(), msg))
            st = msg.status[0]
            if not injected and st.name == "/sim_bridge: hardware stand-in" and "step" in st.message:
                steps = {kv.key: kv.value for kv in st.values}.get("steps", "0")
                if int(steps) >= 200:
                    js = JointState(name=names, position=[float("nan")] * 7, velocity=[0.0] * 7)
                    bad.publish(js)
                    injected.append(time.monotonic())

        probe.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, 100)
        return [probe]

    period = {"diagnostic_updater.period": 0.2}
    report = run_in_process(
        scenario_path("two_arm_transport"),
        ["duration=1.5"],
        str(tmp_path),
        timeout_s=180,
        extra={n: period for n in NODES},
        probes=probes,
    )
    assert injected, "the run never reached step 200 in the probe's view"
    by_name: dict[str, list[tuple[float, DiagnosticStatus]]] = {}
    for t, msg in seen:
        assert len(msg.status) == 1
        by_name.setdefault(msg.status[0].name, []).append((t, msg.status[0]))
    expected = {f"/{n}: {WHAT.get(n, 'arm module')}" for n in NODES}
    assert set(by_name) == expected
    assert by_name["/sim_bridge: hardware stand-in"][0][1].hardware_id == "pybullet"
    assert by_name["/arm_module_left: arm module"][0][1].hardware_id == "left"
    for name, statuses in by_name.items():
        before = [st for t, st in statuses if t < injected[0]]
        assert before and all(st.level == DiagnosticStatus.OK for st in before), (name, before)
    left_after = [st for t, st in by_name["/arm_module_left: arm module"] if t > injected[0] + 0.5]
    assert left_after and all(st.level == DiagnosticStatus.WARN for st in left_after), left_after
    assert "rejected 1 messages (left/joint_states: 1)" in left_after[-1].message
    for name in expected - {"/arm_module_left: arm module"}:
        assert by_name[name][-1][1].level == DiagnosticStatus.OK, name
    last_bridge = by_name["/sim_bridge: hardware stand-in"][-1][1]
    assert last_bridge.message == "done: step 1500 of 1500"
    # The NaN was refused and nothing else changed: the run is the usual one.
    assert report["missed_steps"] == 0 and report["rms_position_error_m"] < 1e-4

    # The bag: each node's statuses, stamped in sim time; the group with its levels.
    recorded = {}
    for m in read_bag(tmp_path / "bag", ["/diagnostics", "/coordinator/group"]):
        for st in m.msg.status:
            recorded.setdefault((m.topic, st.name), []).append((m.log_time_ns, st.level))
    for name in expected:
        stamps = [ns for ns, _ in recorded[("/diagnostics", name)]]
        assert stamps == sorted(stamps) and 0 <= stamps[0] and stamps[-1] <= 1_500_000_000
    assert recorded[("/diagnostics", "/sim_bridge: hardware stand-in")][-1] == (1_500_000_000, DiagnosticStatus.OK)
    assert recorded[("/diagnostics", "/arm_module_left: arm module")][-1][1] == DiagnosticStatus.WARN
    assert recorded[("/coordinator/group", "left")] == [(0, DiagnosticStatus.OK)]
