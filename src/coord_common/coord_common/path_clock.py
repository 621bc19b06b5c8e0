"""The path's own time: where along x_d the coordinator is, apart from the run's time.

Normally the path time τ is the run's time t. A hold stops it (τ frozen, so x_d
stands still: the object is held where the path was), and a resume restarts it
smoothly: its rate r = dτ/dt rises from 0 to 1 over the ramp as the quintic
10u³ − 15u⁴ + 6u⁵, so x_d starts from rest (ẋ_d = X'(τ) r, ẍ_d = X''(τ) r² + X'(τ) ṙ:
no jump in the desired velocity or acceleration). A stop is the same ramp the other
way: from the rate it has to 0 (the path goes on T·r₀/2 further), then held.
"""

from __future__ import annotations

RUN, HOLD, RAMP, STOP = "run", "hold", "ramp", "stop"


def _blend(u: float) -> tuple[float, float, float]:
    """The quintic s(u) = 10u³ − 15u⁴ + 6u⁵ (0 → 1, flat at both ends), its integral and its slope."""
    return (
        10.0 * u**3 - 15.0 * u**4 + 6.0 * u**5,
        2.5 * u**4 - 3.0 * u**5 + u**6,
        30.0 * u**2 - 60.0 * u**3 + 30.0 * u**4,
    )


class PathClock:
    def __init__(self):
        self.mode = RUN
        self._t0 = 0.0  # run time of the last change
        self._tau0 = 0.0  # path time then (RUN: tau = t - offset)
        self._offset = 0.0  # RUN: t - tau (the time the path has stood still so far)
        self._ramp_s = 0.0
        self._r0 = 0.0  # RAMP, STOP: the rate the ramp starts from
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
        T, r0 = self._ramp_s, self._r0
        r1 = 1.0 if self.mode == RAMP else 0.0
        u = min(max((t - self._t0) / T, 0.0), 1.0)
        if u >= 1.0:  # the ramp has run: at full rate from here, or held where it stopped
            tau_end = self._tau0 + T * 0.5 * (r0 + r1)
            if r1 == 1.0:
                self.mode = RUN
                self._offset = self._t0 + T - tau_end
            else:
                self.mode, self._t0, self._tau0 = HOLD, self._t0 + T, tau_end
                self.changes.append((self._t0, HOLD, tau_end))
            return self.at(t)
        s, S, ds = _blend(u)
        return self._tau0 + T * (r0 * u + (r1 - r0) * S), r0 + (r1 - r0) * s, (r1 - r0) * ds / T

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
        if self.mode == STOP:  # stopping: rise again from the rate it has
            self._ramp_from(t, ramp_s, RAMP)
            return
        if self.mode != HOLD:
            return
        self.mode, self._t0, self._ramp_s, self._r0 = RAMP, t, ramp_s, 0.0
        self.changes.append((t, RAMP, self._tau0))

    def stop(self, t: float, ramp_s: float) -> None:
        """Bring the path to rest from run time t, its rate falling from what it is to 0
        over ramp_s (x_d decelerates smoothly), then held. Held or stopping already: no change."""
        if ramp_s <= 0.0:
            raise ValueError("ramp_s must be > 0")
        if self.mode in (HOLD, STOP):
            return
        self._ramp_from(t, ramp_s, STOP)

    def _ramp_from(self, t: float, ramp_s: float, mode: str) -> None:
        tau, r, _ = self.at(t)
        self.mode, self._t0, self._tau0, self._ramp_s, self._r0 = mode, t, tau, ramp_s, r
        self.changes.append((t, mode, tau))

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
