"""The verdict (coord_eval.verdict): each check passes on good figures and fails,
naming its key, on bad ones; the exit code tells a failed run from a bound
exceeded; the direct runner's command line exits with it."""

from __future__ import annotations

import json
import math

import pytest

from conftest import scenario_path
from coord_bringup import direct_run
from coord_common.config import load_scenario
from coord_eval.summary import summary_lines
from coord_eval.verdict import EXIT_FAILED, EXIT_PASSED, EXIT_RUN_FAILED, exit_code, judge, verdict_line


def good_report(**more) -> dict:
    """A report's figures as a sound two_arm_transport run gives them (8 s at 1 ms)."""
    r = {
        "scenario": "two_arm_transport",
        "steps": 8000,
        "missed_steps": 0,
        "max_position_error_m": 2.7e-5,
        "max_orientation_error_rad": 7.5e-5,
        "torque_saturation_fraction": 0.0,
        "recording": {"bag": "bag", "messages": 1, "complete": True, "cut": []},
    }
    r.update(more)
    return r


@pytest.fixture(scope="module")
def transport():
    return load_scenario(scenario_path("two_arm_transport"))


def test_good_figures_pass(transport):
    v = judge(transport, good_report())
    assert v["passed"] and v["reasons"] == [] and exit_code(v) == EXIT_PASSED
    assert set(v["checks"]) == {
        "steps",
        "recording_complete",
        "missed_steps",
        "max_position_error_m",
        "max_orientation_error_rad",
        "torque_saturation_fraction",
    }
    c = v["checks"]["max_position_error_m"]
    assert c == {
        "measured": 2.7e-5,
        "bound": 0.01,
        "key": "verdict.max_position_error_m",
        "kind": "bound",
        "passed": True,
    }
    assert verdict_line({**good_report(), "verdict": v}).startswith("PASSED two_arm_transport: all 6 checks")


@pytest.mark.parametrize(
    "change, check, text, code",
    [
        (
            {"max_position_error_m": 0.801},
            "max_position_error_m",
            "max position error 0.801 m > bound 0.01 m (verdict.max_position_error_m)",
            EXIT_FAILED,
        ),
        (
            {"max_orientation_error_rad": 0.5},
            "max_orientation_error_rad",
            "max orientation error 0.5 rad > bound 0.1 rad (verdict.max_orientation_error_rad)",
            EXIT_FAILED,
        ),
        (
            {"torque_saturation_fraction": 1.0},
            "torque_saturation_fraction",
            "1 > bound 0.25 (verdict.max_torque_saturation_fraction)",
            EXIT_FAILED,
        ),
        ({"missed_steps": 3}, "missed_steps", "missed steps 3 > bound 0 (verdict.max_missed_steps)", EXIT_FAILED),
        # A figure that is not a number fails: NaN compares false with every bound.
        ({"max_position_error_m": math.nan}, "max_position_error_m", "not a finite number", EXIT_FAILED),
        ({"steps": 412}, "steps", "the run ended early: 412 of 8000 steps", EXIT_RUN_FAILED),
        (
            {"recording": {"bag": "bag", "messages": 5, "complete": False, "cut": ["arm_left: no metadata"]}},
            "recording_complete",
            "the recording is cut: arm_left: no metadata",
            EXIT_RUN_FAILED,
        ),
        ({"missed_steps": None}, "missed_steps", "the bridge's counters are lost", EXIT_RUN_FAILED),
    ],
    ids=["position", "orientation", "saturation", "missed", "nan", "early-end", "cut", "no-counters"],
)
def test_each_check_fails_naming_its_bound(transport, change, check, text, code):
    v = judge(transport, good_report(**change))
    assert not v["passed"] and not v["checks"][check]["passed"]
    assert len(v["reasons"]) == 1 and text in v["reasons"][0], v["reasons"]
    assert exit_code(v) == code


def test_a_scenario_sets_its_own_bounds():
    scn = load_scenario(
        scenario_path("two_arm_transport"),
        ["verdict.max_position_error_m=1.0e-5", "verdict.max_torque_saturation_fraction=1.0"],
    )
    v = judge(scn, good_report(torque_saturation_fraction=1.0))
    assert v["reasons"] == ["max position error 2.7e-05 m > bound 1e-05 m (verdict.max_position_error_m)"]


def test_a_node_that_died_fails_the_run_whatever_the_figures(transport):
    v = judge(transport, good_report(), failures=["node arm_left exited with code 1 before the run ended"])
    assert v["reasons"] == ["node arm_left exited with code 1 before the run ended"]
    assert exit_code(v) == EXIT_RUN_FAILED
    line = verdict_line({**good_report(), "verdict": v})
    assert line == "FAILED two_arm_transport: node arm_left exited with code 1 before the run ended"


def test_a_shorter_run_is_judged_on_its_own_steps(transport):
    assert judge(transport, good_report(steps=500), steps_expected=500)["passed"]


def test_the_schedule_and_the_switches_are_checked():
    scn = load_scenario(scenario_path("handover"))
    n = len(scn.schedule)
    events = [{"success": e.expect == "ok", "expect": e.expect} for e in scn.schedule]
    ok = good_report(
        steps=9500,
        schedule_events=events,
        schedule_as_expected=True,
        mode_switches=[{"time": 1.0}],
        max_torque_step_at_switch_Nm=0.2,
    )
    assert judge(scn, ok)["passed"]
    bad_events = [dict(events[0], success=not events[0]["success"])] + events[1:]
    v = judge(scn, dict(ok, schedule_events=bad_events, schedule_as_expected=False, max_torque_step_at_switch_Nm=1.5))
    assert v["reasons"] == [
        f"the schedule did not go as expected: 1 of {n} events ended otherwise (verdict.schedule_as_expected)",
        "torque step at a switch 1.5 N·m > bound 1 N·m (modes.torque_step_bound_Nm)",
    ]
    assert exit_code(v) == EXIT_FAILED
    v = judge(scn, dict(ok, schedule_events=events[:-2], schedule_as_expected=False))
    assert v["reasons"][0].endswith(f"0 of {n} events ended otherwise, 2 never reported (verdict.schedule_as_expected)")
    off = load_scenario(scenario_path("handover"), ["verdict.schedule_as_expected=false"])
    assert "schedule_as_expected" not in judge(off, dict(ok, schedule_as_expected=False))["checks"]


@pytest.mark.parametrize(
    "name, joint, err, text",
    [
        ("hinged_fold", "hinge", 0.06, "hinge 0.06 rad > bound 0.05 rad (verdict.max_joint_error_rad)"),
        ("telescoping_slide", "extension", 0.02, "extension 0.02 m > bound 0.01 m (verdict.max_joint_error_m)"),
    ],
)
def test_each_object_joint_is_checked_in_its_unit(name, joint, err, text):
    scn = load_scenario(scenario_path(name))
    unit = scn.object.tree.joints[0].unit
    base = good_report(steps=8000, joint_units={joint: unit}, joint_error_max={joint: 1e-5})
    assert judge(scn, base)["passed"]
    v = judge(scn, dict(base, joint_error_max={joint: err}))
    assert v["reasons"] == [f"max error of object joint {text}"]


def test_direct_run_exits_1_on_a_bound_and_writes_the_verdict(tmp_path, capsys):
    """A real (short) run in PyBullet against a bound it cannot meet."""
    out = tmp_path / "direct"
    code = direct_run.main(
        [
            scenario_path("two_arm_transport"),
            "--out",
            str(out),
            "--duration",
            "0.2",
            "--set",
            "verdict.max_position_error_m=1.0e-9",
        ]
    )
    assert code == EXIT_FAILED
    report = json.loads((out / "report.json").read_text())
    assert report["verdict"]["passed"] is False and report["verdict"]["checks"]["steps"]["bound"] == 200
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert line.startswith("FAILED two_arm_transport: max position error ") and "(verdict.max_position_error_m)" in line
    assert summary_lines(report, "report.json")[-1] == line
