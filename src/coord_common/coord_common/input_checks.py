"""Plausibility of what a node takes in (ROS-free; bounds from the scenario's
`input_checks`, docs/safety.md). A message that fails is rejected and logged by the
node, never clipped into use: the last safe input stays in force.

- `StampGuard`: one stream's stamps. Each must be newer than the last accepted one
  and at most `max_ahead_steps` past it. A stamp further ahead is held as a
  candidate; it is accepted only when the next `confirm_messages` stamps continue
  from it with no stamp of the old stream between (a driver that really skipped).
  So one bad stamp never becomes the reference, and the next good one is taken.
- `JointStateBounds`: joint positions within the limits (plus a margin), velocities
  within a factor of the model's velocity limits.
- `ContactStateBounds`: a tool frame within the arm's reach of its base, moving and
  turning no faster than the bounds, and no farther from its last accepted pose than
  that speed allows over the stamp gap.
- `torque_plausible`: a torque within a factor of the arm's limits.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from coord_common.arm_model import ArmModel
from coord_common.config import Scenario
from coord_common.config.checks import InputChecksSpec
from coord_common.se3 import all_finite, norm


class StampGuard:
    def __init__(self, dt_ns: int, checks: InputChecksSpec):
        self.max_ahead_ns = checks.max_ahead_steps * dt_ns
        self.confirm = checks.confirm_messages
        self.last: int | None = None
        self._candidate: tuple[int, int] | None = None  # (its newest stamp, how many in a row)
        self.rejected = 0
        self.jumps = 0  # confirmed jumps ahead

    def check(self, ns: int) -> str | None:
        """None if the stamp is taken (it becomes the stream's last), else why not."""
        last = self.last
        if last is None or last < ns <= last + self.max_ahead_ns:
            self.last, self._candidate = ns, None
            return None
        if ns <= last:
            self.rejected += 1
            return f"stamped {ns} ns, not newer than the last accepted {last} ns"
        c = self._candidate
        count = c[1] + 1 if c is not None and c[0] < ns <= c[0] + self.max_ahead_ns else 1
        if count > self.confirm:  # the jump is real: the stream continues from it
            self.jumps += 1
            self.last, self._candidate = ns, None
            return None
        self.rejected += 1
        self._candidate = (ns, count)
        return (
            f"stamped {(ns - last) * 1e-9:.6g} s past the last accepted {last} ns "
            f"(more than {self.max_ahead_ns * 1e-9:g} s, input_checks.max_ahead_steps): held until "
            f"{self.confirm} more continue from it"
        )


def torque_plausible(tau: np.ndarray, limits: np.ndarray, factor: float) -> str | None:
    """None if |tau_i| <= factor * limit_i for every joint (and finite), else why not."""
    if not all_finite(tau):
        return "non-finite torque"
    over = np.abs(tau) > factor * limits
    if over.any():
        i = int(np.argmax(np.abs(tau) / limits))
        return (
            f"joint {i + 1} torque {tau[i]:.4g} N·m is more than {factor:g} × its limit {limits[i]:g} N·m "
            "(input_checks.torque_reject_factor)"
        )
    return None


class JointStateBounds:
    def __init__(self, model: ArmModel, checks: InputChecksSpec):
        m = model.model
        margin = checks.joint_limit_margin_rad
        # Continuous joints (and URDFs without limits) carry huge or infinite bounds.
        self.lower = np.where(np.isfinite(model.lower), model.lower - margin, -np.inf)
        self.upper = np.where(np.isfinite(model.upper), model.upper + margin, np.inf)
        vmax = np.asarray(m.velocityLimit, dtype=float)
        self.vmax = np.where((vmax > 0) & np.isfinite(vmax), checks.joint_velocity_reject_factor * vmax, np.inf)
        self.names = model.joint_names

    def check(self, q: np.ndarray, v: np.ndarray) -> str | None:
        bad = (q < self.lower) | (q > self.upper)
        if bad.any():
            i = int(np.argmax(bad))
            return (
                f"{self.names[i]} at {q[i]:.4g} rad is outside its limits [{self.lower[i]:.4g}, {self.upper[i]:.4g}] "
                "(with input_checks.joint_limit_margin_rad)"
            )
        fast = np.abs(v) > self.vmax
        if fast.any():
            i = int(np.argmax(fast))
            return (
                f"{self.names[i]} at {v[i]:.4g} rad/s is faster than {self.vmax[i]:.4g} rad/s "
                "(input_checks.joint_velocity_reject_factor × its velocity limit)"
            )
        return None


def arm_reach(model: ArmModel) -> tuple[np.ndarray, float]:
    """(centre, radius): a sphere the tool frame never leaves, at any configuration
    (the first joint's origin; the sum of the link lengths after it and the tool offset)."""
    m = model.model
    data = m.createData()
    pin.forwardKinematics(m, data, pin.neutral(m))
    centre = data.oMi[1].translation.copy()
    radius = sum(float(np.linalg.norm(m.jointPlacements[j].translation)) for j in range(2, m.njoints))
    tool = m.frames[model.tool_id]
    radius += float(np.linalg.norm(tool.placement.translation))
    return centre, radius


class ContactStateBounds:
    def __init__(self, scenario: Scenario, arm: str):
        checks = scenario.input_checks
        self.centre, reach = arm_reach(ArmModel(scenario.arms[arm], scenario.gravity))
        self.radius = reach + checks.workspace_margin_m
        self.vmax, self.wmax = checks.max_contact_speed_m_s, checks.max_contact_rate_rad_s
        self.jump_margin = checks.contact_jump_margin_m
        self.last: tuple[int, pin.SE3, np.ndarray] | None = None  # (stamp, pose, twist) last accepted

    def check(self, ns: int, X: pin.SE3, twist: np.ndarray) -> str | None:
        """None if plausible (it becomes the last accepted), else why not."""
        p = X.translation
        d = norm(p - self.centre)
        if not d <= self.radius:
            return (
                f"tool frame {d:.4g} m from the arm's first joint, beyond its reach {self.radius:.4g} m "
                "(with input_checks.workspace_margin_m)"
            )
        v, w = norm(twist[:3]), norm(twist[3:])
        if not v <= self.vmax:
            return f"tool frame moving at {v:.4g} m/s (input_checks.max_contact_speed_m_s {self.vmax:g})"
        if not w <= self.wmax:
            return f"tool frame turning at {w:.4g} rad/s (input_checks.max_contact_rate_rad_s {self.wmax:g})"
        if self.last is not None:
            t0, X0, _ = self.last
            p0 = X0.translation
            jump, allowed = norm(p - p0), self.vmax * max(ns - t0, 0) * 1e-9 + self.jump_margin
            if jump > allowed:
                return (
                    f"tool frame {jump:.4g} m from its last accepted position, more than {allowed:.4g} m "
                    "(input_checks.max_contact_speed_m_s × the stamp gap + contact_jump_margin_m)"
                )
        self.last = (ns, X.copy(), np.array(twist, dtype=float))
        return None

    def predicted(self, ns: int, max_ahead_ns: int | None = None) -> tuple[pin.SE3, np.ndarray] | None:
        """The last plausible state carried on at its twist to stamp ns, or for at most
        max_ahead_ns and standing there (None before one)."""
        if self.last is None:
            return None
        t0, X0, tw = self.last
        h = max(ns - t0, 0) * 1e-9
        stands = max_ahead_ns is not None and ns - t0 > max_ahead_ns
        if stands:
            h = max_ahead_ns * 1e-9
        X = pin.SE3(pin.exp3(tw[3:] * h) @ X0.rotation, X0.translation + tw[:3] * h)
        return X, (np.zeros(6) if stands else tw.copy())
