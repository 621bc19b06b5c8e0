"""A bound on how fast a joint torque may change: |τ_k − τ_{k−1}| ≤ L per joint per step.

Used on what an arm module commands and, as a driver's last line, on what the bridge
applies (`fault_response.torque_slew_Nm`, docs/safety.md). The first torque of a
stream has nothing to be limited against and passes as it is: a run starts from the
law's first torque, not from zero (a robot taken from its brakes into torque control
is released with the torque that holds it). A switch of law (a hold beginning, the
coordinator's commands returning) is then ramped at L per step.
"""

from __future__ import annotations

import numpy as np


class SlewLimiter:
    """Per step: `limit(tau)` returns τ moved at most `max_step` from the last output
    on every joint, and counts the steps it changed (`limited_steps`)."""

    def __init__(self, max_step: float, limits: np.ndarray | None = None):
        if not max_step > 0:
            raise ValueError(f"a torque slew limit must be positive, got {max_step!r}")
        self.max_step = float(max_step)
        # With the actuator limits, the reference is what the actuator applied (clipped),
        # so a command beyond a limit is not followed out of it.
        self.limits = None if limits is None else np.asarray(limits, dtype=float)
        self._lower = None if limits is None else -self.limits  # made once: clip(x, lower, limits) per step
        self.last: np.ndarray | None = None
        self.limited_steps = 0
        self.largest_cut = 0.0  # N·m: the most taken off one joint in one step

    def limit(self, tau: np.ndarray) -> tuple[np.ndarray, bool]:
        tau = np.asarray(tau, dtype=float)
        last = self.last
        if last is None or last.shape != tau.shape:
            out, limited = tau, False
        else:
            # Against what the actuator will apply: a command that stays beyond a limit is no step.
            # ndarray.clip is what np.clip calls (the same numbers), without its ~2 us of dispatch
            d = (tau if self.limits is None else tau.clip(self._lower, self.limits)) - last
            # A step at the bound, rounded (last + L − last), is not a cut: 1e-9 N·m of slack.
            over = np.abs(d) > self.max_step + 1e-9
            limited = bool(over.any())
            out = tau  # untouched when within the bound: bit for bit what came in
            if limited:
                out = np.where(over, last + np.sign(d) * self.max_step, tau)
                # Rounded, last + L can lie an ulp beyond L from last: step it back (the report measures out - last).
                past = np.abs(out - last) > self.max_step
                if past.any():
                    out = np.where(past, np.nextafter(out, last), out)
                self.limited_steps += 1
                self.largest_cut = max(self.largest_cut, float(np.max(np.abs(out - tau))))
        self.last = out if self.limits is None else out.clip(self._lower, self.limits)
        return out, limited

    def reset(self) -> None:
        self.last = None
