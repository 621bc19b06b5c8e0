"""The desired object path: waypoints joined by minimum-jerk, rest-to-rest segments.

Each waypoint gives the root part's pose and, for a parts-matching object, each
moving joint's coordinate (a joint a waypoint leaves out keeps the previous
waypoint's value; at the first, its initial value)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from coord_common.config.errors import ConfigError
from coord_common.config.objects import waypoint_joint_check
from coord_common.config.readers import Context, ListOf, MappingOf, Number, Vector
from coord_common.config.schema import Key, Section, key


@dataclass(frozen=True)
class WaypointSpec:
    time: float = key(Number("s", nonneg=True), doc="since the start; increasing, the first 0")
    position: np.ndarray = key(Vector(3, "m"), doc="object frame origin in the world")
    rpy: np.ndarray = key(Vector(3, "rad"), [0.0, 0.0, 0.0], "object frame orientation in the world")
    joints: dict[str, float] = field(  # joint name -> coordinate (rad or m), every moving joint, in order
        default_factory=dict,
        metadata={
            "key": Key(
                MappingOf(
                    Number("rad or m"), placeholder="j", keys=lambda ctx: ctx.scenario["object"].joint_names
                ),
                {},
                "each moving object joint's coordinate (docs/parts.md)",
                default_doc="the previous waypoint's; at the first, the joint's `initial`",
            )
        },
    )

    @property
    def joint_values(self) -> np.ndarray:
        return np.array(list(self.joints.values()))


def _times(waypoints: tuple[WaypointSpec, ...], path: str, ctx: Context) -> None:
    for i in range(1, len(waypoints)):
        if waypoints[i].time <= waypoints[i - 1].time:
            raise ConfigError(f"{path}[{i}].time", "waypoint times must increase")
    if waypoints[0].time != 0.0:
        raise ConfigError(f"{path}[0].time", "the first waypoint must be at time 0")


def _fill_joints(v: dict[str, Any], ctx: Context) -> dict[str, Any]:
    obj = ctx.scenario["object"]
    previous = dict(zip(obj.joint_names, obj.tree.initial_joint_positions()))
    filled = []
    for i, w in enumerate(v["waypoints"]):
        joints = {j: w.joints.get(j, previous[j]) for j in obj.joint_names}
        waypoint_joint_check(obj, joints, f"trajectory.waypoints[{i}].joints")
        filled.append(replace(w, joints=joints))
        previous = joints
    return {"waypoints": tuple(filled)}


WAYPOINT = Section.of(WaypointSpec)
TRAJECTORY = Section(
    {
        "waypoints": Key(
            ListOf(WAYPOINT, non_empty=True),
            doc="world poses of the object frame, joined by minimum-jerk, rest-to-rest segments",
            check=_times,
        )
    },
    build=_fill_joints,
)
