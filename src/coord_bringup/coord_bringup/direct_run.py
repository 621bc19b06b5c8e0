"""The nodes' own cores wired synchronously to the PyBullet cell, without
middleware: the arm modules (ArmModuleCore), the coordinator (CoordinatorCore),
the sequencer's schedule (Sequence) and the evaluator, called in the order their
messages flow in the graph, as a Drake diagram wires its systems. In lockstep the
ROS 2 graph computes exactly this (docs/timing.md); here it runs in one process.

    python -m coord_bringup.direct_run config/scenarios/two_arm_transport.yaml --out out/direct

With `--command-delay-steps 0` each arm applies the coordinator's output of the
same step (no transport delay): the law itself, as (22) describes it.

It prints the report on stdout and the one-line verdict on stderr, and exits as
coord_eval.evaluate does: 0 passed, 1 a verdict bound exceeded, 2 a malformed
scenario, 3 the run itself failed.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import traceback

import numpy as np

from coord_arm_module.arm_module import ArmModuleCore, GroupNotice, InputError, StepResult, arm_module_counters
from coord_bringup.sequence import Sequence
from coord_common.cell import initial_joint_positions
from coord_common.config import ConfigError, Scenario
from coord_common.counts import CYCLE_MAX_S, DurationCounts
from coord_common.modes import IN_GROUP
from coord_common.object_model import state_to_world
from coord_common.scenario_checks import load_checked_scenario
from coord_common.se3 import wire_roundtrip
from coord_common.stamps import StepClock, seconds
from coord_coordinator.coordinator import CoordinatorCore
from coord_eval.evaluator import Evaluator
from coord_eval.report import build_report, write_outputs
from coord_eval.verdict import EXIT_RUN_FAILED, exit_code, verdict_line
from coord_sim_bridge.driver import DriverStandIn
from coord_sim_bridge.sim import PyBulletCell


class DirectGraph:
    """One step of the graph at a time: joint states to the arm modules, contact
    states to the coordinator, its group notice and commands back, the schedule's
    events of this step, torques to the cell, truth to the evaluator."""

    def __init__(self, scenario: Scenario, command_delay_steps: int = 1, initial_offset: np.ndarray | None = None):
        self.scenario = scn = scenario
        self.names = scn.arm_names
        self.clock = StepClock(scn.dt)
        q0 = {a: initial_joint_positions(scn, a) for a in self.names}
        self.arms = {
            a: ArmModuleCore(scn, a, lockstep=True, q_rest=q0[a], command_delay_steps=command_delay_steps)
            for a in self.names
        }
        self.coordinator = CoordinatorCore(scn)
        self.sequence = Sequence(scn)
        self.cell = PyBulletCell(scn, q0, gui=scn.sim.gui)
        self.driver = DriverStandIn(scn, watchdog_steps=20)
        self.evaluator = Evaluator(scn, command_lag_steps=1 + command_delay_steps)
        if initial_offset is not None:  # watch the error decay from an offset start
            for law in [self.coordinator.law]:
                law.trajectory = law.trajectory.moved(np.asarray(initial_offset, dtype=float))
            self.evaluator.traj = self.coordinator.law.trajectory
        self.capacity_every = max(1, int(round(scn.distribution.capacity_period_s / scn.dt)))
        self.has_joints = bool(scn.object.joint_names)
        self.has_junctions = bool(scn.object.tree.junction_names)
        self.junction_names = scn.object.tree.junction_names
        # The junctions whose squeeze is in measured mode: their sensed wrench goes to the coordinator every step.
        self.sensed_junctions = sorted(
            {s.junction for s in scn.controller.squeeze if s.junction is not None and s.mode == "measured"}
        )
        self.k = 0
        self._states = 0
        self._group_version = -1
        self._modes = {a: self.arms[a].control_mode for a in self.names}
        self.switches: list[dict] = []
        self._grips: list = []  # gripper calls of the last step, served in this one
        self.missed_steps = 0
        self.cycles = DurationCounts(0.0, CYCLE_MAX_S)  # the control: states in, torques applied
        self.physics = DurationCounts(0.0, CYCLE_MAX_S)  # the simulator's step
        self.sim_io = DurationCounts(0.0, CYCLE_MAX_S)  # of the control's time: reading states, applying torques
        for a in self.names:
            if scn.arms[a].grasped:
                self.cell.attach(a)
        for a in self.names:  # the grasp state, as the bridge latches it at start
            self._grasp_state(a)
        self._deliver_group()
        self._truth(0)

    # ------------------------------------------------------------------ messages
    def _grasp_state(self, arm: str) -> None:
        attached = self.cell.is_attached(arm)
        self.arms[arm].on_grasp_state(attached)
        self.coordinator.on_grasp_state(arm, attached)
        self.evaluator.set_attached(arm, attached)

    def _publish_mode(self, arm: str) -> None:
        """An arm module's /<arm>/mode, to the coordinator (and the report) when it changed."""
        mode = self.arms[arm].control_mode
        if mode != self._modes[arm]:
            self.switches.append({"time": self.evaluator.now(), "arm": arm, "from": self._modes[arm], "to": mode})
            self._modes[arm] = mode
            self.coordinator.on_mode(arm, mode)
            self._deliver_group()

    def _deliver_group(self) -> dict[str, StepResult]:
        """/coordinator/group, when it changed: to every arm module and the evaluator."""
        group = self.coordinator.group
        results: dict[str, StepResult] = {}
        if group.version == self._group_version:
            return results
        self._group_version = group.version
        status = group.group_status()
        self.evaluator.add_group(group.stamp, tuple(a for a in self.names if status[a]["status"] in IN_GROUP))
        for a, st in status.items():
            res = self.arms[a].on_group(GroupNotice(group.stamp, st["status"], st["can_leave"], st["note"]))
            self._publish_mode(a)
            if res is not None:
                results[a] = res
        return results

    def _play_schedule(self, t: float) -> None:
        # The gripper is the cell's: in the graph the bridge serves the call between its
        # steps, so a grasp sent in step k closes before the physics of step k + 1.
        for ev, out in self._grips:
            out.success, out.message = self.cell.grip(ev.arm, bool(ev.value))
            self._grasp_state(ev.arm)
        self._grips = []
        for ev in self.sequence.due(t):
            out = self.sequence.record(t, ev)
            arm = self.arms[ev.arm]
            if ev.action == "target":
                try:
                    arm.set_target(wire_roundtrip(self.sequence.target_of(ev)))
                    out.success, out.message = True, "target sent"
                except InputError as exc:  # the node logs it; the sequencer only sent it
                    out.success, out.message = True, f"target sent (rejected by the arm module: {exc})"
            elif ev.action == "grasp":
                self._grips.append((ev, out))
            else:
                out.success, out.message = self.coordinator.request_cooperative(ev.arm, bool(ev.value))
            self._publish_mode(ev.arm)

    def _truth(self, k: int) -> None:
        ns = self.clock.stamp(k)
        X, tw = self.cell.object_state()
        self.evaluator.add_truth(ns, wire_roundtrip(X), tw)
        if self.has_joints:  # as /object/joint_states_truth carries them
            self.evaluator.add_object_joints(ns, *self.cell.object_joint_state())
        if self.has_junctions:  # as /object/<joint>/wrench carries them
            self.evaluator.add_junction_wrenches(ns, self.cell.junction_wrenches())
        for a in self.names:
            self.evaluator.add_grasp_wrench(ns, a, self.cell.grasp_wrench(a))

    # ------------------------------------------------------------------ a step
    def step(self) -> None:
        ns = self.clock.stamp(self.k)
        c0 = time.perf_counter()
        results: dict[str, StepResult | None] = {}
        contacts = {}
        io = 0.0
        for a in self.names:
            t = time.perf_counter()
            q, v, _ = self.cell.joint_state(a)
            io += time.perf_counter() - t
            self.coordinator.on_joint_state(a, q, v)
            results[a] = self.arms[a].on_joint_state(ns, q, v)
            X, twist = self.arms[a].contact_state()
            contacts[a] = (wire_roundtrip(X), twist)  # as /<arm>/contact_odom carries it
            self._publish_mode(a)
        out = None
        if self.sensed_junctions:  # the bridge publishes them with the joint states, sensed over the last step
            W = self.cell.junction_wrenches()
            for j in self.sensed_junctions:
                out = self.coordinator.on_junction_wrench(j, ns, W[self.junction_names.index(j)]) or out
        for a in self.names:
            out = self.coordinator.on_contact(a, ns, *contacts[a]) or out
        if self._states % self.capacity_every == 0:  # capacities (32) after the contact states
            for a in self.names:
                self.coordinator.on_capacity(a, self.arms[a].capacity(), ns)
        self._states += 1
        for a, res in self._deliver_group().items():
            results[a] = res
        if out is not None:
            members = self.coordinator.members
            stamps = self.coordinator.step_stamps
            fi = np.zeros(6 * len(self.names))
            for i, a in enumerate(members):
                psi, f_s = out.psi[6 * i : 6 * i + 6], out.f_s[6 * i : 6 * i + 6]
                self.evaluator.add_command(stamps[a], a, f_s, self.coordinator.path_time)
                fi[6 * self.names.index(a) : 6 * self.names.index(a) + 6] = out.f_internal[6 * i : 6 * i + 6]
                res = self.arms[a].on_command(stamps[a], psi, f_s, self.coordinator.path_time)
                self._publish_mode(a)
                if res is not None:
                    results[a] = res
            self.evaluator.add_internal_force(ns, fi)
            if self.has_joints:  # as /coordinator/object_estimate carries it
                self.evaluator.add_object_estimate(ns, *state_to_world(*self.coordinator.last_estimate[1:]))
            if self.has_junctions:  # as /coordinator/junction_wrenches carries them
                self.evaluator.add_junction_prediction(ns, out.junction_wrenches, out.junction_squeeze)
        # The sequencer acts on /clock of this step: its calls land while the step is
        # under way, and take effect from the next stamp on.
        self._play_schedule(seconds(ns))
        for a in self.names:
            res = results.get(a)
            if res is None:  # nothing answered this state: the graph would time out here
                self.missed_steps += 1
                res = self.arms[a].on_timeout()
            self.driver.on_command(a, self.arms[a].to_driver(res.tau), self.k)  # τ − g(q) to a compensating robot
            t = time.perf_counter()
            q, v, _ = self.cell.joint_state(a)
            io += time.perf_counter() - t
            tau = self.driver.torque(a, self.k, q, v)[0]
            t = time.perf_counter()
            self.cell.apply_torques(a, tau)
            io += time.perf_counter() - t
        c1 = time.perf_counter()
        self.cycles.add(c1 - c0)
        self.sim_io.add(io)
        self.cell.step()
        self.physics.add(time.perf_counter() - c1)
        self.k += 1
        self._truth(self.k)
        for a in self.names:
            self.evaluator.add_applied_torque(self.clock.stamp(self.k), a, self.cell.arms[a]["applied"].copy())
        self.evaluator.drain()

    def close(self) -> None:
        self.cell.close()

    def sim_stats(self, wall_s: float) -> dict:
        return {
            "steps": self.k,
            "missed_steps": self.missed_steps,
            "rejected_commands": 0,
            "command_age_steps": self.driver.summary(late_steps=True),
            "arm_modules": {a: arm_module_counters(core) for a, core in self.arms.items()},
            **self.cell.actuation_summary(),
            "wall_time_s": wall_s,
            "cycle_median_us": self.cycles.percentile_us(50) or 0.0,
            "cycle_p99_us": self.cycles.percentile_us(99) or 0.0,
        }


def run(
    scenario: Scenario,
    duration: float | None = None,
    progress: bool = False,
    initial_offset: np.ndarray | None = None,
    command_delay_steps: int = 1,
):
    """Run the scenario; returns (RunLog, report). `initial_offset` (6: position,
    rotation vector) moves the desired trajectory's start away from the object, to
    watch the error decay."""
    graph = DirectGraph(scenario, command_delay_steps, initial_offset)
    n_steps = graph.clock.steps_in(scenario.duration if duration is None else duration)
    wall0 = time.perf_counter()
    try:
        for k in range(n_steps):
            graph.step()
            if progress and (k + 1) % max(1, n_steps // 10) == 0:
                log = graph.evaluator.log
                e = np.linalg.norm(log.pos_err[-1]) if log.pos_err else float("nan")
                print(f"  t = {seconds(graph.clock.stamp(k + 1)):6.2f} s  |e_p| = {e * 1e3:8.4f} mm", file=sys.stderr)
    finally:
        graph.close()
    stats = graph.sim_stats(time.perf_counter() - wall0)
    events = [o.report_entry() for o in graph.sequence.outcomes]
    report = build_report(
        scenario, graph.evaluator, "direct", stats, graph.switches, events, steps_expected=n_steps
    )
    return graph.evaluator.log, report


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenario")
    ap.add_argument("--out", default=None, help="output folder (default out/<scenario>/direct)")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--duration", type=float, default=None)
    ap.add_argument("--command-delay-steps", type=int, choices=(0, 1), default=1)
    args = ap.parse_args(argv)
    try:
        scenario = load_checked_scenario(args.scenario, args.overrides)
    except ConfigError as exc:
        print(f"error: {exc.in_file(args.scenario).one_line()}", file=sys.stderr)
        return 2
    out_dir = args.out or os.path.join("out", scenario.name, "direct")
    print(
        f"running {scenario.name} ({len(scenario.arms)} arms, dt = {scenario.dt * 1e3:g} ms) without middleware",
        file=sys.stderr,
    )
    stale = os.path.join(out_dir, "report.json")
    if os.path.exists(stale):  # a failed run must not leave an earlier run's report behind
        os.remove(stale)
    try:
        log, report = run(scenario, args.duration, progress=True, command_delay_steps=args.command_delay_steps)
    except Exception as exc:  # any failure of the run: its traceback, then one line and the run-failed code
        traceback.print_exc()
        print(f"FAILED {scenario.name}: the run failed: {type(exc).__name__}: {exc}", file=sys.stderr)
        return EXIT_RUN_FAILED
    write_outputs(out_dir, log, report, scenario)
    print(json.dumps(report, indent=2))
    print(verdict_line(report), file=sys.stderr)
    return exit_code(report["verdict"])


if __name__ == "__main__":
    sys.exit(main())
