"""The path's own time: where along x_d the coordinator is, apart from the run's time.

Normally the path time τ is the run's time t. A hold stops it (τ frozen, so x_d
stands still: the object is held where the path was), and a resume restarts it
smoothly: its rate r = dτ/dt rises from 0 to 1 over the ramp as the quintic
10u³ − 15u⁴ + 6u⁵, so x_d starts from rest (ẋ_d = X'(τ) r, ẍ_d = X''(τ) r² + X'(τ) ṙ:
no jump in the desired velocity or acceleration).
"""

from __future__ import annotations

RUN, HOLD, RAMP = "run", "hold", "ramp"


class PathClock:
    def __init__(self):
        self.mode = RUN
        self._t0 = 0.0  # run time of the last change
        self._tau0 = 0.0  # path time then (RUN: tau = t - offset)
        self._offset = 0.0  # RUN: t - tau (the time the path has stood still so far)
        self._ramp_s = 0.0
        self.changes: list[tuple[float, str, float]] = []  # (run time, new mode, path time)

    @property
    def running(self) -> bool:
        return self.mode == RUN and self._offset == 0.0

    def at(self, t: float) -> tuple[float, float, float]:
        """(τ, r, ṙ) at run time t."""
        if self.mode == RUN:
            return t - self._offset, 1.0, 0.0
        if self.mode == HOLD:
            return self._tau0, 0.0, 0.0
        T = self._ramp_s
        u = min(max((t - self._t0) / T, 0.0), 1.0)
        if u >= 1.0:  # the ramp has run: at full rate from here
            self.mode = RUN
            self._offset = self._t0 + T - (self._tau0 + 0.5 * T)
            return self.at(t)
        tau = self._tau0 + T * (2.5 * u**4 - 3.0 * u**5 + u**6)
        r = 10.0 * u**3 - 15.0 * u**4 + 6.0 * u**5
        rdot = (30.0 * u**2 - 60.0 * u**3 + 30.0 * u**4) / T
        return tau, r, rdot

    def hold(self, t: float) -> float:
        """Stop the path at run time t; returns the path time it stands at."""
        tau, _, _ = self.at(t)
        self.mode, self._t0, self._tau0 = HOLD, t, tau
        self.changes.append((t, HOLD, tau))
        return tau

    def resume(self, t: float, ramp_s: float) -> None:
        """Start the path again from where it stands, reaching full rate after ramp_s."""
        if ramp_s <= 0.0:
            raise ValueError("ramp_s must be > 0")
        if self.mode != HOLD:
            return
        self.mode, self._t0, self._ramp_s = RAMP, t, ramp_s
        self.changes.append((t, RAMP, self._tau0))

    def move_hold(self, tau: float) -> None:
        """A held path stands at tau instead, from now on (the same hold: its change says so)."""
        if self.mode != HOLD:
            raise ValueError("move_hold: the path is not held")
        self._tau0 = tau
        t, _, _ = self.changes[-1]
        self.changes[-1] = (t, HOLD, tau)

    def start_at(self, t: float, tau: float) -> None:
        """Continue a run that was under way: at run time t the path stands at tau, held."""
        self.mode, self._t0, self._tau0 = HOLD, t, tau
        self.changes.append((t, HOLD, tau))
