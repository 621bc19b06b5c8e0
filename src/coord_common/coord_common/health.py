"""A node's health, as it reports it on /diagnostics, without middleware.

Levels as diagnostic_msgs/DiagnosticStatus (REP 107's diagnostics): OK, WARN
(degraded: the node does its job, but something went wrong on the way: holds,
rejected input, missed or stale commands), ERROR (it cannot do its job now),
STALE (no data). Each node's core counters are turned into one Health by a
function of its package; coord_ros.diagnostics publishes it. Like
diagnostic_updater's DiagnosticStatusWrapper.mergeSummary, the level is the
worst of what was found and the message lists what was found at that level
first.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

OK, WARN, ERROR, STALE = 0, 1, 2, 3
LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR", STALE: "STALE"}


def format_value(v: Any) -> str:
    """A KeyValue's string: booleans as true/false, floats to 6 significant digits."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if v is None:
        return "none"
    if isinstance(v, float):
        return f"{v:.6g}" if math.isfinite(v) else str(v)
    return str(v)


@dataclass
class Health:
    """What a node says of itself: `what` it is, the level, a one-line message,
    and key/value details (flat, ordered)."""

    what: str
    ok_message: str = "ok"
    values: dict[str, str] = field(default_factory=dict)
    problems: list[tuple[int, str]] = field(default_factory=list)

    def add(self, key: str, value: Any) -> None:
        self.values[key] = format_value(value)

    def add_all(self, values: Mapping[str, Any], prefix: str = "") -> None:
        """Nested mappings flattened with '/' (e.g. left/age_max)."""
        for k, v in values.items():
            if isinstance(v, Mapping):
                self.add_all(v, f"{prefix}{k}/")
            else:
                self.add(prefix + str(k), v)

    def warn(self, text: str) -> None:
        self.problems.append((WARN, text))

    def error(self, text: str) -> None:
        self.problems.append((ERROR, text))

    def stale(self, text: str) -> None:
        self.problems.append((STALE, text))

    @property
    def level(self) -> int:
        return max((lvl for lvl, _ in self.problems), default=OK)

    @property
    def message(self) -> str:
        if not self.problems:
            return self.ok_message
        ordered = sorted(self.problems, key=lambda p: -p[0])  # stable: worst first, then as found
        return "; ".join(text for _, text in ordered)


def count_text(counts: Mapping[str, int]) -> str:
    """'left/joint_states: 2, left/command: 1' (the non-zero entries)."""
    return ", ".join(f"{k}: {n}" for k, n in counts.items() if n)
