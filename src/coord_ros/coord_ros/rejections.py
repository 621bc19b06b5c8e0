"""Rejecting bad input: one throttled log line per topic and period, and
per-topic counters for diagnostics and the report."""

from __future__ import annotations

import time


class Throttle:
    """Allows one log line per `period_s` per key, counting what it swallowed."""

    def __init__(self, period_s: float = 1.0):
        self.period = period_s
        self.last: dict[str, float] = {}
        self.count: dict[str, int] = {}

    def __call__(self, key: str) -> int | None:
        """The number of calls since the last allowed one, when a line is allowed now; else None."""
        now = time.monotonic()
        self.count[key] = self.count.get(key, 0) + 1
        if now - self.last.get(key, -1e9) >= self.period:
            self.last[key] = now
            n, self.count[key] = self.count[key], 0
            return n
        return None


class Rejections:
    """Counts rejected messages per topic and logs them, throttled, at error level."""

    def __init__(self, logger, period_s: float = 1.0):
        self.logger = logger
        self.throttle = Throttle(period_s)
        self.by_topic: dict[str, int] = {}

    @property
    def total(self) -> int:
        return sum(self.by_topic.values())

    def reject(self, topic: str, exc: Exception | str, consequence: str = "") -> None:
        """Count one rejected message on `topic` and log why (throttled)."""
        self.by_topic[topic] = self.by_topic.get(topic, 0) + 1
        n = self.throttle(topic)
        if n:
            tail = f"; {consequence}" if consequence else ""
            self.logger.error(f"rejected {topic} ({exc}){tail} [{n}x]")
