"""Is the coordinator alive? DDS liveliness of its `coordinator/group` publisher.

The coordinator's `coordinator/group` publisher (latched membership, written only when
the group changes) offers AUTOMATIC liveliness with a lease of `COORDINATOR_LEASE_S`
(GROUP_PUB_QOS: STATE_QOS plus the lease). Its DDS participant asserts it whether or
not it writes, so a killed coordinator process (kill -9: no goodbye) is declared not
alive one lease after its last assertion. An arm module watches it with a second
subscription on that topic that requests a finite lease (a subscription with the
default QoS, infinite lease, gets no liveliness events); its data subscription keeps
the state topics' QoS, so a publisher without a lease (the CLI's default) still matches
it and is still checked and reported (docs/safety.md). The watched topic carries no
data per step: before, the watcher was on `<arm>/command`, and took every command a
second time (rclpy on Jazzy has no content filter to drop it), an executor event per
arm and step on the control path.

Besides the events, `poll()` notices the publisher leaving the graph (a node that
exits cleanly, or is destroyed in-process).

Inside one process (the in-process runner: every node in one context, one DDS
participant) the events do not mean what they mean between processes: seen here
(rmw_fastrtps_cpp, Jazzy), a publisher of the same participant that is alive but has
not written for a lease is reported "not alive". So a loss reported while a publisher
of our own participant is on the topic (its endpoint GID starts with the same 12-byte
participant prefix) is ignored; there the graph (`poll()`) tells a node that is gone,
and a process cannot be killed without us.
"""

from __future__ import annotations

from collections.abc import Callable

from rclpy.duration import Duration
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

from coord_ros.ros_io import STATE_QOS

COORDINATOR_LEASE_S = 0.3  # the publisher's lease: a dead coordinator is seen about this long after its last assertion
WATCH_LEASE_S = 0.5  # the watcher's requested lease: must be >= the publisher's, or the two never match
COORDINATOR_WATCHED_TOPIC = "coordinator/group"

# The coordinator's coordinator/group publisher.
GROUP_PUB_QOS = QoSProfile(
    history=STATE_QOS.history,
    depth=STATE_QOS.depth,
    reliability=STATE_QOS.reliability,
    durability=STATE_QOS.durability,
    liveliness=LivelinessPolicy.AUTOMATIC,
    liveliness_lease_duration=Duration(seconds=COORDINATOR_LEASE_S),
)
# The arm module's watcher: best effort, volatile, depth 1 (it drops what it gets), a finite lease.
COORDINATOR_WATCH_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
    liveliness=LivelinessPolicy.AUTOMATIC,
    liveliness_lease_duration=Duration(seconds=WATCH_LEASE_S),
)


class PublisherLiveliness:
    """Watches `topic`'s publishers (msg_type) for `node`: `on_lost()` once when the last
    alive one is lost (liveliness, or no publisher left after there was one), and
    `on_alive()` when one is alive again. `poll()` (from a timer) checks the graph."""

    def __init__(self, node, msg_type, topic: str, on_lost: Callable[[str], None], on_alive: Callable[[], None]):
        self._node = node
        self._on_lost, self._on_alive = on_lost, on_alive
        self.ignored_local_losses = 0  # "not alive" events for a publisher of our own participant
        self.alive = False  # a publisher has been seen alive and not lost since
        self.seen = False
        self.lost_count = 0
        self.sub = node.create_subscription(
            msg_type,
            topic,
            lambda _: None,
            COORDINATOR_WATCH_QOS,
            raw=True,
            event_callbacks=SubscriptionEventCallbacks(liveliness=self._on_liveliness),
        )

    def _on_liveliness(self, event) -> None:
        if event.alive_count > 0:
            self._set_alive()
        elif self.alive:
            if self._publisher_in_this_participant():
                self.ignored_local_losses += 1
                return
            how = "liveliness lost" if event.not_alive_count > 0 else "publisher gone"
            self._set_lost(how)

    def _publisher_in_this_participant(self) -> bool:
        return publisher_in_this_participant(self._node, self.sub)

    def poll(self) -> None:
        n = self.sub.get_publisher_count()
        if n > 0 and not self.seen:
            self._set_alive()
        elif n == 0 and self.alive:
            self._set_lost("publisher left the graph")

    def _set_alive(self) -> None:
        self.seen = True
        if not self.alive:
            self.alive = True
            self._on_alive()

    def _set_lost(self, how: str) -> None:
        self.alive = False
        self.lost_count += 1
        self._on_lost(how)


def publisher_in_this_participant(node, sub) -> bool:
    """Is a publisher of `sub`'s topic in our own DDS participant (this process's context)?
    There a "not alive" liveliness event does not mean a dead peer (module docstring)."""
    topic = sub.topic_name
    mine = [
        bytes(i.endpoint_gid)[:12]
        for i in node.get_subscriptions_info_by_topic(topic)
        if i.node_name == node.get_name() and i.node_namespace == node.get_namespace()
    ]
    return bool(mine) and any(bytes(i.endpoint_gid)[:12] in mine for i in node.get_publishers_info_by_topic(topic))
