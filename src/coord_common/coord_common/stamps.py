"""Step arithmetic on integer nanosecond stamps: step k is stamped k * dt_ns.

One place for the dt arithmetic every node and runner shares, so that stamps
compare exactly (never as floats)."""

from __future__ import annotations


class StepClock:
    """Steps of a fixed dt, as integer nanoseconds."""

    def __init__(self, dt_s: float):
        if not dt_s > 0.0:
            raise ValueError(f"dt must be > 0, got {dt_s!r}")
        self.dt = float(dt_s)
        self.dt_ns = int(round(dt_s * 1e9))

    def stamp(self, k: int) -> int:
        """Stamp of step k."""
        return k * self.dt_ns

    def steps_in(self, duration_s: float) -> int:
        """Number of whole steps in a duration."""
        return int(round(duration_s / self.dt))

    def steps_between(self, older_ns: int, newer_ns: int) -> float:
        """How many steps lie between two stamps (fractional when off the grid)."""
        return (newer_ns - older_ns) / self.dt_ns


def seconds(ns: int) -> float:
    """A stamp in seconds (the trajectory's time)."""
    return ns * 1e-9
