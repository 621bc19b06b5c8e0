"""Driver stamps back to the simulator's time (ROS-free).

Behind a stand-in driver with its own clock (`sim.clock`: an offset base, per-arm
skew, jitter) every stamp the arm modules and the coordinator write is that
driver's; the bridge records each joint state with the simulator's time k·dt as
log time and the driver's stamp in its header. The evaluation works in k·dt (the
truth's time): `StampMap` maps a driver stamp to the step it belongs to.
"""

from __future__ import annotations

import bisect

from coord_common.config import Scenario


def driver_clock_is_sim(scenario: Scenario) -> bool:
    """Stamps are k·dt already (`sim.clock` at its defaults): nothing to map."""
    c = scenario.sim.clock
    return c.stamps == "sim" and c.jitter_s == 0.0 and not any(c.skew_s.values())


class StampMap:
    """From (driver stamp, k·dt) pairs: a stamp seen maps exactly; another one (the
    group's stamp 0 before the first step) keeps its distance to the nearest seen."""

    def __init__(self, pairs: dict[int, int]):
        self._exact = dict(pairs)
        self._keys = sorted(self._exact)

    def __bool__(self) -> bool:
        return bool(self._keys)

    def __call__(self, ns: int) -> int:
        hit = self._exact.get(ns)
        if hit is not None or not self._keys:
            return ns if hit is None else hit
        i = bisect.bisect_left(self._keys, ns)
        near = [self._keys[j] for j in (i - 1, i) if 0 <= j < len(self._keys)]
        d = min(near, key=lambda x: abs(x - ns))
        return self._exact[d] + (ns - d)
