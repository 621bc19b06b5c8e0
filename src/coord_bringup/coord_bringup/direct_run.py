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

import numpy as np

from coord_arm_module.arm_law import PostureGains, arm_torques
from coord_common.arm_model import ArmModel
from coord_common.cell import initial_joint_positions
from coord_common.config import ConfigError, Scenario, load_scenario
from coord_common.distribution import capacity_alpha
from coord_common.object_model import ObjectModel, root_configuration, root_velocity_from_world
from coord_coordinator.coordinator import CoordinatorCore
from coord_sim_bridge.report import RunLog, evaluate_sample, summarize, write_outputs
from coord_sim_bridge.sim import PyBulletCell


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
    core = CoordinatorCore(scenario)
    coord = core.law
    if initial_offset is not None:
        coord.trajectory = coord.trajectory.moved(np.asarray(initial_offset, dtype=float))
    truth = ObjectModel.for_arms(scenario, names)
    capacity_every = max(1, int(round(scenario.distribution.capacity_period_s / scenario.dt)))
    tau_m = {a: np.zeros(arms[a].n) for a in names}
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
                core.on_joint_state(a, q, v)
            if k % capacity_every == 0:  # the arms' capacities (32), from the last step's tau_im
                for a in names:
                    core.on_capacity(a, capacity_alpha(arms[a].J, tau_m[a], arms[a].torque_limits))
            ns = k * int(round(scenario.dt * 1e9))
            for a in names:
                out = core.on_contact(a, ns, arms[a].tool_pose, arms[a].tool_twist)
            for i, a in enumerate(names):
                tau, tau_m[a] = arm_torques(
                    arms[a], out.psi[6 * i : 6 * i + 6], out.f_s[6 * i : 6 * i + 6], postures[a]
                )
                cell.apply_torques(a, tau)
            cycle.append(time.perf_counter() - c0)
            cell.step()
            # Evaluate against the simulator's state after the step.
            X, tw = cell.object_state()
            d = coord.trajectory.sample(t + scenario.dt)
            truth.update(
                root_configuration(X.translation, X.rotation), root_velocity_from_world(X.rotation, tw[:3], tw[3:])
            )
            W = np.concatenate([cell.grasp_wrench(a) for a in names])
            margin = cell.torque_margin()
            evaluate_sample(log, t + scenario.dt, X, truth, d, W, out.f_s, out.f_internal, margin)
            if progress and (k + 1) % max(1, n_steps // 10) == 0:
                e = np.linalg.norm(log.pos_err[-1])
                print(f"  t = {t + scenario.dt:6.2f} s  |e_p| = {e * 1e3:8.4f} mm", file=sys.stderr, flush=True)
    finally:
        sat_steps = sum(cell.arms[a]["saturated_steps"] for a in names)
        torques = cell.torque_summary()
        cell.close()
    wall = time.perf_counter() - wall0
    cycle_us = {"median": float(np.median(cycle) * 1e6), "p99": float(np.percentile(cycle, 99) * 1e6)}
    report = summarize(scenario, log, "direct", wall, sat_steps, 0, cycle_us, torques)
    return log, report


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
    if scenario.schedule or any(a.start_mode != "cooperative" for a in scenario.arms.values()):
        print(
            f"error: {scenario.name} switches modes (a schedule, or arms starting independent); the direct "
            "runner runs a fixed cooperative group only: run it on the graph (scripts/demo.sh SCENARIO)",
            file=sys.stderr,
        )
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
