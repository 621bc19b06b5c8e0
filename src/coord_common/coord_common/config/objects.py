"""The carried object: mass, shape, inertia, initial pose and grasp frames."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from coord_common.config.errors import ConfigError
from coord_common.config.pose import POSE, PoseSpec
from coord_common.config.readers import SPD, Context, MappingOf, Number, Vector
from coord_common.config.schema import Computed, Section, key


def box_inertia(mass: float, size: np.ndarray) -> np.ndarray:
    """Solid cuboid about its centre."""
    a, b, c = size
    return mass / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


def _solid_box(v: Mapping[str, Any], ctx: Context) -> np.ndarray:
    with np.errstate(over="ignore"):
        inertia = box_inertia(v["mass"], v["size"])
    if not np.all(np.isfinite(inertia)):
        raise ConfigError("object.inertia", "the solid box of this mass and size has no finite inertia: give inertia")
    return inertia


@dataclass(frozen=True)
class ObjectSpec:
    mass: float = key(Number("kg", positive=True), doc="the object's mass")
    size: np.ndarray = key(
        Vector(3, "m", positive=True), doc="box extents (the simulator's shape; the default inertia)"
    )
    com: np.ndarray = key(Vector(3, "m"), [0.0, 0.0, 0.0], "CoM in the object frame")
    inertia: np.ndarray = key(  # 3x3 about the CoM, object axes
        SPD(3), Computed(_solid_box, "solid box"), "about the CoM, object axes"
    )
    initial_pose: PoseSpec = key(POSE, doc="world pose of the object frame at start")
    grasps: dict[str, PoseSpec] = key(
        MappingOf(POSE, placeholder="g", non_empty=True),
        doc="grasp frames in the object frame; an arm's tool frame is made to coincide with its grasp frame",
    )


OBJECT = Section.of(ObjectSpec)
