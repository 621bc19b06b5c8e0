"""Evaluation of a run against the simulator's own state: time series,
report.json, timeseries.csv and the plots (ROS-free; shared by every runner)."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from coord_common.config import Scenario
from coord_common.distribution import null_space_projector
from coord_eval.verdict import judge


@dataclass
class RunLog:
    """One row per evaluated step. Measured wrenches are aligned with the
    command that produced them (see docs/timing.md)."""

    t: list = field(default_factory=list)
    pos_err: list = field(default_factory=list)  # truth - desired, world (3)
    rot_err: list = field(default_factory=list)  # log(R R_d^T), truth (3)
    wrench_meas: list = field(default_factory=list)  # 6k, on the object, at the grasp origins
    wrench_cmd: list = field(default_factory=list)  # 6k, F_s
    internal_meas: list = field(default_factory=list)  # 6k, Euclidean projection onto null(G)
    internal_cmd: list = field(default_factory=list)  # 6k, F_Ic
    normal_force: list = field(default_factory=list)  # k, measured force along each grasp's z (into the object)
    friction_ratio: list = field(default_factory=list)  # k, |tangential| / normal force measured (NaN if not pushing)
    quasi_static: list = field(default_factory=list)  # desired acceleration ~ 0
    torque_margin: list = field(default_factory=list)  # min over joints of 1 - |tau|/tau_max, when known
    torque_step: list = field(default_factory=list)  # max over arms and joints of |tau_k - tau_k-1|, when known
    joint_pos: list = field(default_factory=list)  # object joint coordinates, truth (one per moving joint)
    joint_des: list = field(default_factory=list)  # their targets x_d(t)
    junction_meas: list = field(default_factory=list)  # per junction [f; m] sensed (junction frame), objects with parts
    junction_pred: list = field(default_factory=list)  # the coordinator's prediction of them under the aligned command
    junction_squeeze: list = field(default_factory=list)  # each junction squeeze's F_Ic size then (N)

    def append(
        self,
        t,
        pos_err,
        rot_err,
        wrench_meas,
        wrench_cmd,
        internal_meas,
        internal_cmd,
        normal_force,
        quasi_static,
        torque_margin=np.nan,
        torque_step=np.nan,
        friction_ratio=None,
        joint_pos=None,
        joint_des=None,
    ) -> None:
        self.t.append(t)
        self.pos_err.append(pos_err)
        self.rot_err.append(rot_err)
        self.wrench_meas.append(wrench_meas)
        self.wrench_cmd.append(wrench_cmd)
        self.internal_meas.append(internal_meas)
        self.internal_cmd.append(internal_cmd)
        self.normal_force.append(normal_force)
        self.quasi_static.append(quasi_static)
        self.torque_margin.append(torque_margin)
        self.torque_step.append(torque_step)
        self.friction_ratio.append(np.full(len(normal_force), np.nan) if friction_ratio is None else friction_ratio)
        self.joint_pos.append(np.zeros(0) if joint_pos is None else joint_pos)
        self.joint_des.append(np.zeros(0) if joint_des is None else joint_des)

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v) for k, v in self.__dict__.items()}


QUASI_STATIC = 1e-3  # m/s, rad/s, m/s^2, rad/s^2 of the desired motion


def evaluate_sample(
    log: RunLog,
    t: float,
    X,
    truth,
    desired,
    W: np.ndarray,
    F_cmd: np.ndarray,
    F_Ic: np.ndarray,
    torque_margin: float = np.nan,
    attached: np.ndarray | None = None,
    torque_step: float = np.nan,
    joint_pos: np.ndarray | None = None,
    joint_des: np.ndarray | None = None,
) -> None:
    """One row: `truth` is the object model already updated to the simulator's
    state X; `desired` the trajectory sample at t; W the measured and F_cmd the
    commanded contact wrenches (6k, on the object, grasp origins, world axes).
    `attached` (k bools) restricts null(G) to the grasps that hold the object.
    `joint_pos`, `joint_des`: a parts-matching object's joint coordinates, truth and target."""
    G = truth.grasp_map()
    if attached is not None and not np.all(attached):
        cols = np.repeat(np.asarray(attached, dtype=bool), 6)
        P = np.zeros((G.shape[1], G.shape[1]))
        if cols.any():
            P[np.ix_(cols, cols)] = null_space_projector(G[:, cols])
    else:
        P = null_space_projector(G)
    axes = [g.rotation[:, 2] for g in truth.grasp_poses()]
    normals = np.array([W[6 * i : 6 * i + 3] @ z for i, z in enumerate(axes)])
    tangential = np.array([np.linalg.norm(W[6 * i : 6 * i + 3] - normals[i] * z) for i, z in enumerate(axes)])
    with np.errstate(invalid="ignore", divide="ignore"):
        friction = np.where(normals > 1e-3, tangential / normals, np.nan)
    # Quasi-static: the desired motion at rest (a mid-segment zero of the acceleration
    # is not: the load is changing fastest there).
    quasi = bool(
        max(
            np.linalg.norm(desired.acceleration),
            np.linalg.norm(desired.angular_acceleration),
            np.linalg.norm(desired.velocity),
            np.linalg.norm(desired.angular_velocity),
        )
        < QUASI_STATIC
    )
    log.append(
        t,
        X.translation - desired.position,
        pin.log3(X.rotation @ desired.rotation.T),
        W,
        F_cmd,
        P @ W,
        F_Ic,
        normals,
        quasi,
        torque_margin,
        torque_step,
        friction,
        joint_pos,
        joint_des,
    )


def load_shares(F: np.ndarray, k: int, up: np.ndarray) -> np.ndarray:
    """Each arm's share of the load: its contact force along `up` (against
    gravity) over the sum of all (rows: samples; columns: arms)."""
    lifts = np.stack([F[:, 6 * i : 6 * i + 3] @ up for i in range(k)], axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):  # nothing lifted (before a grasp): NaN
        return lifts / lifts.sum(axis=1, keepdims=True)


def squeeze_magnitude(F_I: np.ndarray, k: int) -> np.ndarray:
    """Per-sample size of an internal force: half the sum of the contact force
    norms (for two grasps, the squeeze in N)."""
    return 0.5 * sum(np.linalg.norm(F_I[:, 6 * i : 6 * i + 3], axis=1) for i in range(k))


def summarize(
    scenario: Scenario,
    log: RunLog,
    runner: str,
    wall_time_s: float,
    saturated_steps: int | None,
    missed_steps: int | None,
    cycle_us: dict,
    extra: dict | None = None,
) -> dict:
    A = log.arrays()
    k = len(scenario.arms)
    n = len(A["t"])
    if n == 0:
        raise RuntimeError("no samples were recorded")
    ep = np.linalg.norm(A["pos_err"], axis=1)
    er = np.linalg.norm(A["rot_err"], axis=1)
    err_int = A["internal_meas"] - A["internal_cmd"]
    sim_time = float(A["t"][-1])
    up = -scenario.gravity / np.linalg.norm(scenario.gravity)
    # The first steps are left out: the constraint solver settles there (seen: 0.011 at t = dt).
    qs = A["quasi_static"].astype(bool) & (A["t"] > 10 * scenario.dt)
    # Only where the arms carry the object (not resting on a table, not between grasps).
    weight = scenario.object.total_mass * np.linalg.norm(scenario.gravity)
    for key in ("wrench_cmd", "wrench_meas"):
        qs &= sum(A[key][:, 6 * i : 6 * i + 3] @ up for i in range(k)) > 0.5 * weight
    if qs.any():
        share_cmd = load_shares(A["wrench_cmd"][qs], k, up)
        share_meas = load_shares(A["wrench_meas"][qs], k, up)
        shares = {
            "load_share_commanded": share_cmd.mean(axis=0).tolist(),
            "load_share_measured": share_meas.mean(axis=0).tolist(),
            "load_share_error_max": float(np.abs(share_meas - share_cmd).max()),
        }
    else:
        shares = {"load_share_commanded": None, "load_share_measured": None, "load_share_error_max": None}
    margin = A["torque_margin"]
    report = {
        "scenario": scenario.name,
        "runner": runner,
        "n_arms": k,
        "dt_s": scenario.dt,
        "sim_time_s": sim_time,
        "wall_time_s": wall_time_s,
        "real_time_factor": sim_time / wall_time_s if wall_time_s > 0 else 0.0,
        "rms_position_error_m": float(np.sqrt(np.mean(ep**2))),
        "max_position_error_m": float(ep.max()),
        "rms_orientation_error_rad": float(np.sqrt(np.mean(er**2))),
        "max_orientation_error_rad": float(er.max()),
        "internal_force_commanded_N": float(np.mean(squeeze_magnitude(A["internal_cmd"], k))),
        "internal_force_measured_N": float(np.mean(squeeze_magnitude(A["internal_meas"], k))),
        "internal_force_measured_rms_error_N": float(np.sqrt(np.mean(np.sum(err_int**2, axis=1)))),
        # None: the bridge's counters are lost (it did not finish); the verdict fails on that.
        "torque_saturation_fraction": None if saturated_steps is None else float(saturated_steps / max(1, n * k)),
        "missed_steps": None if missed_steps is None else int(missed_steps),
        "cycle_time_us": cycle_us,
        "object_mass_scale": scenario.controller.object_mass_scale,
        "distribution_method": scenario.distribution.method,
        "distribution_weights": scenario.distribution.weights,
        **shares,
        "internal_force_measured_rms_N": float(np.sqrt(np.mean(np.sum(err_int**2, axis=1)))),
        # Every grasp's measured wrench against its command (6k, N and N*m).
        "grasp_wrench_rms_error_N": float(np.sqrt(np.mean(np.sum((A["wrench_meas"] - A["wrench_cmd"]) ** 2, axis=1)))),
        "grasp_normal_force_min_N": float(A["normal_force"].min()),
        "grasp_friction_ratio_max": (
            float(np.nanmax(A["friction_ratio"])) if np.isfinite(A["friction_ratio"]).any() else None
        ),
        "friction_mu": scenario.distribution.friction_mu,
        "torque_limit_margin_min": float(np.nanmin(margin)) if np.isfinite(margin).any() else None,
        "samples": n,
    }
    if scenario.object.tree.junction_names and len(A["junction_meas"]) == n:
        at_rest = A["quasi_static"].astype(bool) & (A["t"] > 10 * scenario.dt)
        report.update(junction_metrics(scenario, A, at_rest))
    names = scenario.object.joint_names
    if names:  # per object joint, in its own unit (rad or m)
        ej = A["joint_pos"] - A["joint_des"]
        report["joint_error_rms"] = {j: float(np.sqrt(np.mean(ej[:, i] ** 2))) for i, j in enumerate(names)}
        report["joint_error_max"] = {j: float(np.abs(ej[:, i]).max()) for i, j in enumerate(names)}
        report["joint_units"] = dict(zip(names, joint_units(scenario)))
    report.update(extra or {})
    return report


def junction_squeezes(scenario: Scenario) -> list:
    """The scenario's squeezes at junctions, in order."""
    return [s for s in scenario.controller.squeeze if s.junction is not None]


def junction_axes(scenario: Scenario) -> dict[str, np.ndarray]:
    """Each junction's squeeze axis (unit, junction axes): its squeeze's, else the joint's own
    (z for a fixed joint)."""
    tree = scenario.object.tree
    out = {j: tree.parts[p].joint.unit_axis for j, p in tree.junction_part.items()}
    for s in junction_squeezes(scenario):
        if s.axis is not None:
            out[s.junction] = np.asarray(s.axis, dtype=float) / np.linalg.norm(s.axis)
    return out


def junction_metrics(scenario: Scenario, A: dict, at_rest: np.ndarray) -> dict:
    """Per junction, from the sensed wrenches: the compression along its axis against the
    commanded squeeze f_I (0 without one), its minimum, the fraction of samples in tension
    (compression < 0; null without a squeeze), the RMS of the other components (the force across the axis, and the
    moment), also split into the samples at rest and in motion, and the prediction's error."""
    names = scenario.object.tree.junction_names
    W, Wp = np.asarray(A["junction_meas"]), np.asarray(A["junction_pred"])
    axes = junction_axes(scenario)
    commanded = {s.junction: s.force for s in junction_squeezes(scenario)}
    modes = {s.junction: s.mode for s in junction_squeezes(scenario)}

    def rms(x: np.ndarray) -> float | None:
        return float(np.sqrt(np.mean(x**2))) if x.size else None

    out: dict[str, dict] = {k: {} for k in JUNCTION_KEYS}
    for r, j in enumerate(names):
        u, f_I = axes[j], commanded.get(j, 0.0)
        f, m = W[:, r, :3], W[:, r, 3:]
        s = f @ u
        shear = np.linalg.norm(f - s[:, None] * u, axis=1)
        moment = np.linalg.norm(m, axis=1)
        ok = np.all(np.isfinite(Wp[:, r]), axis=1)
        values = {
            "junction_axis": u.tolist(),
            "junction_squeeze_mode": modes.get(j),
            "junction_force_commanded_N": f_I,
            "junction_force_min_N": float(s.min()),
            "junction_force_max_N": float(s.max()),
            "junction_force_rms_error_N": rms(s - f_I),
            # Tension: losing a commanded squeeze; without one the axis force only wavers about 0.
            "junction_tension_fraction": float(np.mean(s < 0.0)) if j in commanded else None,
            "junction_shear_rms_N": rms(shear),
            "junction_moment_rms_Nm": rms(moment),
            "junction_shear_rms_at_rest_N": rms(shear[at_rest]),
            "junction_moment_rms_at_rest_Nm": rms(moment[at_rest]),
            "junction_shear_rms_in_motion_N": rms(shear[~at_rest]),
            "junction_moment_rms_in_motion_Nm": rms(moment[~at_rest]),
            "junction_prediction_rms_error_N": rms(np.linalg.norm(f[ok] - Wp[ok, r, :3], axis=1)),
            "junction_prediction_rms_error_Nm": rms(np.linalg.norm(m[ok] - Wp[ok, r, 3:], axis=1)),
        }
        for k, v in values.items():
            out[k][j] = v
    return out


JUNCTION_KEYS = (
    "junction_axis",
    "junction_squeeze_mode",
    "junction_force_commanded_N",
    "junction_force_min_N",
    "junction_force_max_N",
    "junction_force_rms_error_N",
    "junction_tension_fraction",
    "junction_shear_rms_N",
    "junction_moment_rms_Nm",
    "junction_shear_rms_at_rest_N",
    "junction_moment_rms_at_rest_Nm",
    "junction_shear_rms_in_motion_N",
    "junction_moment_rms_in_motion_Nm",
    "junction_prediction_rms_error_N",
    "junction_prediction_rms_error_Nm",
)


def joint_units(scenario: Scenario) -> list[str]:
    return [j.unit for j in scenario.object.tree.joints]


def estimate_metrics(scenario: Scenario, rows: list[tuple[float, np.ndarray, np.ndarray]]) -> dict:
    """The coordinator's estimate of x and xd against the simulator's, per stamp:
    rows of (t, x error, xd error), each world-axes [position, orientation, joints]."""
    names = scenario.object.joint_names
    if not rows:
        return {"estimate_samples": 0}
    ex = np.array([r[1] for r in rows])
    ev = np.array([r[2] for r in rows])
    ep, er = np.linalg.norm(ex[:, :3], axis=1), np.linalg.norm(ex[:, 3:6], axis=1)
    return {
        "estimate_samples": len(rows),
        "estimate_rms_position_error_m": float(np.sqrt(np.mean(ep**2))),
        "estimate_rms_orientation_error_rad": float(np.sqrt(np.mean(er**2))),
        "estimate_joint_error_rms": {j: float(np.sqrt(np.mean(ex[:, 6 + i] ** 2))) for i, j in enumerate(names)},
        "estimate_rms_velocity_error_m_s": float(np.sqrt(np.mean(np.sum(ev[:, :3] ** 2, axis=1)))),
        "estimate_rms_angular_velocity_error_rad_s": float(np.sqrt(np.mean(np.sum(ev[:, 3:6] ** 2, axis=1)))),
        "estimate_joint_rate_error_rms": {j: float(np.sqrt(np.mean(ev[:, 6 + i] ** 2))) for i, j in enumerate(names)},
    }


def switch_metrics(log: RunLog, switches: list[dict], window_s: float, settle_s: float, bound_Nm: float) -> dict:
    """Mode-switch figures from the truth: the largest object deviation from its
    path (position error norm) within `window_s` after each switch, and the
    largest one-step torque change of any joint from each switch until its ramp
    has run (`settle_s`) -- what docs/modes.md bounds by `bound_Nm`."""
    A = log.arrays()
    t = A["t"]
    ep = np.linalg.norm(A["pos_err"], axis=1) if len(t) else np.zeros(0)
    steps = A["torque_step"]
    dev, jump = [], []
    for sw in switches:
        w = (t >= sw["time"]) & (t <= sw["time"] + window_s)
        dev.append(float(ep[w].max()) if w.any() else None)
        w2 = (t >= sw["time"] - 0.002) & (t <= sw["time"] + settle_s)
        ok = w2 & np.isfinite(steps)
        jump.append(float(steps[ok].max()) if ok.any() else None)
        sw["object_deviation_m"], sw["max_torque_step_Nm"] = dev[-1], jump[-1]
    outside = np.isfinite(steps) & (t > 0.01)  # not the first command after start
    for sw in switches:
        outside &= ~((t >= sw["time"] - 0.002) & (t <= sw["time"] + settle_s))
    devs = [d for d in dev if d is not None]
    jumps = [j for j in jump if j is not None]
    return {
        "mode_switches": switches,
        "max_object_deviation_at_switch_m": max(devs) if devs else None,
        "max_torque_step_at_switch_Nm": max(jumps) if jumps else None,
        "torque_step_bound_Nm": bound_Nm,
        "torque_step_within_bound": bool(max(jumps) <= bound_Nm) if jumps else None,
        "max_torque_step_between_switches_Nm": float(steps[outside].max()) if outside.any() else None,
    }


def fault_figures(scenario: Scenario, sim: dict) -> dict:
    """The torque slew limit and what it cut, per arm, in the bridge (as the driver: what
    it applied) and in each arm module (what it commanded); and each arm module's grasp
    holds (the coordinator's commands stopped). `sim["arm_modules"]`: per arm
    {slew_limited_steps, grasp_holds, grasp_hold_steps, grasp_hold_last}, None where
    unknown (an arm module that left no counters)."""
    names = scenario.arm_names
    ages = sim.get("command_age_steps") or {}
    arms = sim.get("arm_modules") or {}

    def arm(a: str) -> dict:
        return arms.get(a) or {}

    return {
        "torque_slew_Nm": scenario.fault_response.torque_slew_Nm,
        "slew_limited_steps": {
            "bridge": {a: (ages.get(a) or {}).get("slew_limited_steps") for a in names},
            "arm_modules": {a: arm(a).get("slew_limited_steps") for a in names},
        },
        "grasp_holds": {
            a: {
                "holds": arm(a).get("grasp_holds"),
                "steps": arm(a).get("grasp_hold_steps"),
                "last": arm(a).get("grasp_hold_last"),
            }
            for a in names
        },
    }


def build_report(
    scenario: Scenario,
    evaluator,
    runner: str,
    sim: dict,
    switches: list[dict] | None = None,
    events: list[dict] | None = None,
    recording: dict | None = None,
    steps_expected: int | None = None,
    failures: list[str] | tuple[str, ...] = (),
) -> dict:
    """report.json of a run: `evaluator` (coord_eval.evaluator.Evaluator) holds the
    evaluated steps; `sim` the simulator's counters (wall_time_s, steps,
    missed_steps, cycle_median_us, cycle_p99_us, rejected_commands and the cell's
    actuation summary); `switches` the arms' mode changes; `events` the outcomes of
    the scenario's schedule; `recording` what the nodes recorded (the graph).
    Last comes the verdict (coord_eval.verdict): `steps_expected` the steps the
    runner meant to run (default the whole duration), `failures` what it saw go
    wrong outside the report (a node that died)."""
    report = summarize(
        scenario,
        evaluator.log,
        runner,
        sim["wall_time_s"],
        sim["saturated_steps"],
        sim["missed_steps"],
        {"median": sim["cycle_median_us"], "p99": sim["cycle_p99_us"]},
        {
            "rejected_commands": sim["rejected_commands"],
            "steps": sim["steps"],
            "torque_limit_margin_min": sim["torque_limit_margin_min"],
            "joint_torque_rms_Nm": sim.get("joint_torque_rms_Nm"),
            "joint_torque_peak_fraction": sim.get("joint_torque_peak_fraction"),
            "command_age_steps": sim.get("command_age_steps"),
            "long_waits": sim.get("long_waits"),
        },
    )
    steps = evaluator.log.arrays()["torque_step"]
    t = evaluator.log.arrays()["t"]
    after_start = np.isfinite(steps) & (t > 0.01)  # not the first commands, from rest
    # The largest one-step change of any joint's commanded torque over the run.
    report["max_torque_step_Nm"] = float(steps[after_start].max()) if after_start.any() else None
    report.update(fault_figures(scenario, sim))
    if scenario.object.joint_names:
        report.update(estimate_metrics(scenario, evaluator.estimate_rows))
    if scenario.schedule:
        modes = scenario.modes
        report.update(
            switch_metrics(
                evaluator.log,
                list(switches or []),
                window_s=0.5,
                settle_s=modes.transition_s + 0.1,
                bound_Nm=modes.torque_step_bound_Nm,
            )
        )
        events = list(events or [])
        report["group_history"] = evaluator.group_history()
        report["schedule_events"] = events
        report["schedule_as_expected"] = all(e["success"] == (e["expect"] == "ok") for e in events) and len(
            events
        ) == len(scenario.schedule)
    if recording is not None:
        report["recording"] = recording
    report["verdict"] = judge(scenario, report, steps_expected, failures)
    return report


def write_outputs(out_dir: str, log: RunLog, report: dict, scenario: Scenario) -> None:
    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, "report.json"), "w") as f:
        json.dump(report, f, indent=2)
    A = log.arrays()
    names = scenario.arm_names
    cols = ["t", "ex", "ey", "ez", "erx", "ery", "erz"]
    for a in names:
        cols += [f"{a}_{s}_{c}" for s in ("meas", "cmd") for c in ("fx", "fy", "fz", "mx", "my", "mz")]
    cols += ["squeeze_meas", "squeeze_cmd"]
    k = len(names)
    rows = [A["t"][:, None], A["pos_err"], A["rot_err"]]
    for i in range(k):
        rows += [A["wrench_meas"][:, 6 * i : 6 * i + 6], A["wrench_cmd"][:, 6 * i : 6 * i + 6]]
    rows += [squeeze_magnitude(A["internal_meas"], k)[:, None], squeeze_magnitude(A["internal_cmd"], k)[:, None]]
    for i, j in enumerate(scenario.object.joint_names):  # object joints: truth and target
        cols += [f"{j}_q", f"{j}_q_des"]
        rows += [A["joint_pos"][:, i : i + 1], A["joint_des"][:, i : i + 1]]
    np.savetxt(
        os.path.join(out_dir, "timeseries.csv"), np.hstack(rows), delimiter=",", header=",".join(cols), comments=""
    )
    plot_tracking(os.path.join(out_dir, "tracking.png"), A, scenario, report)
    plot_distribution(os.path.join(out_dir, "distribution.png"), A, scenario)
    if scenario.object.tree.junction_names and len(A["junction_meas"]) == len(A["t"]):
        write_junctions(out_dir, A, scenario)


def write_junctions(out_dir: str, A: dict, scenario: Scenario) -> None:
    """junctions.csv (per junction the sensed and the predicted wrench, the compression along
    its axis, and each junction squeeze's F_Ic size) and junction.png. Kept apart from
    timeseries.csv, whose columns stay as they were."""
    names = scenario.object.tree.junction_names
    axes = junction_axes(scenario)
    W, Wp = np.asarray(A["junction_meas"]), np.asarray(A["junction_pred"])
    comps = ("fx", "fy", "fz", "mx", "my", "mz")
    cols, rows = ["t"], [A["t"][:, None]]
    for r, j in enumerate(names):
        cols += [f"{j}_meas_{c}" for c in comps] + [f"{j}_pred_{c}" for c in comps] + [f"{j}_compression"]
        rows += [W[:, r], Wp[:, r], (W[:, r, :3] @ axes[j])[:, None]]
    for i, s in enumerate(junction_squeezes(scenario)):
        cols.append(f"squeeze{i}_{s.junction}_command")
        rows.append(np.asarray(A["junction_squeeze"])[:, i : i + 1])
    np.savetxt(
        os.path.join(out_dir, "junctions.csv"), np.hstack(rows), delimiter=",", header=",".join(cols), comments=""
    )
    plot_junctions(os.path.join(out_dir, "junction.png"), A, scenario)


def plot_junctions(path: str, A: dict, scenario: Scenario) -> None:
    """Per junction: the sensed compression along its axis against the commanded squeeze and
    the prediction (tension shaded), and the force across the axis and the moment."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = scenario.object.tree.junction_names
    axes = junction_axes(scenario)
    commanded = {s.junction: s for s in junction_squeezes(scenario)}
    W, Wp = np.asarray(A["junction_meas"]), np.asarray(A["junction_pred"])
    t = A["t"]
    fig, ax = plt.subplots(2 * len(names), 1, figsize=(10, 5.0 * len(names)), sharex=True)
    for r, j in enumerate(names):
        u = axes[j]
        s = W[:, r, :3] @ u
        top, bottom = ax[2 * r], ax[2 * r + 1]
        top.plot(t, s, label="compression, measured")
        top.plot(t, Wp[:, r, :3] @ u, ":", label="predicted (coordinator)")
        sq = commanded.get(j)
        f_I = 0.0 if sq is None else sq.force
        top.axhline(f_I, color="k", ls="--", lw=1.0, label=f"commanded f_I = {f_I:g} N")
        top.fill_between(t, s, 0.0, where=s < 0.0, color="r", alpha=0.3, label="tension")
        mode = "no squeeze" if sq is None else f"mode {sq.mode}"
        top.set_ylabel(f"{j}: along {np.round(u, 3).tolist()} [N]")
        top.set_title(f"{scenario.name}: junction {j} ({mode}; {scenario.distribution.method}, "
                      f"P from {scenario.distribution.weights})")
        f = W[:, r, :3]
        bottom.plot(t, np.linalg.norm(f - (f @ u)[:, None] * u, axis=1), label="shear (across the axis) [N]")
        bottom.plot(t, np.linalg.norm(W[:, r, 3:], axis=1), label="moment [N·m]")
        bottom.set_ylabel(f"{j}: other components")
    for x in ax:
        x.grid(True, alpha=0.3)
        x.legend(loc="upper right", fontsize=7, ncol=2)
    ax[-1].set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_distribution(path: str, A: dict, scenario: Scenario) -> None:
    """Load share per arm against time (measured, commanded), and the internal
    force (Euclidean projection onto null(G)), measured against commanded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = scenario.arm_names
    k = len(names)
    up = -scenario.gravity / np.linalg.norm(scenario.gravity)
    t = A["t"]
    share_m = load_shares(A["wrench_meas"], k, up)
    share_c = load_shares(A["wrench_cmd"], k, up)
    fig, ax = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for i, a in enumerate(names):
        line = ax[0].plot(t, share_m[:, i], label=f"{a} measured")[0]
        ax[0].plot(t, share_c[:, i], "--", color=line.get_color(), label=f"{a} commanded")
    ax[0].set_ylabel("load share")
    ax[0].set_title(f"{scenario.name}: P from {scenario.distribution.weights}, {scenario.distribution.method}")
    ax[1].plot(t, squeeze_magnitude(A["internal_meas"], k), label="internal force, measured")
    ax[1].plot(t, squeeze_magnitude(A["internal_cmd"], k), "--", label="F_Ic, commanded")
    ax[1].set_ylabel("internal force [N]")
    ax[1].set_xlabel("time [s]")
    for x in ax:
        x.grid(True, alpha=0.3)
        x.legend(loc="upper right", fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_tracking(path: str, A: dict, scenario: Scenario, report: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = scenario.arm_names
    k = len(names)
    joints = scenario.object.joint_names
    extra = 1 if joints else 0
    fig, ax = plt.subplots(2 + extra + k, 1, figsize=(10, 3.0 * (2 + extra + k)), sharex=True)
    t = A["t"]
    for j, c in enumerate("xyz"):
        ax[0].plot(t, A["pos_err"][:, j] * 1e3, label=f"e_{c}")
    ax[0].set_ylabel("position error [mm]")
    ax[0].set_title(
        f"{scenario.name} ({report['runner']}): RMS {report['rms_position_error_m'] * 1e3:.4f} mm, "
        f"{report['rms_orientation_error_rad'] * 1e3:.4f} mrad; vs PyBullet truth"
    )
    for j, c in enumerate("xyz"):
        ax[1].plot(t, A["rot_err"][:, j] * 1e3, label=f"e_r{c}")
    ax[1].set_ylabel("orientation error [mrad]")
    for sw in report.get("mode_switches") or []:
        for x in ax[:2]:
            x.axvline(sw["time"], color="k", alpha=0.25, lw=0.8)
        ax[0].annotate(
            f"{sw['arm']}: {sw['to']}",
            (sw["time"], 1.0),
            xycoords=("data", "axes fraction"),
            rotation=90,
            fontsize=6,
            va="top",
            ha="right",
        )
    if joints:  # the joint coordinates against their targets: degrees and millimetres
        for i, (j, unit) in enumerate(zip(joints, joint_units(scenario))):
            scale, shown = (180.0 / np.pi, "deg") if unit == "rad" else (1e3, "mm")
            rms = report.get("joint_error_rms", {}).get(j, float("nan")) * scale
            line = ax[2].plot(t, A["joint_pos"][:, i] * scale, label=f"{j} [{shown}] (RMS error {rms:.3g})")[0]
            ax[2].plot(t, A["joint_des"][:, i] * scale, "--", color=line.get_color(), label=f"{j} target")
        ax[2].set_ylabel("object joints [deg, mm]")
    for i, a in enumerate(names):
        r = 2 + extra + i
        for j, c in enumerate("xyz"):
            line = ax[r].plot(t, A["wrench_meas"][:, 6 * i + j], label=f"f_{c} measured")[0]
            ax[r].plot(t, A["wrench_cmd"][:, 6 * i + j], "--", color=line.get_color(), label=f"f_{c} commanded")
        ax[r].set_ylabel(f"{a} grasp force [N]")
    for x in ax:
        x.grid(True, alpha=0.3)
        x.legend(loc="upper right", fontsize=7, ncol=3)
    ax[-1].set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
