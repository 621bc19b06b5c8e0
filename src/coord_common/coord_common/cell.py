"""A scenario's arms in their initial grasping posture (shared by the
simulator, the arm modules and the tests)."""

from __future__ import annotations

import numpy as np

from coord_common.arm_model import ArmModel
from coord_common.config import Scenario


def initial_grasp_pose(scenario: Scenario, arm: str):
    """World pose of an arm's grasp frame with the object at its initial pose."""
    return scenario.object.initial_pose.se3() * scenario.object.grasps[scenario.arms[arm].grasp].se3()


def initial_joint_positions(scenario: Scenario, arm: str, model: ArmModel | None = None) -> np.ndarray:
    """Joint angles that put the arm's tool frame on its grasp frame (IK from the seed)."""
    spec = scenario.arms[arm]
    model = model or ArmModel(spec, scenario.gravity)
    return model.solve_ik(initial_grasp_pose(scenario, arm), spec.seed)
