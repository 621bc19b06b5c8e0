"""Prints the summary of a run's report.json (scripts/demo.sh's last lines), its
one-line verdict last.

    python -m coord_eval.summary out/two_arm_transport/report.json
"""

from __future__ import annotations

import json
import sys

from coord_eval.verdict import verdict_line


def summary_lines(r: dict, path: str) -> list[str]:
    lines = [
        f"{r['scenario']} ({r['runner']}, {r['n_arms']} arms, dt = {r['dt_s'] * 1e3:g} ms): "
        f"{r['sim_time_s']:.2f} s simulated in {r['wall_time_s']:.2f} s (real-time factor {r['real_time_factor']:.2f})",
        f"  position error     RMS {r['rms_position_error_m'] * 1e3:.4f} mm, "
        f"max {r['max_position_error_m'] * 1e3:.4f} mm",
        f"  orientation error  RMS {r['rms_orientation_error_rad'] * 1e3:.4f} mrad, "
        f"max {r['max_orientation_error_rad'] * 1e3:.4f} mrad",
        f"  squeeze            commanded {r['internal_force_commanded_N']:.3f} N, "
        f"measured {r['internal_force_measured_N']:.3f} N (RMS error {r['internal_force_measured_rms_error_N']:.4f} N)",
        f"  torque saturation  {_percent(r['torque_saturation_fraction'])} of arm-steps; "
        f"missed steps {'unknown' if r['missed_steps'] is None else r['missed_steps']}",
        f"  cycle time         median {r['cycle_time_us']['median']:.0f} us, p99 {r['cycle_time_us']['p99']:.0f} us",
    ]
    for j, unit in (r.get("joint_units") or {}).items():  # a parts-matching object's joints
        scale, shown = 1e3, ("mrad" if unit == "rad" else "mm")
        lines.append(
            f"  joint {j:<12} RMS {r['joint_error_rms'][j] * scale:.4f} {shown}, "
            f"max {r['joint_error_max'][j] * scale:.4f} {shown}; estimate RMS "
            f"{r['estimate_joint_error_rms'][j] * scale:.5f} {shown}"
        )
    if r.get("estimate_samples"):
        lines.append(
            f"  estimate of x      root RMS {r['estimate_rms_position_error_m'] * 1e3:.5f} mm, "
            f"{r['estimate_rms_orientation_error_rad'] * 1e3:.5f} mrad "
            f"(against PyBullet, {r['estimate_samples']} steps)"
        )
    for j, f_I in (r.get("junction_force_commanded_N") or {}).items():  # junctions between parts
        tension = r["junction_tension_fraction"][j]
        lines.append(
            f"  junction {j:<9} along {r['junction_axis'][j]}: commanded {f_I:.3f} N "
            f"({r['junction_squeeze_mode'][j] or 'no squeeze'}), measured min {r['junction_force_min_N'][j]:.3f} N, "
            f"RMS error {r['junction_force_rms_error_N'][j]:.4f} N"
            + ("" if tension is None else f", in tension {tension * 100:.2f} % of the time")
        )
        lines.append(
            f"  {'':<18} shear RMS {r['junction_shear_rms_N'][j]:.4f} N, moment RMS "
            f"{r['junction_moment_rms_Nm'][j]:.4f} N*m; "
            f"prediction RMS error {r['junction_prediction_rms_error_N'][j]:.4f} N"
        )
    if r.get("mode_switches") is not None:
        lines.append(
            f"  mode switches      {len(r['mode_switches'])}; object deviation within 0.5 s after a switch "
            f"max {r['max_object_deviation_at_switch_m'] * 1e3:.4f} mm; torque step at a switch "
            f"max {r['max_torque_step_at_switch_Nm']:.3f} N*m (bound {r['torque_step_bound_Nm']:g})"
        )
        bad = [e for e in r["schedule_events"] if e["success"] != (e["expect"] == "ok")]
        lines.append(
            f"  schedule           {len(r['schedule_events'])} events, "
            + ("all as expected" if r["schedule_as_expected"] else f"NOT as expected: {bad}")
        )
    more = ", junctions.csv, junction.png" if r.get("junction_force_commanded_N") else ""
    lines.append(f"  written: {path}, timeseries.csv, tracking.png{more}")
    if "verdict" in r:
        lines.append(verdict_line(r))
    return lines


def _percent(fraction: float | None) -> str:
    return "unknown %" if fraction is None else f"{fraction * 100:.2f} %"


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m coord_eval.summary REPORT_JSON", file=sys.stderr)
        return 2
    try:
        with open(args[0]) as f:
            report = json.load(f)
    except (OSError, ValueError) as exc:
        print(f"error: cannot read the report {args[0]}: {exc}", file=sys.stderr)
        return 1
    print()
    print("\n".join(summary_lines(report, args[0])))
    return 0


if __name__ == "__main__":
    sys.exit(main())
