"""The arm module's per-step logic, without middleware.

Timing (docs/timing.md): the coordinator's output stamped t_{k-1} (computed
from the arms' state at t_{k-1}) is applied with the joint state of t_k; the
very first step waits for the output computed from its own state. In
lockstep the module waits for exactly that output, so runs are deterministic;
in realtime it uses the newest output not older than `stale_after_s`.

When the coordinator's output stops (realtime: stale; lockstep: the coordinator
lost, by DDS liveliness or its publisher leaving the graph, or an optional
wall-clock backstop) an arm that is in the group and grasping holds its grasp:
task-space PD about the contact frame's pose where the hold began, through the
same law (44), with the last F_s received as feed-forward, so the object's share
stays carried (docs/safety.md). Any other arm, or one with no command yet, holds
its joints (PD with gravity compensation). Every torque it commands is slew
limited (`fault_response.torque_slew_Nm`), so a switch of law ramps.

Modes (45)-(46), docs/modes.md: `independent` follows the arm's own tool
target with resolved-acceleration control (46); `joining` is still (46) until
the coordinator's first command for this arm arrives; `cooperative` is (44);
`leaving` is (44) while the coordinator ramps this arm's share of the load to
zero, until the coordinator's group notice drops it, after which it holds its
tool pose in independent mode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from coord_common.arm_law import arm_torques, hold_torque, posture_gains, resolved_acceleration
from coord_common.arm_model import ArmModel
from coord_common.config import ModesSpec, Scenario
from coord_common.distribution import capacity_alpha
from coord_common.hardware import HardwareProfile
from coord_common.input_checks import JointStateBounds, StampGuard, torque_plausible
from coord_common.modes import COOPERATIVE, GRASP_HOLD, HOLD, INDEPENDENT, JOINING, LEAVING, LOST, OUT
from coord_common.se3 import all_finite
from coord_common.slew import SlewLimiter
from coord_common.stamps import StepClock, seconds
from coord_common.trajectory import SE3Trajectory

# Realtime: the first states of a run come before any coordinator command.
HOLD_BEFORE_FIRST_COMMAND = "no coordinator command yet"
# Why the coordinator's output stopped (the grasp hold's reasons; the hold_steps keys).
STALE = "no fresh coordinator command"  # realtime: older than stale_after_s
TIMED_OUT = "coordinator command timed out"  # lockstep: the optional wall-clock backstop
COORDINATOR_LOST = "coordinator lost"  # lockstep: liveliness lost, or its publisher left
DROPPED = "dropped from the group as lost"  # the coordinator's notice: its load is on the others


@dataclass
class StepResult:
    tau: np.ndarray
    mode: str  # the law used: cooperative (44), independent (46), grasp_hold ((44) about a pose) or hold
    reason: str = ""
    rejected: str = ""  # the command this step was to use, rejected (why); the last plausible one used
    slew_limited: bool = False  # the torque was moved less than the law asked (fault_response.torque_slew_Nm)


@dataclass
class GroupNotice:
    """What the coordinator says of this arm (its /coordinator/group message)."""

    stamp_ns: int  # first stamp the status applies to
    status: str  # out | joining | cooperative | leaving | lost
    can_leave: bool
    note: str


class InputError(ValueError):
    """A message this module must reject (the last safe command stays in force)."""


class ArmModuleCore:
    def __init__(
        self,
        scenario: Scenario,
        arm: str,
        lockstep: bool,
        stale_after_s: float = 0.05,
        hold_kp: float = 100.0,
        hold_kv: float = 20.0,
        q_rest: np.ndarray | None = None,
        command_delay_steps: int = 1,
    ):
        if arm not in scenario.arms:
            raise ValueError(f"unknown arm {arm!r} (scenario has: {', '.join(scenario.arms)})")
        self.arm = arm
        self.model = ArmModel(scenario.arms[arm], scenario.gravity)
        rest = q_rest if q_rest is not None else scenario.arms[arm].seed
        self.posture = posture_gains(scenario, rest)
        self.lockstep = lockstep
        self.clock = StepClock(scenario.dt)
        self.dt_ns = self.clock.dt_ns
        if command_delay_steps not in (0, 1):
            raise ValueError("command_delay_steps: 1 (the graph: a command answers the next state) or 0")
        self.delay_steps = command_delay_steps
        self.period_steps = scenario.coordinator.period_steps
        # The group notice is stamped in the coordinator's reference arm's stamps: within this of ours.
        self.sync_tolerance_ns = int(round(scenario.coordinator.sync_tolerance_steps * self.dt_ns))
        self.origin_ns: int | None = None  # the first state's stamp: the start of the run
        self.command_ages: dict[int, int] = {}  # steps between a state and the command used with it: count
        self.stale_ns = int(round(stale_after_s * 1e9))
        self.hold_kp, self.hold_kv = hold_kp, hold_kv
        self.joint_names = list(self.model.joint_names)
        self.n = self.model.n
        # The driver's names and torque semantics (docs/hardware.md).
        self.hardware = HardwareProfile(scenario.arms[arm].hardware, self.joint_names, self.model.model, arm)
        self._state_stamps: dict[int, int] = {}  # step index -> this arm's stamp of that step (stamps jitter)
        self.last_state_ns: int | None = None
        self.prev_state_ns: int | None = None
        self.pending: tuple[int, np.ndarray, np.ndarray] | None = None  # a state waiting for its command
        self.wanted_ns: int | None = None  # stamp of the command the pending state needs
        self.commands: dict[int, tuple[np.ndarray, np.ndarray, float]] = {}  # stamp -> (psi, f_s, path_t)
        self.q_hold: np.ndarray | None = None
        self.tau_m = np.zeros(self.model.n)  # the arm's own part of the last torque (32)
        self.mode = HOLD  # the law of the last step
        self.hold_steps: dict[str, int] = {}  # steps answered with the hold law, by reason
        spec = scenario.arms[arm]
        self.modes: ModesSpec = scenario.modes
        self.control_mode = spec.start_mode  # cooperative | independent | joining | leaving
        self.mode_changes: list[tuple[int | None, str, str]] = []  # (stamp, from, to)
        self.grasped = spec.grasped
        self.group: GroupNotice | None = None
        self.ignored_notices = 0  # group notices inconsistent with this arm's own state
        self.out_from_ns: int | None = None  # the coordinator dropped this arm from this stamp
        self.move: SE3Trajectory | None = None  # independent mode: the move to the target
        self._ik = ArmModel(spec, scenario.gravity)  # reach checks, without touching the live model
        # Input checks (docs/safety.md): stamps, joint states, and the torque a command asks for.
        checks = scenario.input_checks
        self.stamps = StampGuard(self.dt_ns, checks)
        self.joint_bounds = JointStateBounds(self.model, checks)
        self.torque_factor = checks.torque_reject_factor
        self._plausible_command: tuple[np.ndarray, np.ndarray, float] | None = None  # the last one used
        # (stamp, path time) of the last command used: where a restarted coordinator resumes.
        self.applied_path_time: tuple[int, float] | None = None
        self.rejected_commands = 0  # commands whose torque was implausible (the last plausible one used)
        # Faults (docs/safety.md): the slew limit on every torque commanded, and the grasp hold.
        faults = scenario.fault_response
        self.slew = SlewLimiter(faults.torque_slew_Nm)
        self.grasp_hold_kp, self.grasp_hold_kv = faults.grasp_hold_kp, faults.grasp_hold_kv
        self.coordinator_alive = True  # lockstep: cleared when the coordinator is lost (the node watches it)
        # The coordinator's notice that it dropped this arm as lost (it was stuck or gone):
        # its share is the others' now, so it holds its joints (no F_s) until it is back in.
        self.dropped = False
        self._grasp_target = None  # the grasp hold's pose (a PoseSample at rest) and feed-forward F_s
        self._grasp_f_s: np.ndarray | None = None
        self.grasp_holds: list[dict] = []  # per hold: from_s, to_s (None while held), steps, reason

    # ------------------------------------------------------------------ inputs
    def parse_joint_state(self, names: list[str], position, velocity) -> tuple[np.ndarray, np.ndarray]:
        """Joint order from the driver's names (prefix, ignored joints: the hardware
        profile); lengths, names and finiteness checked."""
        try:
            return self.hardware.state(names, position, velocity)
        except ValueError as exc:
            raise InputError(str(exc)) from None

    def to_driver(self, tau: np.ndarray) -> np.ndarray:
        """The effort command for the driver from the torque of the latest state: τ,
        or τ − g(q) when the robot compensates gravity itself (`hardware.gravity_compensated`)."""
        return self.hardware.to_driver(tau, self.model.q)

    def on_command(self, stamp_ns: int, psi: np.ndarray, f_s: np.ndarray, path_t: float = 0.0) -> StepResult | None:
        """Store the coordinator's output; returns a torque if a state was waiting for it.
        The first command after the coordinator was lost makes lockstep wait for it again."""
        if psi.shape != (6,) or f_s.shape != (6,) or not (all_finite(psi) and all_finite(f_s)):
            raise InputError("coordinator command: psi and f_s must be 6 finite values")
        if not (math.isfinite(path_t) and path_t >= 0.0):
            raise InputError(f"coordinator command: path_t {path_t!r} is not a finite time >= 0")
        if self.last_state_ns is not None and stamp_ns > self.last_state_ns:
            raise InputError(
                f"coordinator command stamped {stamp_ns} ns is from the future "
                f"(latest joint state {self.last_state_ns} ns)"
            )
        if stamp_ns in self.commands:  # one command per stamp: a second never displaces the first
            raise InputError(f"a second coordinator command stamped {stamp_ns} ns (the first is kept)")
        self.commands[stamp_ns] = (psi, f_s, float(path_t))
        self.coordinator_alive = True  # it answers: wait for it again (lockstep)
        if self.control_mode == JOINING:
            self._set_mode(COOPERATIVE)  # the coordinator has taken this arm in
        # Only the newest few are ever needed.
        if len(self.commands) > 8:
            for k in sorted(self.commands)[:-8]:
                del self.commands[k]
        # A newer command than the awaited one: that one will not come (one publisher's commands
        # arrive in order; a restarted coordinator starts from the states it has seen).
        if self.pending is not None and (self.wanted_ns <= stamp_ns or not self.lockstep):
            ns, q, v = self.pending
            self.pending = None
            if not self.lockstep:  # the first command, for the state waiting for it
                return self._out(self._realtime_answer(ns, q, v, stamp_ns))
            return self._out(self._compute(ns, q, v, self.commands[stamp_ns], stamp_ns))
        return None

    def on_joint_state(self, stamp_ns: int, q: np.ndarray, v: np.ndarray) -> StepResult | None:
        """A new state; returns the torque now, or None while (lockstep) its command is awaited."""
        return self._out(self._on_joint_state(stamp_ns, q, v))

    def _on_joint_state(self, stamp_ns: int, q: np.ndarray, v: np.ndarray) -> StepResult | None:
        why = self.joint_bounds.check(q, v)
        if why is None:
            why = self.stamps.check(stamp_ns)
        if why is not None:
            raise InputError(f"joint state: {why}")
        self.prev_state_ns, self.last_state_ns = self.last_state_ns, stamp_ns
        # Kinematics of this state now: the contact state is sent before any wait.
        self.model.update(q, v)
        if self.q_hold is None:
            self.q_hold = q.copy()
        wanted = self.wanted_stamp(stamp_ns)
        self.wanted_ns = wanted
        if self.control_mode == JOINING and wanted in self.commands:
            self._set_mode(COOPERATIVE)
        if (
            self.control_mode == LEAVING
            and self.out_from_ns is not None
            and self.out_from_ns <= wanted + self.sync_tolerance_ns
        ):
            self._enter_independent()
        if self.control_mode in (INDEPENDENT, JOINING):
            return self._independent(stamp_ns)
        if self.lockstep:
            if wanted in self.commands:
                return self._compute(stamp_ns, q, v, self.commands[wanted], wanted)
            if not self.coordinator_alive:  # nothing to wait for: hold at once
                return self._coordinator_silent(q, v, COORDINATOR_LOST)
            if self.dropped:
                return self._coordinator_silent(q, v, DROPPED)
            self.pending = (stamp_ns, q, v)
            return None
        newest = max(self.commands) if self.commands else None
        if newest is None:
            # Before the first command the state waits for it, for up to stale_after_s (a newer
            # state takes its place): a hold sent meanwhile carries no load, it would be the
            # driver's first torque, and the switch to the commanded one a slew-limited step.
            if not self.dropped and stamp_ns - self.origin_ns <= self.stale_ns:
                self.pending = (stamp_ns, q, v)
                return None
            self.pending = None
            return self._hold(q, v, HOLD_BEFORE_FIRST_COMMAND)
        return self._realtime_answer(stamp_ns, q, v, newest)

    def _realtime_answer(self, stamp_ns: int, q: np.ndarray, v: np.ndarray, cmd_ns: int) -> StepResult:
        """Realtime: the state answered with the command stamped cmd_ns, unless the arm was
        dropped or the command is older than stale_after_s."""
        if self.dropped:  # a command from before the drop: its F_s is the others' now
            return self._coordinator_silent(q, v, DROPPED)
        if stamp_ns - cmd_ns > self.stale_ns:
            return self._coordinator_silent(q, v, STALE)
        return self._compute(stamp_ns, q, v, self.commands[cmd_ns], cmd_ns)

    def wanted_stamp(self, stamp_ns: int) -> int:
        """Lockstep: the stamp of the command this state is answered with. The first
        state waits for the output computed from itself; then the output of the step
        `command_delay_steps` before, or with a coordinator running every n-th step,
        the newest one it has computed by then."""
        if self.origin_ns is None:
            self.origin_ns = stamp_ns
        k = round((stamp_ns - self.origin_ns) / self.dt_ns)
        stamps = self._state_stamps
        stamps.setdefault(k, stamp_ns)
        if len(stamps) > 64:  # the newest few steps are ever wanted
            for old in [j for j in stamps if j < k - 32]:
                del stamps[old]
        m = max(0, k - self.delay_steps)
        m -= m % self.period_steps
        # The command answers this arm's own state of step m: its stamp as it came (a driver's jitters).
        return stamps.get(m, self.origin_ns + m * self.dt_ns)

    def run_time(self, ns: int) -> float:
        """Seconds since this arm's first state (stamps may start anywhere)."""
        return seconds(ns - (self.origin_ns if self.origin_ns is not None else 0))

    # ------------------------------------------------------------------ modes
    def _set_mode(self, mode: str) -> None:
        if mode != self.control_mode:
            self.mode_changes.append((self.last_state_ns, self.control_mode, mode))
            self.control_mode = mode

    def _enter_independent(self) -> None:
        """Hold the tool where it is: independent mode starts from rest at the current pose."""
        self._set_mode(INDEPENDENT)
        self.out_from_ns = None
        self.move = None
        self.pending = None

    def on_grasp_state(self, grasped: bool) -> None:
        self.grasped = bool(grasped)

    def on_group(self, notice: GroupNotice) -> StepResult | None:
        """The coordinator's view of this arm, which decides membership
        (`<arm>/set_cooperative` is its service): the arm follows it. Returns a torque
        if a waiting state can now be answered (dropped from the stamp it waits for)."""
        self.group = notice
        self.dropped = notice.status == LOST
        m = self.control_mode
        if self.dropped and self.pending is not None:  # its command will not come: hold now
            ns, q, v = self.pending
            self.pending = None
            return self._out(self._coordinator_silent(q, v, DROPPED))
        if notice.status in (JOINING, COOPERATIVE) and m == INDEPENDENT:
            if not self.grasped:
                self.ignored_notices += 1  # inconsistent with this arm's own state: not taken in
                return None
            self._set_mode(JOINING)  # (46) until the coordinator's first command for this arm
        elif notice.status == LEAVING and m == COOPERATIVE:
            self._set_mode(LEAVING)
        elif notice.status == OUT and m in (COOPERATIVE, LEAVING, JOINING):
            self.out_from_ns = notice.stamp_ns
            self._set_mode(LEAVING)
            if (
                self.pending is not None
                and self.wanted_ns is not None
                and notice.stamp_ns <= self.wanted_ns + self.sync_tolerance_ns
            ):
                ns, q, v = self.pending
                self._enter_independent()
                return self._out(self._independent(ns))
        return None

    def check_target(self, X: pin.SE3) -> None:
        """Raise InputError for a target that is non-finite or out of reach."""
        if not (np.all(np.isfinite(X.translation)) and np.all(np.isfinite(X.rotation))):
            raise InputError("tool target: non-finite pose")
        try:
            self._ik.solve_ik(X, self.model.q.copy(), tol=self.modes.reach_tolerance_m, max_iter=200)
        except ValueError as exc:
            raise InputError(f"tool target out of reach: {exc}") from None

    def set_target(self, X: pin.SE3) -> float:
        """Independent mode: move the tool to X along a minimum-jerk path from the
        current desired pose; returns the move's duration. Raises InputError."""
        if self.control_mode != INDEPENDENT:
            raise InputError(f"tool target ignored: the arm is {self.control_mode} (the coordinator drives it)")
        if self.last_state_ns is None:
            raise InputError("tool target ignored: no joint state yet")
        if self.grasped:
            # (46) does not model the object: a move would drag it, or sag under it.
            raise InputError("tool target refused: the gripper holds the object (release it, or join the group)")
        self.check_target(X)
        t0 = self.run_time(self.last_state_ns)
        start = self._desired(t0)
        dist = float(np.linalg.norm(X.translation - start.position))
        angle = float(np.linalg.norm(pin.log3(start.rotation.T @ X.rotation)))
        m = self.modes
        T = max(m.min_move_s, dist / m.max_speed, angle / m.max_angular_speed)
        self.move = SE3Trajectory([t0, t0 + T], [start.position, X.translation], [start.rotation, X.rotation])
        return T

    def _desired(self, t: float):
        if self.move is None:  # hold the pose at the switch
            X = self.model.tool_pose
            self.move = SE3Trajectory([t], [X.translation.copy()], [X.rotation.copy()])
        return self.move.sample(t)

    def _independent(self, ns: int) -> StepResult:
        """(45)-(46): the tool frame follows its own move; F_s,i = 0."""
        psi = resolved_acceleration(self.model, self._desired(self.run_time(ns)), self.modes.kp, self.modes.kv)
        tau, tau_m = arm_torques(self.model, psi, np.zeros(6), self.posture)
        if not all_finite(tau):
            return self._hold(self.model.q.copy(), self.model.v.copy(), "independent law gave a non-finite torque")
        self.tau_m = tau_m
        self.mode = INDEPENDENT
        return StepResult(tau, INDEPENDENT)

    def on_timeout(self) -> StepResult | None:
        """Lockstep: the awaited command did not come within the node's wall-clock
        backstop (`command_timeout_s`, off by default); hold instead."""
        if self.pending is None:
            return None
        _, q, v = self.pending
        self.pending = None
        return self._out(self._coordinator_silent(q, v, TIMED_OUT))

    def on_coordinator_lost(self) -> StepResult | None:
        """Lockstep: the coordinator is gone (its liveliness lost, or its command
        publisher left the graph): stop waiting. A waiting state is answered with the
        hold now, and every state after it at once, until a command answers one."""
        self.coordinator_alive = False
        if self.pending is None:
            return None
        _, q, v = self.pending
        self.pending = None
        return self._out(self._coordinator_silent(q, v, COORDINATOR_LOST))

    def on_coordinator_alive(self) -> None:
        """The coordinator's command publisher is alive (again). Lockstep waits for it once a
        command has come (on_command): a coordinator that starts mid-run answers the states it
        sees from then on, not the one a waiting arm would want."""

    # ------------------------------------------------------------------ laws
    def contact_state(self):
        """Tool (grasp) frame pose and world-axes twist of the latest state."""
        return self.model.tool_pose, self.model.tool_twist

    def _compute(self, ns: int, q, v, cmd, cmd_ns: int | None = None) -> StepResult:
        psi, f_s, _ = cmd
        if cmd_ns is not None:
            age = round((ns - cmd_ns) / self.dt_ns)
            self.command_ages[age] = self.command_ages.get(age, 0) + 1
        self.q_hold = q.copy()
        tau, tau_m = arm_torques(self.model, psi, f_s, self.posture)
        why = torque_plausible(tau, self.model.torque_limits, self.torque_factor)
        rejected = ""
        if why is not None:  # not clipped into use: this step takes the last plausible command
            self.rejected_commands += 1
            rejected = f"command stamped {cmd_ns} ns: {why}"
            if self._plausible_command is None:
                res = self._hold(q, v, "no plausible coordinator command yet")
                res.rejected = rejected
                return res
            psi, f_s, _ = self._plausible_command
            tau, tau_m = arm_torques(self.model, psi, f_s, self.posture)
            if torque_plausible(tau, self.model.torque_limits, self.torque_factor) is not None:
                res = self._hold(q, v, "the last plausible command is no longer plausible here")
                res.rejected = rejected
                return res
        else:
            self._plausible_command = cmd
            if cmd_ns is not None:
                self.applied_path_time = (cmd_ns, cmd[2])
        self.tau_m = tau_m
        self.mode = COOPERATIVE
        return StepResult(tau, COOPERATIVE, rejected=rejected)

    def _out(self, res: StepResult | None) -> StepResult | None:
        """Every torque this module commands: slew limited against the last one (the
        first of the run passes as it is), and the end of a grasp hold noted."""
        if res is None:
            return None
        res.tau, res.slew_limited = self.slew.limit(res.tau)
        if res.mode != GRASP_HOLD and self.grasp_holds and self.grasp_holds[-1]["to_s"] is None:
            self.grasp_holds[-1]["to_s"] = self.run_time(self.last_state_ns)
            self._grasp_target = None
        return res

    @property
    def slew_limited_steps(self) -> int:
        return self.slew.limited_steps

    def can_hold_grasp(self) -> bool:
        """In the group, grasping, and with an F_s to carry its share with."""
        return (
            self.control_mode in (COOPERATIVE, LEAVING)
            and self.grasped
            and self._plausible_command is not None
            and not self.dropped
        )

    def _coordinator_silent(self, q, v, reason: str) -> StepResult:
        """The coordinator's output stopped: the grasp hold for an arm that carries the
        object, the joint hold for any other."""
        if self.can_hold_grasp():
            res = self._grasp_hold(reason)
            if res is not None:
                return res
        return self._hold(q, v, reason)

    def _grasp_hold(self, reason: str) -> StepResult | None:
        """(44) with ψ = −K_p e − K_v ė about the contact frame's pose where the hold
        began and F_s = the last one received: the arm keeps its grasp where it was and
        its share of the object's weight. None if that torque is not usable here."""
        t = self.run_time(self.last_state_ns)
        began = self._grasp_target is None
        if began:
            X = self.model.tool_pose
            self._grasp_target = SE3Trajectory([t], [X.translation.copy()], [X.rotation.copy()]).sample(t)
            self._grasp_f_s = self._plausible_command[1].copy()
        psi = resolved_acceleration(self.model, self._grasp_target, self.grasp_hold_kp, self.grasp_hold_kv)
        tau, tau_m = arm_torques(self.model, psi, self._grasp_f_s, self.posture)
        if not np.all(np.isfinite(tau)) or torque_plausible(tau, self.model.torque_limits, self.torque_factor):
            if began:
                self._grasp_target = None
            return None
        if began:
            self.grasp_holds.append({"from_s": t, "to_s": None, "steps": 0, "reason": reason})
        self.grasp_holds[-1]["steps"] += 1
        self.hold_steps[reason] = self.hold_steps.get(reason, 0) + 1
        self.tau_m = tau_m
        self.mode = GRASP_HOLD
        return StepResult(tau, GRASP_HOLD, reason)

    def _hold(self, q, v, reason: str) -> StepResult:
        if self.mode != HOLD:
            self.q_hold = q.copy()
        self.mode = HOLD
        self.hold_steps[reason] = self.hold_steps.get(reason, 0) + 1
        tau = hold_torque(self.model, self.q_hold, self.hold_kp, self.hold_kv)
        self.tau_m = tau
        return StepResult(tau, HOLD, reason)

    def capacity(self) -> np.ndarray:
        """alpha of (32) for the 6 wrench directions of the grasp frame (world
        axes, N and N*m), from the torque left after tau_im at the last step."""
        return capacity_alpha(self.model.J, self.tau_m, self.model.torque_limits)


def arm_module_counters(core: ArmModuleCore) -> dict:
    """What the report gives of an arm module (coord_eval.report.fault_figures): the
    steps its slew limit cut and its grasp holds (the last one's span and reason)."""
    holds = core.grasp_holds
    last = dict(holds[-1]) if holds else None
    return {
        "slew_limited_steps": core.slew_limited_steps,
        "grasp_holds": len(holds),
        "grasp_hold_steps": sum(g["steps"] for g in holds),
        "grasp_hold_last": last,
    }
