"""The arm module's per-step logic, without middleware.

Timing (docs/timing.md): the coordinator's output stamped t_{k-1} (computed
from the arms' state at t_{k-1}) is applied with the joint state of t_k; the
very first step waits for the output computed from its own state. In
lockstep the module waits for exactly that output, so runs are deterministic;
in realtime it uses the newest output not older than `stale_after_s`. With no
usable output it holds position with gravity compensation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coord_arm_module.arm_law import PostureGains, arm_torques, hold_torque
from coord_common.arm_model import ArmModel, order_joint_state
from coord_common.config import Scenario
from coord_common.distribution import capacity_alpha


@dataclass
class StepResult:
    tau: np.ndarray
    mode: str  # "cooperative" or "hold"
    reason: str = ""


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
    ):
        if arm not in scenario.arms:
            raise ValueError(f"unknown arm {arm!r} (scenario has: {', '.join(scenario.arms)})")
        self.arm = arm
        self.model = ArmModel(scenario.arms[arm], scenario.gravity)
        c = scenario.controller
        rest = q_rest if q_rest is not None else scenario.arms[arm].seed
        self.posture = PostureGains(np.array(rest, dtype=float), c.posture_kp, c.posture_kv, c.damping)
        self.lockstep = lockstep
        self.dt_ns = int(round(scenario.dt * 1e9))
        self.stale_ns = int(round(stale_after_s * 1e9))
        self.hold_kp, self.hold_kv = hold_kp, hold_kv
        self.joint_names = list(self.model.joint_names)
        self.n = self.model.n
        self.last_state_ns: int | None = None
        self.prev_state_ns: int | None = None
        self.pending: tuple[int, np.ndarray, np.ndarray] | None = None  # a state waiting for its command
        self.wanted_ns: int | None = None  # stamp of the command the pending state needs
        self.commands: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # stamp -> (psi, f_s)
        self.q_hold: np.ndarray | None = None
        self.tau_m = np.zeros(self.model.n)  # the arm's own part of the last torque (32)
        self.mode = "hold"

    # ------------------------------------------------------------------ inputs
    def parse_joint_state(self, names: list[str], position, velocity) -> tuple[np.ndarray, np.ndarray]:
        """Joint order from names; lengths, names and finiteness checked."""
        try:
            return order_joint_state(self.joint_names, names, position, velocity)
        except ValueError as exc:
            raise InputError(str(exc)) from None

    def on_command(self, stamp_ns: int, psi: np.ndarray, f_s: np.ndarray) -> StepResult | None:
        """Store the coordinator's output; returns a torque if a state was waiting for it."""
        if psi.shape != (6,) or f_s.shape != (6,) or not (np.all(np.isfinite(psi)) and np.all(np.isfinite(f_s))):
            raise InputError("coordinator command: psi and f_s must be 6 finite values")
        if self.last_state_ns is not None and stamp_ns > self.last_state_ns:
            raise InputError(
                f"coordinator command stamped {stamp_ns} ns is from the future "
                f"(latest joint state {self.last_state_ns} ns)"
            )
        self.commands[stamp_ns] = (psi, f_s)
        # Only the newest few are ever needed.
        if len(self.commands) > 8:
            for k in sorted(self.commands)[:-8]:
                del self.commands[k]
        if self.pending is not None and self.wanted_ns == stamp_ns:
            ns, q, v = self.pending
            self.pending = None
            return self._compute(ns, q, v, self.commands[stamp_ns])
        return None

    def on_joint_state(self, stamp_ns: int, q: np.ndarray, v: np.ndarray) -> StepResult | None:
        """A new state; returns the torque now, or None while (lockstep) its command is awaited."""
        if self.last_state_ns is not None and stamp_ns <= self.last_state_ns:
            raise InputError(f"joint_states stamped {stamp_ns} ns is not newer than {self.last_state_ns} ns")
        self.prev_state_ns, self.last_state_ns = self.last_state_ns, stamp_ns
        # Kinematics of this state now: the contact odometry is sent before any wait.
        self.model.update(q, v)
        if self.q_hold is None:
            self.q_hold = q.copy()
        # The first step waits for the output computed from this very state; then one step behind.
        wanted = stamp_ns - self.dt_ns if self.prev_state_ns is not None else stamp_ns
        self.wanted_ns = wanted
        if self.lockstep:
            if wanted in self.commands:
                return self._compute(stamp_ns, q, v, self.commands[wanted])
            self.pending = (stamp_ns, q, v)
            return None
        newest = max(self.commands) if self.commands else None
        if newest is None or stamp_ns - newest > self.stale_ns:
            return self._hold(q, v, "no fresh coordinator command")
        return self._compute(stamp_ns, q, v, self.commands[newest])

    def on_timeout(self) -> StepResult | None:
        """Lockstep: the awaited command did not come in time; hold instead."""
        if self.pending is None:
            return None
        _, q, v = self.pending
        self.pending = None
        return self._hold(q, v, "coordinator command timed out")

    # ------------------------------------------------------------------ laws
    def contact_state(self):
        """Tool (grasp) frame pose and world-axes twist of the latest state."""
        return self.model.tool_pose, self.model.tool_twist

    def _compute(self, ns: int, q, v, cmd) -> StepResult:
        psi, f_s = cmd
        self.q_hold = q.copy()
        tau, tau_m = arm_torques(self.model, psi, f_s, self.posture)
        if not np.all(np.isfinite(tau)):
            return self._hold(q, v, "law gave a non-finite torque")
        self.tau_m = tau_m
        self.mode = "cooperative"
        return StepResult(tau, "cooperative")

    def _hold(self, q, v, reason: str) -> StepResult:
        if self.mode != "hold":
            self.q_hold = q.copy()
        self.mode = "hold"
        tau = hold_torque(self.model, self.q_hold, self.hold_kp, self.hold_kv)
        self.tau_m = tau
        return StepResult(tau, "hold", reason)

    def capacity(self) -> np.ndarray:
        """alpha of (32) for the 6 wrench directions of the grasp frame (world
        axes, N and N*m), from the torque left after tau_im at the last step."""
        return capacity_alpha(self.model.J, self.tau_m, self.model.torque_limits)
