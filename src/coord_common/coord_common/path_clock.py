"""The path's own time: where along x_d the coordinator is, apart from the run's time.

Normally the path time τ is the run's time t. A hold stops it (τ frozen, so x_d
stands still: the object is held where the path was), and a resume restarts it
smoothly: its rate r = dτ/dt rises from 0 to 1 over the ramp as the quintic
10u³ − 15u⁴ + 6u⁵, so x_d starts from rest (ẋ_d = X'(τ) r, ẍ_d = X''(τ) r² + X'(τ) ṙ:
no jump in the desired velocity or acceleration). A stop is the same ramp the other
way: from the rate it has to 0 (the path goes on T·r₀/2 further), then held. A stop
during a resume starts with the resume's ṙ (a quintic Hermite term, so that ṙ, and with
it ẍ_d, does not jump); a resume during a stop waits for the stop to end, then rises
from rest (turning it mid-way would need a slope the resume's ramp cannot follow).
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


def _slope_term(u: float) -> tuple[float, float, float]:
    """h(u) = u(1 − u)³(1 + 3u) (slope 1 at 0, flat at 1, ≥ 0), its integral and its slope."""
    return (
        u - 6.0 * u**3 + 8.0 * u**4 - 3.0 * u**5,
        0.5 * u**2 - 1.5 * u**4 + 1.6 * u**5 - 0.5 * u**6,
        1.0 - 18.0 * u**2 + 32.0 * u**3 - 15.0 * u**4,
    )


_PEAK_SAMPLES = [i / 64 for i in range(65)]  # where a stop's r is looked at for its peak


class PathClock:
    def __init__(self):
        self.mode = RUN
        self._t0 = 0.0  # run time of the last change
        self._tau0 = 0.0  # path time then (RUN: tau = t - offset)
        self._offset = 0.0  # RUN: t - tau (the time the path has stood still so far)
        self._ramp_s = 0.0
        self._r0 = 0.0  # RAMP, STOP: the rate the ramp starts from
        self._d0 = 0.0  # STOP: dr/du it starts with (the resume's ṙ times the stop's time)
        self._resume_after_stop = 0.0  # a resume asked for during a stop: its ramp, once at rest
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
        T, r0, d0 = self._ramp_s, self._r0, self._d0
        r1 = 1.0 if self.mode == RAMP else 0.0
        u = min(max((t - self._t0) / T, 0.0), 1.0)
        if u >= 1.0:  # the ramp has run: at full rate from here, or held where it stopped
            tau_end = self._tau0 + T * (0.5 * (r0 + r1) + 0.1 * d0)
            if r1 == 1.0:
                self.mode = RUN
                self._offset = self._t0 + T - tau_end
            else:
                self.mode, self._t0, self._tau0, self._d0 = HOLD, self._t0 + T, tau_end, 0.0
                self.changes.append((self._t0, HOLD, tau_end))
                if self._resume_after_stop:
                    ramp, self._resume_after_stop = self._resume_after_stop, 0.0
                    self.resume(self._t0, ramp)
            return self.at(t)
        s, S, ds = _blend(u)
        h, H, dh = _slope_term(u)
        return (
            self._tau0 + T * (r0 * u + (r1 - r0) * S + d0 * H),
            r0 + (r1 - r0) * s + d0 * h,
            ((r1 - r0) * ds + d0 * dh) / T,
        )

    def hold(self, t: float) -> float:
        """Stop the path at run time t; returns the path time it stands at."""
        tau, _, _ = self.at(t)
        self.mode, self._t0, self._tau0, self._d0, self._resume_after_stop = HOLD, t, tau, 0.0, 0.0
        self.changes.append((t, HOLD, tau))
        return tau

    def resume(self, t: float, ramp_s: float) -> None:
        """Start the path again from where it stands, reaching full rate after ramp_s."""
        if ramp_s <= 0.0:
            raise ValueError("ramp_s must be > 0")
        if self.mode == STOP:  # stopping: at rest first (see the module's docstring)
            self._resume_after_stop = ramp_s
            return
        if self.mode != HOLD:
            return
        self.mode, self._t0, self._ramp_s, self._r0, self._d0 = RAMP, t, ramp_s, 0.0, 0.0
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
        tau, r, rdot = self.at(t)
        self.mode, self._t0, self._tau0, self._ramp_s, self._r0 = mode, t, tau, ramp_s, r
        # A resume's rising rate carried on: no jump in ṙ; scaled down only if r would pass 1
        # (with a stop shorter than 0.4 of the resume's ramp, as the coordinator's, it is not).
        d0 = rdot * ramp_s if mode == STOP else 0.0
        peak = max(r * (1.0 - _blend(u)[0]) + d0 * _slope_term(u)[0] for u in _PEAK_SAMPLES) if d0 > 0 else r
        if peak > 1.0:  # r at 1 already (rounded past it at a ramp's end): nothing left to rise
            d0 = d0 * max(0.0, 1.0 - r) / (peak - r) if peak > r else 0.0
        self._d0 = d0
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
        self.mode, self._t0, self._tau0, self._d0, self._resume_after_stop = HOLD, t, tau, 0.0, 0.0
        self.changes.append((t, HOLD, tau))
