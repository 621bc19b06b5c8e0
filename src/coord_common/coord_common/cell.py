"""A scenario's arms in their initial posture, and tool targets on the object
(shared by the simulator, the arm modules, the sequencer and the tests)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from coord_common.arm_model import ArmModel
from coord_common.config import Scenario, TargetSpec
from coord_common.se3 import make_pose
from coord_common.trajectory import SE3Trajectory, joint_trajectory_of


def initial_grasp_pose(scenario: Scenario, arm: str):
    """World pose of an arm's grasp frame with the object at its initial pose (and
    its joints at their initial coordinates)."""
    return scenario.object.initial_pose.se3() * scenario.object.grasp_in_root(scenario.arms[arm].grasp)


def initial_tool_pose(scenario: Scenario, arm: str) -> pin.SE3:
    """Where the arm's tool frame starts: on its grasp frame, or `start_offset` from it."""
    X = initial_grasp_pose(scenario, arm)
    off = scenario.arms[arm].start_offset
    return X if off is None else X * off.se3()


def initial_joint_positions(scenario: Scenario, arm: str, model: ArmModel | None = None) -> np.ndarray:
    """Joint angles that put the arm's tool frame at its start pose (IK from the seed)."""
    spec = scenario.arms[arm]
    model = model or ArmModel(spec, scenario.gravity)
    return model.solve_ik(initial_tool_pose(scenario, arm), spec.seed)


def target_pose(scenario: Scenario, target: TargetSpec, event_time: float) -> pin.SE3:
    """World pose of a scheduled tool target: a world pose, or a grasp frame on the
    object at its desired pose, backed off `standoff` along the grasp's -z."""
    if target.pose is not None:
        return target.pose.se3()
    t = event_time if target.object_time is None else target.object_time
    d = SE3Trajectory.from_waypoints(scenario.waypoints).sample(t)
    joints = joint_trajectory_of(scenario.waypoints)
    q = None if joints is None else joints.sample(t).position
    X = make_pose(d.position, d.rotation) * scenario.object.grasp_in_root(target.grasp, q)
    return X * make_pose(np.array([0.0, 0.0, -target.standoff]), np.eye(3))
