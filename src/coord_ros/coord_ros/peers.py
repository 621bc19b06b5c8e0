"""Starting a loop: wait until every peer is seen, then let discovery settle."""

from __future__ import annotations

import time

from rclpy.clock import Clock, ClockType


def steady_clock() -> Clock:
    """The clock of start-up polls, timeouts and a driver's cycle: wall time, never
    /clock (with use_sim_time a ROS-time timer would wait for the /clock that only a
    running graph publishes)."""
    return Clock(clock_type=ClockType.STEADY_TIME)


class PeerGate:
    """Opens once `ready` has held for `settle_s` of wall time without a break."""

    def __init__(self, settle_s: float):
        self.settle_s = settle_s
        self._since: float | None = None
        self.open = False

    def update(self, ready: bool, now: float | None = None) -> bool:
        """Feed the current readiness; returns True on the call that opens the gate."""
        if self.open:
            return False
        now = time.monotonic() if now is None else now
        if not ready:
            self._since = None
        elif self._since is None:
            self._since = now
        elif now - self._since >= self.settle_s:
            self.open = True
            return True
        return False
