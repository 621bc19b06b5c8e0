"""The verdict of a run: did it work? One implementation for every runner (the
multi-process graph through coord_eval.evaluate, the in-process graph and the
direct runner, all through report.build_report).

Two kinds of check, told apart by the exit code:

- `run`: the run itself failed: a node died or did not start, the run ended
  before its last step, the recording is cut, the bridge's counters are lost;
- `bound`: the run went through, but a figure of the report exceeds its bound
  from the scenario's `verdict` section (or `modes.torque_step_bound_Nm`).

report["verdict"] = {"passed", "reasons" (one line per failed check), "checks"
(each: measured, bound, key, kind, passed)}.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

from coord_common.config import Scenario
from coord_common.stamps import StepClock

# Exit codes of the runners' command lines and of scripts/launch_graph.sh and demo.sh.
EXIT_PASSED = 0
EXIT_FAILED = 1  # the verdict failed: a bound exceeded
EXIT_USAGE = 2  # a malformed scenario or command line: nothing ran
EXIT_RUN_FAILED = 3  # a node died, start-up failed, the run was cut short, or no report was written

RUN, BOUND = "run", "bound"


def _finite(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _fmt(x: Any) -> str:
    return f"{x:.3g}" if _finite(x) else str(x)


def _bound_check(label: str, measured: Any, bound: float, key: str, unit: str = "") -> dict:
    """measured <= bound; a measured value that is not a finite number fails."""
    u = f" {unit}" if unit else ""
    if not _finite(measured):
        ok, why = False, f"{label} is {measured} (not a finite number) ({key})"
    else:
        ok = measured <= bound
        why = f"{label} {_fmt(measured)}{u} > bound {_fmt(bound)}{u} ({key})"
    return {"measured": measured, "bound": bound, "key": key, "kind": BOUND, "passed": ok, "reason": why}


def _run_check(measured: Any, expected: Any, ok: bool, why: str) -> dict:
    return {"measured": measured, "bound": expected, "key": None, "kind": RUN, "passed": ok, "reason": why}


def expected_steps(scenario: Scenario) -> int:
    """The steps of a whole run: duration / dt."""
    return StepClock(scenario.dt).steps_in(scenario.duration)


def judge(
    scenario: Scenario,
    report: dict,
    steps_expected: int | None = None,
    failures: Iterable[str] = (),
) -> dict:
    """The verdict on `report` (a report.json being built). `steps_expected`: the
    steps the runner meant to run (default: the scenario's duration); `failures`:
    what the runner saw go wrong outside the report (a node that died, one line each)."""
    v = scenario.verdict
    checks: dict[str, dict] = {}
    failures = [f for f in failures if f]
    if failures:
        checks["nodes"] = _run_check(failures, [], False, "; ".join(failures))
    want = expected_steps(scenario) if steps_expected is None else steps_expected
    steps = report.get("steps")
    checks["steps"] = _run_check(
        steps,
        want,
        _finite(steps) and steps >= want,
        f"the run ended early: {steps} of {want} steps",
    )
    rec = report.get("recording")
    if rec is not None:
        checks["recording_complete"] = _run_check(
            rec["complete"], True, bool(rec["complete"]), "the recording is cut: " + "; ".join(rec["cut"])
        )
    missed = report.get("missed_steps")
    if missed is None:  # the bridge did not write its counters: it did not finish
        checks["missed_steps"] = _run_check(None, v.max_missed_steps, False, "the bridge's counters are lost")
    else:
        checks["missed_steps"] = _bound_check("missed steps", missed, v.max_missed_steps, "verdict.max_missed_steps")
    checks["max_position_error_m"] = _bound_check(
        "max position error",
        report.get("max_position_error_m"),
        v.max_position_error_m,
        "verdict.max_position_error_m",
        "m",
    )
    checks["max_orientation_error_rad"] = _bound_check(
        "max orientation error",
        report.get("max_orientation_error_rad"),
        v.max_orientation_error_rad,
        "verdict.max_orientation_error_rad",
        "rad",
    )
    units = report.get("joint_units") or {}
    for j, err in (report.get("joint_error_max") or {}).items():
        unit = units.get(j, "rad")
        bound, key = (
            (v.max_joint_error_m, "verdict.max_joint_error_m")
            if unit == "m"
            else (v.max_joint_error_rad, "verdict.max_joint_error_rad")
        )
        checks[f"joint_error_max.{j}"] = _bound_check(f"max error of object joint {j}", err, bound, key, unit)
    saturation = report.get("torque_saturation_fraction")
    if saturation is not None or missed is not None:  # unknown with the bridge's counters: said above
        checks["torque_saturation_fraction"] = _bound_check(
            "torque saturation (fraction of arm-steps)",
            saturation,
            v.max_torque_saturation_fraction,
            "verdict.max_torque_saturation_fraction",
        )
    if scenario.schedule and v.schedule_as_expected:
        events = report.get("schedule_events") or []
        bad = [e for e in events if e["success"] != (e["expect"] == "ok")]
        ok = bool(report.get("schedule_as_expected"))
        missing = len(scenario.schedule) - len(events)
        checks["schedule_as_expected"] = {
            "measured": ok,
            "bound": True,
            "key": "verdict.schedule_as_expected",
            "kind": BOUND,
            "passed": ok,
            "reason": f"the schedule did not go as expected: {len(bad)} of {len(scenario.schedule)} events ended "
            "otherwise" + (f", {missing} never reported" if missing > 0 else "") + " (verdict.schedule_as_expected)",
        }
    step = report.get("max_torque_step_at_switch_Nm")
    if report.get("mode_switches") and step is not None:
        checks["max_torque_step_at_switch_Nm"] = _bound_check(
            "torque step at a switch", step, scenario.modes.torque_step_bound_Nm, "modes.torque_step_bound_Nm", "N·m"
        )
    reasons = [c["reason"] for c in checks.values() if not c["passed"]]
    for c in checks.values():
        del c["reason"]  # said once, in `reasons`
    return {"passed": not reasons, "reasons": reasons, "checks": checks}


def exit_code(verdict: dict) -> int:
    """0 passed; 3 a run check failed (the run itself went wrong); else 1."""
    if verdict["passed"]:
        return EXIT_PASSED
    run_failed = any(not c["passed"] and c["kind"] == RUN for c in verdict["checks"].values())
    return EXIT_RUN_FAILED if run_failed else EXIT_FAILED


def verdict_line(report: dict) -> str:
    """The one-line verdict: `PASSED name: ...` or `FAILED name: reason; reason`."""
    v = report["verdict"]
    name = report.get("scenario", "?")
    if v["passed"]:
        return f"PASSED {name}: all {len(v['checks'])} checks within their bounds"
    return f"FAILED {name}: " + "; ".join(v["reasons"])
