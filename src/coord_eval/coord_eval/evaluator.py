"""The evaluator every runner shares: truth samples and commands in, one RunLog
row per step out, each measured wrench aligned with the command that produced it
(ROS-free; the recorder node feeds it from topics, the direct runner directly).

A wrench measured at t_k was produced by the torques applied over [t_{k-1}, t_k],
which used the coordinator's output stamped t_{k-2} (docs/timing.md): with the
graph's one-step command delay the lag is 2 steps.

In realtime there is no exact lag: the command in force is the newest one stamped
at or before t_{k-2} (`newest_command`).

A parts-matching object adds its joints' truth (`add_object_joints`) and the
coordinator's estimate of x (`add_object_estimate`), which is compared with the
truth of the same stamp: the estimate at t_k comes from the contact states at t_k.
Its junctions add the sensed wrench of each (`add_junction_wrenches`, measured at
t_k like the grasp wrenches) and the coordinator's prediction of them
(`add_junction_prediction`, of the command it is aligned with).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from coord_common.config import Scenario
from coord_common.modes import COOPERATIVE
from coord_common.object_model import ObjectModel, root_configuration, root_velocity_from_world
from coord_common.stamps import StepClock, seconds
from coord_common.trajectory import SE3Trajectory, joint_trajectory_of
from coord_eval.report import RunLog, evaluate_sample, junction_squeezes

COMMAND_LAG_STEPS = 2
GIVE_UP_STEPS = 50  # a command this many steps newer than a missing one: the missing one will never come


class Evaluator:
    def __init__(self, scenario: Scenario, command_lag_steps: int = COMMAND_LAG_STEPS, newest_command: bool = False):
        self.scenario = scenario
        self.names = scenario.arm_names
        self.k = len(self.names)
        self.truth = ObjectModel.for_arms(scenario, self.names)
        self.traj = SE3Trajectory.from_waypoints(scenario.waypoints)
        self.clock = StepClock(scenario.dt)
        self.dt_ns = self.clock.dt_ns
        self.lag_ns = command_lag_steps * self.dt_ns
        self.newest_command = newest_command  # realtime: the newest command at or before the lag
        self._used_ns: int | None = None  # newest_command: the oldest stamp the last sample used
        self.final_ns = self.clock.stamp(self.clock.steps_in(scenario.duration))
        self.log = RunLog()
        self._odom: dict[int, tuple[pin.SE3, np.ndarray]] = {}
        self._wrench: dict[int, dict[str, np.ndarray]] = {}
        self._fs: dict[int, dict[str, np.ndarray]] = {}
        self._fi: dict[int, np.ndarray] = {}
        self._fi_last = np.zeros(6 * self.k)
        # The coordinator's path time by command stamp: a held or resumed path (a lost arm, a
        # coordinator restarted) is evaluated against x_d as commanded, not the run's clock.
        self._path_t: dict[int, float] = {}
        self._period_ns = scenario.coordinator.period_steps * self.dt_ns
        self.path_delay_s = 0.0  # run time minus path time at the last sample
        self.last_ns = -1
        self.latest_truth_ns = -1
        start = tuple(a for a in self.names if scenario.arms[a].start_mode == COOPERATIVE)
        self.groups: list[tuple[int, tuple[str, ...]]] = [(-1, start)]
        self.attached = {a: scenario.arms[a].grasped for a in self.names}
        self._attached_from: dict[str, list[tuple[int, bool]]] = {a: [] for a in self.names}
        self._effort: dict[str, np.ndarray] = {}
        self._steps: dict[int, float] = {}
        # A parts-matching object: its joints' truth, and the coordinator's estimate of x against the truth.
        self.joint_names = scenario.object.joint_names
        self.joint_traj = joint_trajectory_of(scenario.waypoints)
        self._joints: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._estimates: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._truth_world: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.estimate_rows: list[tuple[float, np.ndarray, np.ndarray]] = []  # (t, x error, xd error)
        # Junctions (every joint between parts): sensed wrenches by stamp, predictions by command stamp.
        self.junction_names = scenario.object.tree.junction_names
        self.expect_junctions = bool(self.junction_names)  # False: a recording without the junction sensors
        self._junctions: dict[int, np.ndarray] = {}
        self._junction_pred: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._junction_pred_last: tuple[np.ndarray, np.ndarray] | None = None

    # ------------------------------------------------------------------ inputs
    def add_truth(self, ns: int, X: pin.SE3, twist: np.ndarray) -> None:
        """The object's pose and world-axes twist at stamp ns, from the simulator."""
        self.latest_truth_ns = max(self.latest_truth_ns, ns)
        self._odom[ns] = (X, twist)

    def add_object_joints(self, ns: int, q: np.ndarray, v: np.ndarray) -> None:
        """A parts-matching object's joint positions and velocities at stamp ns, in x's
        order, from the simulator (evaluation only)."""
        if len(q) != len(self.joint_names) or len(v) != len(self.joint_names):
            raise ValueError(f"object joints: {len(q)} positions, {len(v)} velocities for {len(self.joint_names)}")
        self._joints[ns] = (np.asarray(q, dtype=float), np.asarray(v, dtype=float))

    def add_object_estimate(self, ns: int, position: np.ndarray, velocity: np.ndarray) -> None:
        """The coordinator's estimate of x and xd at stamp ns, as `state_to_world` gives it."""
        if ns >= self.final_ns:  # the graph computes one from the final state, the direct runner does not
            return
        self._estimates[ns] = (np.asarray(position, dtype=float), np.asarray(velocity, dtype=float))
        self._match_estimates()

    def _match_estimates(self) -> None:
        for ns in sorted(self._estimates.keys() & self._truth_world.keys()):
            (xe, ve), (xt, vt) = self._estimates.pop(ns), self._truth_world.pop(ns)
            dx = np.concatenate([xe[:3] - xt[:3], pin.log3(pin.exp3(xe[3:6]) @ pin.exp3(xt[3:6]).T), xe[6:] - xt[6:]])
            self.estimate_rows.append((seconds(ns), dx, ve - vt))
        # Both come in stamp order: an older one left unmatched never will be.
        if self._estimates:
            newest = max(self._estimates)
            for old in [k for k in self._truth_world if k < newest]:
                del self._truth_world[old]
        if self._truth_world:
            newest = max(self._truth_world)
            for old in [k for k in self._estimates if k < newest]:
                del self._estimates[old]

    def add_junction_wrenches(self, ns: int, wrenches: np.ndarray) -> None:
        """Each junction's sensed wrench at stamp ns (rows in junction order; [f; m] the parent
        part applies to the child, junction frame)."""
        W = np.asarray(wrenches, dtype=float).reshape(-1, 6)
        if len(W) != len(self.junction_names):
            raise ValueError(f"junction wrenches: {len(W)} for {len(self.junction_names)} junctions")
        self._junctions[ns] = W

    def add_junction_prediction(self, ns: int, wrenches: np.ndarray, squeeze: np.ndarray) -> None:
        """The coordinator's predicted junction wrenches under the command of stamp ns, and the
        size of each junction squeeze's F_Ic (N)."""
        self._junction_pred[ns] = (np.asarray(wrenches, dtype=float).reshape(-1, 6), np.asarray(squeeze, dtype=float))

    def add_grasp_wrench(self, ns: int, arm: str, wrench: np.ndarray) -> None:
        """The wrench arm's grasp applies to the object at stamp ns (measured)."""
        self._wrench.setdefault(ns, {})[arm] = wrench

    def add_command(self, ns: int, arm: str, f_s: np.ndarray, path_t: float | None = None) -> None:
        """F_s,i the coordinator computed from the state of stamp ns (and the path time it
        sampled x_d at, when known)."""
        self._fs.setdefault(ns, {})[arm] = f_s
        if path_t is not None:
            self._path_t[ns] = path_t

    def _path_time_at(self, ns: int, t: float) -> float:
        """The path time of stamp ns: the commands' (advanced at the run's rate up to the
        coordinator's period, then standing where the last command left it), or t itself
        while the path runs on the run's clock."""
        before = [k for k in self._path_t if k <= ns]
        if not before:
            return t
        c = max(before)
        for old in [k for k in before if k < c]:
            del self._path_t[old]
        ahead = self._path_t[c] + seconds(ns - c)
        if abs(ahead - t) < 1e-9:
            return t
        return ahead if ns - c < self._period_ns else self._path_t[c]

    def add_internal_force(self, ns: int, f_internal: np.ndarray) -> None:
        """F_Ic commanded at stamp ns (6 per scenario arm, zero outside the group)."""
        self._fi[ns] = f_internal

    def add_group(self, ns: int, members: tuple[str, ...]) -> None:
        """The group's members from stamp ns on."""
        if ns >= self.groups[-1][0] and members != self.groups[-1][1]:
            self.groups.append((ns, members))

    def set_attached(self, arm: str, attached: bool, from_ns: int | None = None) -> None:
        """The gripper's state: now (a runner that feeds in step order), or from the
        first truth sample stamped `from_ns` on (a recording read back)."""
        if from_ns is None:
            self.attached[arm] = bool(attached)
        else:
            self._attached_from[arm].append((from_ns, bool(attached)))

    def _attached_at(self, arm: str, ns: int) -> bool:
        changes = self._attached_from[arm]
        while changes and changes[0][0] <= ns:
            self.attached[arm] = changes.pop(0)[1]
        return self.attached[arm]

    def add_applied_torque(self, ns: int, arm: str, tau: np.ndarray) -> None:
        """The torque applied over the step ending at stamp ns (for torque steps)."""
        prev = self._effort.get(arm)
        self._effort[arm] = tau
        if prev is not None and prev.shape == tau.shape:
            self._steps[ns] = max(self._steps.get(ns, 0.0), float(np.max(np.abs(tau - prev))))

    @property
    def newest_command_ns(self) -> int | None:
        return max(self._fs) if self._fs else None

    def now(self) -> float:
        """Sim time of the newest truth sample or evaluated step."""
        return seconds(max(self.latest_truth_ns, self.last_ns, 0))

    # ------------------------------------------------------------------ evaluation
    def members_at(self, ns: int) -> tuple[str, ...]:
        members = self.groups[0][1]
        for stamp, m in self.groups:
            if stamp <= ns:
                members = m
        return members

    def _command_for(self, ns: int):
        """The commands of stamp ns - lag, once every group member's has come (zero
        for arms outside the group)."""
        cmd_ns = ns - self.lag_ns
        fs = self._fs.get(cmd_ns, {})
        members = self.members_at(cmd_ns)
        if all(a in fs for a in members):
            self._used_ns = cmd_ns
            return {a: fs.get(a, np.zeros(6)) for a in self.names}
        if not self.newest_command:
            return None
        out, used = {}, cmd_ns
        for a in self.names:
            stamps = [k for k, v in self._fs.items() if k <= cmd_ns and a in v]
            if stamps:
                out[a] = self._fs[max(stamps)][a]
                used = min(used, max(stamps))
            elif a in members:
                return None
            else:
                out[a] = np.zeros(6)
        self._used_ns = used
        return out

    def drain(self) -> None:
        """Evaluate, in stamp order, every truth sample whose wrenches and command
        have all arrived (topics from different processes arrive in any order)."""
        for ns in sorted(self._odom):
            if len(self._wrench.get(ns, {})) < self.k or (self.joint_names and ns not in self._joints):
                break
            if self.expect_junctions and ns not in self._junctions:
                break
            cmd_ns = ns - self.lag_ns
            if cmd_ns >= 0 and self.members_at(cmd_ns) and self._command_for(ns) is None:
                # Wait for it: topics cross in flight, so only a command well past it
                # (GIVE_UP_STEPS newer) means this one will never come.
                if not (self._fs and max(self._fs) > cmd_ns + GIVE_UP_STEPS * self.dt_ns):
                    break
            self._evaluate(ns, self._odom.pop(ns), self._wrench.pop(ns), self._command_for(ns), cmd_ns)

    @property
    def finished(self) -> bool:
        """Every sample up to the end of the run is evaluated."""
        return self._odom == {} and self.last_ns >= self.final_ns

    def _evaluate(self, ns: int, odom, w: dict, fs, cmd_ns: int) -> None:
        self.last_ns = ns
        X, tw = odom
        q = root_configuration(X.translation, X.rotation)
        v = root_velocity_from_world(X.rotation, tw[:3], tw[3:])
        qj = vj = None
        if self.joint_names:
            qj, vj = self._joints.pop(ns)
            q, v = np.concatenate([q, qj]), np.concatenate([v, vj])
            self._truth_world[ns] = (
                np.concatenate([X.translation, pin.log3(X.rotation), qj]),
                np.concatenate([tw, vj]),
            )
            self._match_estimates()
            for old in [k for k in self._joints if k < ns]:
                del self._joints[old]
        if fs is None:
            if cmd_ns < 0 or self.members_at(cmd_ns):
                return  # the first steps, before any command
            fs = {a: np.zeros(6) for a in self.names}  # no group: nothing commanded
        W = np.concatenate([w[a] for a in self.names])
        self.truth.update(q, v)
        F_cmd = np.concatenate([fs[a] for a in self.names])
        fi = self._fi.get(cmd_ns, self._fi_last)
        self._fi_last = fi
        attached = np.array([self._attached_at(a, ns) for a in self.names])
        t = seconds(ns)
        tp = self._path_time_at(ns, t)
        self.path_delay_s = t - tp
        evaluate_sample(
            self.log,
            t,
            X,
            self.truth,
            self.traj.sample(tp),
            W,
            F_cmd,
            fi,
            attached=attached,
            torque_step=self._steps.pop(ns, np.nan),
            joint_pos=qj,
            joint_des=None if self.joint_traj is None else self.joint_traj.sample(tp).position,
        )
        for old in [k for k in self._steps if k < ns]:
            del self._steps[old]
        if self.expect_junctions:
            pred = self._junction_pred.get(cmd_ns, self._junction_pred_last)
            self._junction_pred_last = pred
            n = len(self.junction_names)
            self.log.junction_meas.append(self._junctions.pop(ns))
            self.log.junction_pred.append(np.full((n, 6), np.nan) if pred is None else pred[0])
            sizes = len(junction_squeezes(self.scenario))
            self.log.junction_squeeze.append(np.full(sizes, np.nan) if pred is None else pred[1])
            for old in [k for k in self._junctions if k < ns]:
                del self._junctions[old]
        keep = cmd_ns if not self.newest_command or self._used_ns is None else min(cmd_ns, self._used_ns)
        for store in (self._fs, self._fi, self._junction_pred):
            for old in [k for k in store if k < keep]:
                del store[old]

    def group_history(self) -> list[dict]:
        return [{"time": seconds(ns), "members": list(m)} for ns, m in self.groups if ns >= 0]
