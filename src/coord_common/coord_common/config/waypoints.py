"""The desired object path: waypoints joined by minimum-jerk, rest-to-rest segments."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coord_common.config.errors import ConfigError
from coord_common.config.readers import Context, ListOf, Number, Vector
from coord_common.config.schema import Key, Section, key


@dataclass(frozen=True)
class WaypointSpec:
    time: float = key(Number("s", nonneg=True), doc="since the start; increasing, the first 0")
    position: np.ndarray = key(Vector(3, "m"), doc="object frame origin in the world")
    rpy: np.ndarray = key(Vector(3, "rad"), [0.0, 0.0, 0.0], "object frame orientation in the world")


def _times(waypoints: tuple[WaypointSpec, ...], path: str, ctx: Context) -> None:
    for i in range(1, len(waypoints)):
        if waypoints[i].time <= waypoints[i - 1].time:
            raise ConfigError(f"{path}[{i}].time", "waypoint times must increase")
    if waypoints[0].time != 0.0:
        raise ConfigError(f"{path}[0].time", "the first waypoint must be at time 0")


WAYPOINT = Section.of(WaypointSpec)
TRAJECTORY = Section(
    {
        "waypoints": Key(
            ListOf(WAYPOINT, non_empty=True),
            doc="world poses of the object frame, joined by minimum-jerk, rest-to-rest segments",
            check=_times,
        )
    }
)
