"""Percentiles of per-step figures in constant memory and time, for live diagnostics.

A node's /diagnostics (1 Hz) reported percentiles of every step so far: np.percentile over
a list that grows each step costs O(steps) each second (an hour at 1 kHz: 3.6 million
values), and its first call imports numpy.ma lazily (12-20 ms here: a stalled cycle in
the middle of a realtime run). Counting values instead (integers, or durations in whole
microseconds) keeps both small (the command ages were counted per age already); the
percentile is np.percentile's (linear interpolation between the two nearest ranks) of
the counted values.
"""

from __future__ import annotations

import numpy as np


def percentile_of_counts(values: np.ndarray, counts: np.ndarray, q: float) -> float | None:
    """np.percentile(np.repeat(values, counts), q) without the repeat; `values` ascending."""
    n = int(counts.sum())
    if n == 0:
        return None
    h = (n - 1) * q / 100.0
    lo = int(np.floor(h))
    cum = np.cumsum(counts)
    i = int(np.searchsorted(cum, lo, side="right"))  # the value at rank lo (0-based)
    j = int(np.searchsorted(cum, min(lo + 1, n - 1), side="right"))
    a, b = float(values[i]), float(values[j])
    return a + (h - lo) * (b - a)


class DurationCounts:
    """Durations counted in whole microseconds from `min_s` to `max_s` (outside, in the
    first or last count, reported as that bound): percentiles to 1 us. A percentile
    reads only the span between the shortest and the longest count (a few thousand
    entries, not the whole range: scanning it all took 1.2 ms per call here)."""

    def __init__(self, min_s: float = -0.1, max_s: float = 0.1):
        self._lo = int(round(min_s * 1e6))
        self._n = int(round(max_s * 1e6)) - self._lo
        self.counts = np.zeros(self._n + 1, dtype=np.int64)
        self._first, self._last = self._n + 1, -1  # the span of indices counted

    def add(self, seconds: float) -> None:
        i = min(max(int(round(seconds * 1e6)) - self._lo, 0), self._n)
        self.counts[i] += 1
        if i < self._first:
            self._first = i
        if i > self._last:
            self._last = i

    def __len__(self) -> int:
        return int(self.counts.sum())

    def percentile_us(self, q: float) -> float | None:
        if self._last < 0:
            return None
        span = self.counts[self._first : self._last + 1]
        nz = np.flatnonzero(span)
        return percentile_of_counts((nz + self._first + self._lo).astype(float), span[nz], q)


# A step's cycle (the bridge's wait for the commands in lockstep, its tick's lateness in
# realtime; the direct runner's step): counted to 1 us within these bounds.
CYCLE_MIN_S = -0.05
CYCLE_MAX_S = 0.5
