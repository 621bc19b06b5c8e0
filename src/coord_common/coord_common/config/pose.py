"""A pose {position, rpy}: base poses, grasp frames, tool offsets, targets."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from coord_common.config.readers import Vector
from coord_common.config.schema import Section, key
from coord_common.se3 import pose_from_xyz_rpy


@dataclass(frozen=True)
class PoseSpec:
    position: np.ndarray = key(Vector(3, "m"), [0.0, 0.0, 0.0], "translation")
    rpy: np.ndarray = key(Vector(3, "rad"), [0.0, 0.0, 0.0], "roll, pitch, yaw about the fixed x, y, z axes (URDF)")

    def se3(self) -> pin.SE3:
        return pose_from_xyz_rpy(self.position, self.rpy)


POSE = Section.of(PoseSpec, expand=False, doc_type="`{position, rpy}`")
