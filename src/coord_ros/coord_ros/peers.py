"""Starting a loop: wait until every peer is seen, then let discovery settle; and
telling when the driver has stopped (DriverWatch)."""

from __future__ import annotations

import time

from rclpy.clock import Clock, ClockType

from coord_ros.params import Param, nonnegative


def driver_lost(signs: str) -> Param:
    """`driver_lost_s`: exit once the driver has been silent this long (DriverWatch)."""
    return Param(
        "driver_lost_s",
        "double",
        3.0,
        f"once the run has started, exit (code 0, one log line) when {signs} "
        "for this long (wall time, s); 0: wait forever, saying so every 10 s",
        nonnegative,
    )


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


class DriverWatch:
    """Has the driver stopped? Fed with each sign of it (its /clock, its joint states, or
    what they cause), in wall time: once the run has started, a silence longer than
    `lost_s` is a lost driver (0: never; the node waits, and says so now and then)."""

    def __init__(self, lost_s: float):
        if lost_s < 0.0:
            raise ValueError("lost_s must be >= 0 (0: wait forever)")
        self.lost_s = lost_s
        self.last: float | None = None  # wall time of the newest sign; None: the run has not started

    def seen(self, now: float | None = None) -> None:
        self.last = time.monotonic() if now is None else now

    def silence(self, now: float | None = None) -> float:
        """Seconds since the newest sign (0 before the run started)."""
        if self.last is None:
            return 0.0
        return (time.monotonic() if now is None else now) - self.last

    def lost(self, now: float | None = None) -> bool:
        return self.lost_s > 0.0 and self.silence(now) > self.lost_s


class TopicSpeakers:
    """Who speaks on a subscription's topic, against who may: its owner alone.

    rclpy gives no publisher GID with a message, so without DDS security (SROS2
    access control) a message's sender cannot be told from the message itself. What
    can be known is who publishes on the topic. It is as it should be while it has
    exactly one publisher (and, when `owner` is given, that publisher is the node of
    that name in this node's namespace). The publisher count is read per message
    (under a microsecond); the graph is queried only when it changes.

    State topics that change modes or membership are `strict`: nothing on them is used
    while a stranger publishes. On control topics a stranger is reported once per
    change, and each message is still checked on its own: they cannot be told apart
    from the owner's, and blocking the topic would stop the loop (docs/safety.md)."""

    def __init__(self, node, subscription, owner: str | None = None, strict: bool = False):
        self.node, self.sub, self.strict = node, subscription, strict
        ns = node.get_namespace().rstrip("/")
        self.owner = None if owner is None else f"{ns}/{owner}"
        self._count: int | None = None
        self._alone = True
        self.speakers: list[str] = []  # fully qualified names of the publishers, at the last change
        self.stranger_seen = 0  # times a stranger was found speaking

    def alone(self) -> bool:
        """Whether the owner is the topic's only publisher (as far as the graph tells)."""
        n = self.sub.get_publisher_count()
        if n != self._count:
            was = self._alone
            self._alone = self._judge(n)
            if was and not self._alone:
                self.stranger_seen += 1
                self.node.get_logger().error(f"{self.sub.topic_name}: {self.why_not()}")
            elif self._alone and not was:
                self.node.get_logger().info(f"{self.sub.topic_name}: its owner is its only publisher again")
        return self._alone

    def trusted(self) -> bool:
        """Whether a message on the topic may be used (a strict topic: only while alone)."""
        return self.alone() or not self.strict

    def _judge(self, n: int) -> bool:
        infos = self.node.get_publishers_info_by_topic(self.sub.topic_name)
        # A publisher whose node is not discovered yet is named _NODE_NAME_UNKNOWN_: not
        # known yet, judged again at the next message (at start-up the owner's first
        # transient-local notice can come before its name).
        self.speakers = sorted(
            f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in infos if i.node_name != "_NODE_NAME_UNKNOWN_"
        )
        if len(self.speakers) == n:  # the graph has caught up with the match count: final
            self._count = n
        if n > 1:
            return False
        return self.owner is None or not self.speakers or self.speakers == [self.owner]

    def why_not(self) -> str:
        who = ", ".join(self.speakers) or "unknown nodes"
        want = self.owner or "one publisher"
        then = "ignored while so" if self.strict else "each message still checked on its own"
        return f"{len(self.speakers)} publishers ({who}) where only {want} may speak: {then}"
