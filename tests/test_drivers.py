"""Real drivers (docs/hardware.md): the hardware profiles (names in and out, the
gravity option), the bridge's driver emulation (names, stamps, cycle), the watchdog,
and the graph behind a driver's clock and on sim time."""

from __future__ import annotations

import json
import os
import subprocess

import numpy as np
import pinocchio as pin
import pytest

from conftest import REPO, scenario_path
from coord_arm_module.arm_module import ArmModuleCore, InputError
from coord_common.arm_model import ArmModel
from coord_common.cell import initial_joint_positions
from coord_common.config import ConfigError, load_scenario
from coord_common.hardware import HardwareProfile, JointMap
from coord_eval.stamp_map import StampMap, driver_clock_is_sim
from coord_sim_bridge.driver import LATE_KEPT, DriverStandIn
from coord_sim_bridge.emulation import ArmEmulation, clock_base_ns

SCENARIO = scenario_path("two_arm_transport")
IIWA = [f"lbr_iiwa_joint_{i}" for i in range(1, 8)]


def _scenario(*overrides):
    return load_scenario(SCENARIO, list(overrides))


# ---------------------------------------------------------------------- profiles
@pytest.mark.parametrize(
    "profile, prefix, extra, gravity, rate",
    [
        ("ideal", "", (), False, None),
        ("franka", "left_", ("left_fr3_finger_joint1", "left_fr3_finger_joint2"), True, 1000.0),
        ("ur", "left_", ("left_robotiq_85_left_knuckle_joint",), True, 500.0),
    ],
)
def test_each_profile_presets_names_gravity_and_rate(profile, prefix, extra, gravity, rate):
    hw = _scenario(f"driver_profile={profile}").arms["left"].hardware
    assert (hw.profile, hw.joint_prefix, hw.ignore_joints, hw.gravity_compensated, hw.rate_hz) == (
        profile,
        prefix,
        extra,
        gravity,
        rate,
    )
    assert hw.command_topic == "effort_controller/commands"


def test_an_arm_overrides_its_profile_and_keys():
    scn = _scenario(
        "driver_profile=franka",
        "arms.right.hardware.profile=ideal",
        "arms.left.hardware.joint_prefix=fr3a_",
        "arms.left.hardware.command_topic=torque_controller/commands",
    )
    left, right = scn.arms["left"].hardware, scn.arms["right"].hardware
    assert left.ignore_joints == ("fr3a_fr3_finger_joint1", "fr3a_fr3_finger_joint2")  # follows the prefix
    assert left.command_topic == "torque_controller/commands"
    assert right.profile == "ideal" and not right.gravity_compensated and right.joint_prefix == ""


@pytest.mark.parametrize(
    "override, key",
    [
        ("driver_profile=kuka", "driver_profile"),
        ("arms.left.hardware.rate_hz=300", "arms.left.hardware.rate_hz"),
        ("arms.left.hardware.joint_prefix='a b'", "arms.left.hardware.joint_prefix"),
        ("arms.left.hardware.ignore_joints=[g, g]", "arms.left.hardware.ignore_joints"),
        ("arms.left.hardware.command_topic=/abs", "arms.left.hardware.command_topic"),
        ("sim.clock.jitter_s=0.0003", "sim.clock.jitter_s"),
        ("sim.clock.skew_s.front=0.1", "sim.clock.skew_s.front"),
        ("sim.clock.stamps=gps", "sim.clock.stamps"),
        ("sim.clock.skew_s.left=-0.001", "sim.clock"),  # a negative stamp: no ROS time, no bag
    ],
)
def test_bad_hardware_keys_name_the_key(override, key):
    with pytest.raises(ConfigError) as info:
        _scenario(override)
    assert info.value.key == key


def _profile(*overrides, arm="left"):
    scn = _scenario(*overrides)
    model = ArmModel(scn.arms[arm], scn.gravity)
    return scn, model, HardwareProfile(scn.arms[arm].hardware, model.joint_names, model.model, arm)


def test_names_in_prefixed_shuffled_with_gripper_joints_and_refused_when_unknown():
    _, model, hw = _profile("driver_profile=franka")
    assert hw.driver_names == ["left_" + n for n in IIWA]
    names = ["left_fr3_finger_joint2"] + [f"left_{n}" for n in IIWA[::-1]] + ["left_fr3_finger_joint1"]
    q = np.arange(7.0)
    position = [0.04] + q[::-1].tolist() + [0.04]
    velocity = [0.0] + (-q[::-1]).tolist() + [0.0]
    qq, vv = hw.state(names, position, velocity)
    np.testing.assert_array_equal(qq, q)
    np.testing.assert_array_equal(vv, -q)
    with pytest.raises(ValueError, match="unknown joint 'lbr_iiwa_joint_1'"):
        hw.state(IIWA, q, q)  # the registry's names: not what this driver publishes
    with pytest.raises(ValueError, match="missing"):
        hw.state(names[:-2], position[:-2], velocity[:-2])
    bad = list(position)
    bad[3] = float("nan")
    with pytest.raises(ValueError, match="non-finite"):
        hw.state(names, bad, velocity)
    bad = list(position)
    bad[0] = float("nan")  # a gripper joint's value is not the arm's: ignored
    hw.state(names, bad, velocity)


def test_the_name_map_is_prepared_once_per_layout():
    m = JointMap(["a", "b", "c"], ignore=("g",))
    names = ["g", "c", "a", "b"]
    m.order(names, [9.0, 3.0, 1.0, 2.0], [0.0] * 4)
    take = m._take
    for _ in range(3):  # the decoder hands the same list for every message of a layout
        q, _ = m.order(names, [9.0, 3.0, 1.0, 2.0], [0.0] * 4)
        assert m._take is take
    np.testing.assert_array_equal(q, [1.0, 2.0, 3.0])
    m.order(["a", "b", "c"], [1.0, 2.0, 3.0], [0.0] * 3)
    assert m._take is None  # in order already: no copy


def test_gravity_option_subtracts_g_out_and_the_robot_adds_it_back(rng):
    scn, model, hw = _profile("driver_profile=ur")
    _, _, ideal = _profile()
    q = initial_joint_positions(scn, "left") + rng.normal(scale=0.1, size=7)
    tau = rng.normal(size=7)
    g = np.asarray(pin.computeGeneralizedGravity(model.model, model.model.createData(), q))
    assert np.linalg.norm(g) > 10.0  # it matters
    np.testing.assert_allclose(hw.to_driver(tau, q), tau - g, atol=1e-12)
    np.testing.assert_allclose(hw.to_robot(hw.to_driver(tau, q), q), tau, atol=1e-12)
    np.testing.assert_array_equal(ideal.to_driver(tau, q), tau)


def test_the_arm_module_takes_driver_names_and_sends_tau_minus_g():
    scn = _scenario("driver_profile=franka")
    q0 = initial_joint_positions(scn, "left")
    core = ArmModuleCore(scn, "left", lockstep=True, q_rest=q0)
    names = [f"left_{n}" for n in IIWA] + ["left_fr3_finger_joint1", "left_fr3_finger_joint2"]
    q, v = core.parse_joint_state(names, q0.tolist() + [0.0, 0.0], [0.0] * 9)
    np.testing.assert_array_equal(q, q0)
    with pytest.raises(InputError, match="unknown joint"):
        core.parse_joint_state(IIWA, q0, np.zeros(7))
    core.on_joint_state(0, q, v)
    res = core.on_command(0, np.zeros(6), np.zeros(6))
    g = core.model.gravity_torque(q)
    np.testing.assert_allclose(core.to_driver(res.tau), res.tau - g, atol=1e-12)


def test_lockstep_answers_each_state_with_the_command_of_its_own_jittered_stamp():
    core = ArmModuleCore(_scenario(), "left", lockstep=True)
    stamps = [1_000_000_000_000 + k * 1_000_000 + j for k, j in enumerate([30_000, -70_000, 110_000, -5_000])]
    wanted = [core.wanted_stamp(s) for s in stamps]
    assert wanted == [stamps[0], stamps[0], stamps[1], stamps[2]]  # one step back, as the state came


# ---------------------------------------------------------------------- the bridge as a driver
def test_the_emulated_driver_publishes_prefixed_reordered_names_with_a_gripper():
    scn = _scenario("driver_profile=ur")
    emu = ArmEmulation(scn, "left", IIWA, 0)
    expected = sorted([f"left_{n}" for n in IIWA] + ["left_robotiq_85_left_knuckle_joint"])
    assert emu.names == expected and emu.every == 2
    q, v, e = np.arange(7.0), np.arange(7.0) + 10, np.arange(7.0) + 20
    p, vv, ee = emu.arrays(q, v, e)
    hw = HardwareProfile(scn.arms["left"].hardware, IIWA, ArmModel(scn.arms["left"], scn.gravity).model, "left")
    qq, v2 = hw.state(emu.names, p, vv)  # what the arm module makes of it
    np.testing.assert_array_equal(qq, q)
    np.testing.assert_array_equal(v2, v)
    assert ee[emu.names.index("left_robotiq_85_left_knuckle_joint")] == 0.0
    ideal = ArmEmulation(_scenario(), "left", IIWA, 0)
    assert ideal.names == IIWA and ideal.identity and ideal.arrays(q, v, e)[0] is q


def test_the_emulated_clock_offsets_skews_and_jitters_each_arm():
    scn = _scenario(
        "sim.clock.stamps=offset",
        "sim.clock.offset_s=3.5",
        "sim.clock.skew_s.right=0.0002",
        "sim.clock.jitter_s=0.00005",
    )
    base = clock_base_ns(scn)
    assert base == 3_500_000_000
    left, right = (ArmEmulation(scn, a, IIWA, base) for a in ("left", "right"))
    ls = np.array([left.stamp(k) for k in range(200)])
    rs = np.array([right.stamp(k) for k in range(200)])
    grid = base + 1_000_000 * np.arange(200)
    assert np.abs(ls - grid).max() <= 50_000 and np.abs(ls - grid).max() > 0
    assert np.abs(rs - grid - 200_000).max() <= 50_000
    assert np.all(np.diff(ls) > 0)
    again = ArmEmulation(scn, "left", IIWA, base)
    assert [again.stamp(k) for k in range(200)] == ls.tolist()  # seeded
    wall = clock_base_ns(_scenario("sim.clock.stamps=wall"))
    assert abs(wall - __import__("time").time_ns()) < 10**9
    assert driver_clock_is_sim(_scenario()) and not driver_clock_is_sim(scn)


def test_the_stamp_map_takes_driver_stamps_back_to_the_step():
    m = StampMap({5_000_000_123: 0, 5_001_000_123: 1_000_000, 5_000_000_323: 0})
    assert m(5_001_000_123) == 1_000_000 and m(5_000_000_323) == 0
    assert m(0) == -5_000_000_123  # a stamp never sent (the initial group's) keeps its distance


def test_a_gravity_compensating_robot_applies_command_plus_g_and_the_watchdog_holds():
    scn = _scenario("driver_profile=franka")
    driver = DriverStandIn(scn, watchdog_steps=3)
    q = initial_joint_positions(scn, "left")
    v = np.zeros(7)
    g = ArmModel(scn.arms["left"], scn.gravity).gravity_torque(q)
    cmd = np.full(7, 0.5)
    driver.on_command("left", cmd, 10)
    tau, what = driver.torque("left", 11, q, v)
    assert what == "command"
    np.testing.assert_allclose(tau, cmd + g, atol=1e-12)
    for k in (12, 13):
        assert driver.torque("left", k, q, v)[1] == "command"  # ages 2 and 3: within the bound
    tau, what = driver.torque("left", 14, q, v)
    assert what.startswith("hold: no command for 4 steps (watchdog 3)")
    assert driver.tripped("left") and not driver.tripped("right")
    np.testing.assert_allclose(tau, g, atol=1e-9)  # at rest where it began: gravity alone
    driver.on_command("left", cmd, 15)
    assert driver.torque("left", 16, q, v)[1].startswith("command: commands again")
    s = driver.summary(late_steps=True)["left"]
    assert s["watchdog_trips"] == 1 and s["holds"] == [{"from_step": 14, "last_command_answered_step": 10}]
    # The steps applied with a command more than one step old, and how old (held steps are not commanded).
    assert s["late_steps"] == [{"step": 12, "age": 2}, {"step": 13, "age": 3}]
    assert s["older_than_one_step_fraction"] == 2 / 4


def test_the_late_steps_kept_are_bounded():
    driver = DriverStandIn(_scenario(), watchdog_steps=5)
    q, v = initial_joint_positions(_scenario(), "left"), np.zeros(7)
    for k in range(0, 3 * LATE_KEPT, 3):  # every command answered 2 steps late
        driver.on_command("left", np.zeros(7), k)
        driver.torque("left", k + 2, q, v)
    assert "late_steps" not in driver.summary()["left"]  # not in the 1 Hz diagnostics
    s = driver.summary(late_steps=True)["left"]
    assert len(s["late_steps"]) == LATE_KEPT and s["late_steps"][-1] == {"step": 3 * LATE_KEPT - 1, "age": 2}
    assert s["older_than_one_step_fraction"] == 1.0


# ---------------------------------------------------------------------- the graph
def _series(out):
    return np.loadtxt(os.path.join(out, "timeseries.csv"), delimiter=",", skiprows=1)


@pytest.fixture(scope="module")
def ideal_run(tmp_path_factory):
    from coord_bringup.graph import run_in_process

    out = tmp_path_factory.mktemp("ideal")
    run_in_process(SCENARIO, ["duration=1.0"], str(out), timeout_s=120)
    return out


@pytest.mark.slow
def test_stamps_offset_anywhere_and_skewed_give_the_ideal_run_in_lockstep(ideal_run, tmp_path):
    """The bridge stamps like two drivers whose clocks start at an arbitrary epoch and
    differ by 0.2 ms: the coordinator pairs them within its tolerance and takes time
    from stamp differences, so every sample is the ideal run's."""
    from coord_bringup.graph import run_in_process

    seen = {}
    overrides = [
        "duration=1.0",
        "sim.clock.stamps=offset",
        "sim.clock.offset_s=1765432101.234567",
        "sim.clock.skew_s.right=0.0002",
    ]
    r = run_in_process(SCENARIO, overrides, str(tmp_path), timeout_s=120, inspect=seen.update)
    assert r["missed_steps"] == 0
    assert seen["coordinator"].core.sync.dropped == {}
    stamp = seen["coordinator"].core.step_stamps
    assert stamp["right"] - stamp["left"] == 200_000 and stamp["left"] > 1_765_432_101 * 10**9
    a, b = _series(tmp_path), _series(ideal_run)
    assert a.shape == b.shape
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)


@pytest.mark.slow
def test_a_dead_arm_module_is_held_by_the_bridge_within_the_watchdog_bound(ideal_run, tmp_path, capfd):
    """Kill the left arm module mid-carry (lockstep, franka profile): within
    `watchdog_steps` of its last command the bridge holds that arm (counted, logged),
    and lockstep stops waiting for it; the coordinator drops it and holds the object with the other."""
    from coord_bringup.graph import run_in_process
    from coord_ros.bag import read_bag

    kill_at = 600
    killed = {}

    def during(nodes, executor):
        if "left" not in killed and nodes["sim_bridge"].k >= kill_at:
            executor.remove_node(nodes["arm_module_left"])  # as dead as a killed process: it runs no more callbacks
            killed["left"] = nodes["sim_bridge"].k

    seen = {}
    extra = {"sim_bridge": {"command_timeout_s": 0.02}, "arm_module_right": {"command_timeout_s": 0.01}}
    run_in_process(
        SCENARIO,
        ["duration=1.0", "driver_profile=franka"],
        str(tmp_path),
        timeout_s=300,
        extra=extra,
        inspect=seen.update,
        during=during,
    )
    bridge = seen["sim_bridge"]
    left = bridge.driver.summary()["left"]
    assert left["watchdog_trips"] == 1, left
    (hold,) = left["holds"]
    bound = bridge.driver.arms["left"].watchdog_steps
    assert 0 < hold["from_step"] - hold["last_command_answered_step"] <= bound + 1
    assert hold["from_step"] - killed["left"] <= bound + 1  # the hold began within the bound of the kill
    assert left["held_steps"] == 1000 - hold["from_step"]
    assert bridge.driver.summary()["right"]["watchdog_trips"] == 0  # the other arm's module held on its own
    assert seen["arm_module_right"].core.hold_steps.get("coordinator command timed out", 0) > 0
    err = capfd.readouterr().err
    assert "left: no command for" in err and f"(watchdog {bound}): holding" in err
    # The object: where it was at the kill, and how far it moved in the two holds.
    odom = {m.log_time_ns: m.msg.pose.pose.position for m in read_bag(tmp_path / "bag", ["/object/odom_truth"])}
    at_kill = odom[killed["left"] * 1_000_000]
    end = odom[max(odom)]
    drift = np.linalg.norm([end.x - at_kill.x, end.y - at_kill.y, end.z - at_kill.z])
    # The coordinator drops the lost arm and holds the path with the other (docs/modes.md): 5.3 mm
    # measured; before, it stopped computing and both arms held: about 16 mm of sag.
    assert seen["coordinator"].core.group.status["left"] == "lost" and seen["coordinator"].core.path.mode == "hold"
    assert drift < 0.01, drift


@pytest.mark.slow
def test_use_sim_time_on_every_node_of_the_multi_process_graph(ideal_run, tmp_path):
    """scripts/launch_graph.sh --use-sim-time: every node's clock follows /clock (before,
    start-up waited for a /clock that only a stepping bridge publishes). Behind the
    franka profile (prefixed names, finger joints, gravity compensated by the robot) and
    wall-clock, skewed stamps, lockstep still gives the ideal run."""
    out = tmp_path / "simtime"
    res = subprocess.run(
        [
            "bash",
            os.path.join(REPO, "scripts", "launch_graph.sh"),
            SCENARIO,
            "--out",
            str(out),
            "--use-sim-time",
            "--set",
            "duration=1.0",
            "--set",
            "driver_profile=franka",
            "--set",
            "sim.clock.stamps=wall",
            "--set",
            "sim.clock.skew_s.right=0.0002",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    assert "use_sim_time: true" in (out / "params.yaml").read_text()
    r = json.loads((out / "report.json").read_text())
    assert r["missed_steps"] == 0 and r["steps"] == 1000
    summary = json.loads((out / "logs" / "sim_bridge.json").read_text())
    assert summary["use_sim_time"] is True
    log = (out / "logs" / "arm_left.log").read_text()
    assert "rejected" not in log and "timed out" not in log
    a, b = _series(out), _series(ideal_run)
    assert a.shape == b.shape
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-8)  # (τ − g) + g rounds differently


def test_a_lagging_arm_is_caught_up_to_the_newest_complete_step_not_waited_for():
    """Realtime on a loaded machine: one arm's states run ahead of the other's. The step
    formed is the newest both have, the older states dropped and counted (before, a lag
    of 16 states dropped every state and the coordinator never computed)."""
    from coord_coordinator.sync import StepSync

    dt = 1_000_000
    s = StepSync(tolerance_ns=dt // 2)
    for k in range(40):
        s.add("left", k * dt, f"L{k}", needed=True)
    for k in range(4):
        s.add("right", k * dt + 200_000, f"R{k}", needed=True)
    assert s.next_step(["left", "right"]) == {"left": (3 * dt, "L3"), "right": (3 * dt + 200_000, "R3")}
    assert s.dropped == {"left": 3, "right": 3}
    for k in range(4, 40):
        s.add("right", k * dt + 200_000, f"R{k}", needed=True)
    assert s.next_step(["left", "right"])["left"] == (39 * dt, "L39")
    assert s.next_step(["left", "right"]) is None


def test_a_joiners_state_from_just_before_its_request_still_completes_the_step():
    """Ordering across topics is free: the joiner's state of step k may come before its
    join request, the others' after it. Step k is still formed, with the joiner."""
    from coord_coordinator.sync import StepSync

    dt = 1_000_000
    s = StepSync(tolerance_ns=dt // 2)
    s.add("front", 5 * dt, "F5", needed=False)  # before its request: kept aside
    s.add("left", 5 * dt, "L5", needed=True)
    s.add("right", 5 * dt, "R5", needed=True)
    step = s.next_step(["left", "right", "front"])
    assert step == {"left": (5 * dt, "L5"), "right": (5 * dt, "R5"), "front": (5 * dt, "F5")}
    assert s.dropped == {}
    s.add("front", 9 * dt, "F9", needed=False)
    s.add("front", 12 * dt, "F12", needed=True)  # its own state supersedes the one kept aside
    s.add("left", 12 * dt, "L12", needed=True)
    s.add("right", 12 * dt, "R12", needed=True)
    assert s.next_step(["left", "right", "front"])["front"] == (12 * dt, "F12")
    assert s.dropped == {}
    s.add("left", 20 * dt, "L20", needed=False)  # states kept aside never form a step of their own
    s.add("right", 20 * dt, "R20", needed=False)
    assert s.next_step(["left", "right"]) is None
