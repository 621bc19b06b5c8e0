"""Closed loop without middleware: coordinator law + arm laws driving PyBullet
directly from Python, one process, no delay. The reference the ROS 2 graph is
compared with, and the check that the control core is right.

    python -m coord_sim_bridge.direct_run config/scenarios/two_arm_transport.yaml --out out/direct
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from coord_arm_module.arm_law import PostureGains, arm_torque
from coord_common.arm_model import ArmModel
from coord_common.cell import initial_joint_positions
from coord_common.config import ConfigError, Scenario, load_scenario
from coord_common.distribution import null_space_projector
from coord_common.object_model import ObjectModel, estimate_root_state, root_configuration, root_velocity_from_world
from coord_coordinator.coordinator_law import coordinator_from_scenario
from coord_sim_bridge.sim import PyBulletCell


@dataclass
class RunLog:
    """Time series of one run, evaluated against the simulator's own state."""

    t: list = field(default_factory=list)
    pos_err: list = field(default_factory=list)  # truth - desired, world (3)
    rot_err: list = field(default_factory=list)  # log(R R_d^T) truth (3)
    wrench_meas: list = field(default_factory=list)  # 6k, on the object
    wrench_cmd: list = field(default_factory=list)  # 6k, F_s
    internal_meas: list = field(default_factory=list)  # 6k, projection onto null(G)
    internal_cmd: list = field(default_factory=list)  # 6k, F_Ic
    tau: list = field(default_factory=list)
    saturated: list = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v) for k, v in self.__dict__.items()}


def run(
    scenario: Scenario, duration: float | None = None, progress: bool = False, initial_offset: np.ndarray | None = None
) -> tuple[RunLog, dict]:
    """Run the scenario; `initial_offset` (6: position, rotation vector) moves the
    desired trajectory's start away from the object, to watch the error decay."""
    names = scenario.arm_names
    arms = {a: ArmModel(scenario.arms[a], scenario.gravity) for a in names}
    q0 = {a: initial_joint_positions(scenario, a, arms[a]) for a in names}
    ctrl = scenario.controller
    postures = {a: PostureGains(q0[a].copy(), ctrl.posture_kp, ctrl.posture_kv, ctrl.damping) for a in names}
    coord = coordinator_from_scenario(scenario)
    if initial_offset is not None:
        tr = coord.trajectory
        tr.positions = [pp + initial_offset[:3] for pp in tr.positions]
        tr.rotations = [pin.exp3(initial_offset[3:]) @ R for R in tr.rotations]
    truth = ObjectModel.from_spec(
        type(scenario.object)(
            scenario.object.mass,
            scenario.object.size,
            scenario.object.com,
            scenario.object.inertia,
            scenario.object.initial_pose,
            {scenario.arms[a].grasp: scenario.object.grasps[scenario.arms[a].grasp] for a in names},
        ),
        scenario.gravity,
    )
    placements = coord.model.grasp_placements()
    cell = PyBulletCell(scenario, q0, gui=scenario.sim.gui)
    for a in names:
        cell.attach(a)
    log = RunLog()
    T = scenario.duration if duration is None else duration
    n_steps = int(round(T / scenario.dt))
    wall0 = time.perf_counter()
    cycle = []
    try:
        for k in range(n_steps):
            t = k * scenario.dt
            c0 = time.perf_counter()
            for a in names:
                q, v, _ = cell.joint_state(a)
                arms[a].update(q, v)
            q_o, v_o = estimate_root_state(
                [arms[a].tool_pose for a in names], [arms[a].tool_twist for a in names], placements
            )
            out = coord.compute(t, q_o, v_o)
            taus, saturated = [], False
            for i, a in enumerate(names):
                tau = arm_torque(arms[a], out.psi[6 * i : 6 * i + 6], out.f_s[6 * i : 6 * i + 6], postures[a])
                saturated |= cell.apply_torques(a, tau)
                taus.append(cell.arms[a]["applied"])
            cycle.append(time.perf_counter() - c0)
            cell.step()
            # Evaluate against the simulator's state after the step.
            X, tw = cell.object_state()
            d = coord.trajectory.sample(t + scenario.dt)
            truth.update(
                root_configuration(X.translation, X.rotation), root_velocity_from_world(X.rotation, tw[:3], tw[3:])
            )
            P_null = null_space_projector(truth.grasp_map())
            W = np.concatenate([cell.grasp_wrench(a) for a in names])
            log.t.append(t + scenario.dt)
            log.pos_err.append(X.translation - d.position)
            log.rot_err.append(pin.log3(X.rotation @ d.rotation.T))
            log.wrench_meas.append(W)
            log.wrench_cmd.append(out.f_s)
            log.internal_meas.append(P_null @ W)
            log.internal_cmd.append(out.f_internal)
            log.tau.append(np.concatenate(taus))
            log.saturated.append(saturated)
            if progress and (k + 1) % max(1, n_steps // 10) == 0:
                e = np.linalg.norm(log.pos_err[-1])
                print(f"  t = {t + scenario.dt:6.2f} s  |e_p| = {e * 1e3:8.4f} mm", file=sys.stderr, flush=True)
    finally:
        sat_steps = {a: cell.arms[a]["saturated_steps"] for a in names}
        cell.close()
    wall = time.perf_counter() - wall0
    report = summarize(scenario, log, wall, sat_steps, np.asarray(cycle))
    return log, report


def squeeze_magnitude(F_I: np.ndarray, k: int) -> np.ndarray:
    """Per-sample size of an internal force: half the sum of the contact force norms
    (for two grasps, the squeeze in N)."""
    return 0.5 * sum(np.linalg.norm(F_I[:, 6 * i : 6 * i + 3], axis=1) for i in range(k))


def summarize(scenario: Scenario, log: RunLog, wall: float, sat_steps: dict, cycle: np.ndarray) -> dict:
    A = log.arrays()
    k = len(scenario.arms)
    ep = np.linalg.norm(A["pos_err"], axis=1)
    er = np.linalg.norm(A["rot_err"], axis=1)
    err_int = A["internal_meas"] - A["internal_cmd"]
    n = len(A["t"])
    return {
        "scenario": scenario.name,
        "runner": "direct",
        "n_arms": k,
        "dt_s": scenario.dt,
        "sim_time_s": float(A["t"][-1]) if n else 0.0,
        "wall_time_s": wall,
        "real_time_factor": (float(A["t"][-1]) / wall) if n and wall > 0 else 0.0,
        "rms_position_error_m": float(np.sqrt(np.mean(ep**2))),
        "max_position_error_m": float(ep.max()),
        "rms_orientation_error_rad": float(np.sqrt(np.mean(er**2))),
        "max_orientation_error_rad": float(er.max()),
        "internal_force_commanded_N": float(np.mean(squeeze_magnitude(A["internal_cmd"], k))),
        "internal_force_measured_N": float(np.mean(squeeze_magnitude(A["internal_meas"], k))),
        "internal_force_measured_rms_error_N": float(np.sqrt(np.mean(np.sum(err_int**2, axis=1)))),
        "torque_saturation_fraction": float(sum(sat_steps.values()) / max(1, n * k)),
        "missed_steps": 0,
        "cycle_time_us": {"median": float(np.median(cycle) * 1e6), "p99": float(np.percentile(cycle, 99) * 1e6)},
    }


def write_outputs(out_dir: str, log: RunLog, report: dict, scenario: Scenario) -> None:
    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, "report.json"), "w") as f:
        json.dump(report, f, indent=2)
    A = log.arrays()
    names = scenario.arm_names
    cols = ["t", "ex", "ey", "ez", "erx", "ery", "erz"]
    for a in names:
        cols += [f"{a}_{s}_{c}" for s in ("meas", "cmd") for c in ("fx", "fy", "fz", "mx", "my", "mz")]
    rows = [A["t"][:, None], A["pos_err"], A["rot_err"]]
    for i in range(len(names)):
        rows += [A["wrench_meas"][:, 6 * i : 6 * i + 6], A["wrench_cmd"][:, 6 * i : 6 * i + 6]]
    np.savetxt(
        os.path.join(out_dir, "timeseries.csv"), np.hstack(rows), delimiter=",", header=",".join(cols), comments=""
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenario")
    ap.add_argument("--out", default=None, help="output folder (default out/<scenario>/direct)")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--duration", type=float, default=None)
    args = ap.parse_args(argv)
    try:
        scenario = load_scenario(args.scenario, args.overrides)
    except ConfigError as exc:
        print(f"error: bad scenario: {exc}", file=sys.stderr)
        return 2
    out_dir = args.out or os.path.join("out", scenario.name, "direct")
    print(
        f"running {scenario.name} ({len(scenario.arms)} arms, dt = {scenario.dt * 1e3:g} ms) without middleware",
        file=sys.stderr,
    )
    log, report = run(scenario, args.duration, progress=True)
    write_outputs(out_dir, log, report, scenario)
    print(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
