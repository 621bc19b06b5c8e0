"""Periodic /diagnostics of a node, as diagnostic_updater publishes them.

Every `diagnostic_updater.period` seconds (wall time, 1 s by default) a timer asks
the node for its Health (coord_common.health: built from its core's counters) and
publishes one diagnostic_msgs/DiagnosticStatus in a DiagnosticArray on the absolute
topic /diagnostics: named `<node fqn>: <what>`, with a hardware_id, a level (OK 0,
WARN 1, ERROR 2, STALE 3) and KeyValue details. The header stamp is the node's
newest step stamp (sim time, t_k = k dt, as every stamp here), so the recording,
which has it too, replays in step with the rest of the bag.

    self.diagnostics = NodeDiagnostics(self, self._health, "left", lambda: self.core.last_state_ns, self.rec)

The callback runs at 1 Hz off the control path: it only reads counters.
"""

from __future__ import annotations

from collections.abc import Callable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from coord_common.health import Health
from coord_ros.params import Param, positive
from coord_ros.ros_io import set_stamp

DIAGNOSTICS_TOPIC = "/diagnostics"  # absolute by convention: every node of every cell
# As diagnostic_updater and diagnostic_aggregator: reliable, volatile.
DIAGNOSTICS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
DIAGNOSTIC_PERIOD = Param(
    "diagnostic_updater.period",
    "double",
    1.0,
    "period of this node's /diagnostics (wall time, s), as diagnostic_updater's parameter",
    positive,
)
_LEVEL_BYTES = {lvl: bytes([lvl]) for lvl in range(4)}


def health_to_status(health: Health, node_fqn: str, hardware_id: str) -> DiagnosticStatus:
    return DiagnosticStatus(
        level=_LEVEL_BYTES[health.level],
        name=f"{node_fqn}: {health.what}",
        message=health.message,
        hardware_id=hardware_id,
        values=[KeyValue(key=k, value=v) for k, v in health.values.items()],
    )


class NodeDiagnostics:
    """Publishes `health()` on /diagnostics every period, and records what it
    publishes in the node's recording (coord_ros.recording.NodeRecording)."""

    def __init__(
        self,
        node,
        health: Callable[[], Health],
        hardware_id: str,
        stamp_ns: Callable[[], int | None],
        recording=None,
        period_s: float | None = None,
    ):
        self._node = node
        self._health = health
        self._hardware_id = hardware_id
        self._stamp_ns = stamp_ns
        self._rec = recording
        if period_s is None:  # the node's parameter when its table declares it
            name = DIAGNOSTIC_PERIOD.name
            period_s = node.get_parameter(name).value if node.has_parameter(name) else DIAGNOSTIC_PERIOD.default
        self.period_s = float(period_s)
        self._fqn = node.get_fully_qualified_name()
        self.publisher = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, DIAGNOSTICS_QOS)
        self._channel = recording.channel(DIAGNOSTICS_TOPIC, DiagnosticArray, DIAGNOSTICS_QOS) if recording else 0
        self.published = 0
        self.last: DiagnosticStatus | None = None
        self.timer = node.create_timer(self.period_s, self.update)

    def status(self) -> DiagnosticStatus:
        """The node's status now; a failing health callback is itself an ERROR."""
        try:
            health = self._health()
        except Exception as exc:  # diagnostics must never take the node down
            health = Health("diagnostics")
            health.error(f"health report failed: {type(exc).__name__}: {exc}")
        return health_to_status(health, self._fqn, self._hardware_id)

    def update(self, publish: bool = True) -> DiagnosticArray:
        """Publish (and record) the status now; the timer calls this, and a node may
        force it (the bridge does when the run is done; an arm module records its
        final counters as it is destroyed, `publish` False once rclpy has shut down)."""
        msg = DiagnosticArray()
        ns = int(self._stamp_ns() or 0)
        set_stamp(msg.header.stamp, ns)
        self.last = self.status()
        msg.status = [self.last]
        if publish:
            self.publisher.publish(msg)
        if self._rec:
            self._rec.record(self._channel, msg, ns)
        self.published += 1
        return msg

