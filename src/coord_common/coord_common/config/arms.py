"""The arms: which robot, where, on which grasp, from which seed and mode."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from coord_common.config.errors import ConfigError
from coord_common.config.hardware import HARDWARE, HardwareSpec
from coord_common.config.pose import POSE, PoseSpec
from coord_common.config.readers import Bool, Context, MappingOf, Nullable, Ref, String, Vector
from coord_common.config.robots import RobotSpec
from coord_common.config.schema import Key, Section, key


def _grasp_free(grasp: str, path: str, ctx: Context) -> None:
    if any(a.grasp == grasp for a in ctx.earlier.values()):
        raise ConfigError(path, f"grasp {grasp!r} is taken by another arm")


def _cooperative_needs_grasp(mode: str, path: str, ctx: Context) -> None:
    if mode == "cooperative" and not ctx.section["grasped"]:
        raise ConfigError(path, "an arm that does not grasp the object cannot start cooperative")


def _offset_only_when_free(offset: Any, path: str, ctx: Context) -> None:
    if offset is not None and ctx.section["grasped"]:
        raise ConfigError(path, "an arm grasping at start starts on its grasp frame")


def _arm_name(name: str) -> str | None:
    # Arm names become ROS topic and node name parts.
    if not (name.isidentifier() and name.isascii()):
        return "an arm name must be a valid ROS name part (letters, digits, _)"
    return None


@dataclass(frozen=True)
class ArmSpec:
    name: str
    robot: RobotSpec = key(
        Ref(lambda ctx: ctx.scenario["robots_file"], "robot", "known", value=True),
        doc="a robot of the registry: `iiwa14`, `ur5e`, …",
    )
    base: PoseSpec = key(POSE, doc="base pose in the world")
    grasp: str = key(
        Ref(lambda ctx: ctx.scenario["object"].grasps, "grasp frame", "object has"),
        doc="its grasp frame on the object; one arm per grasp",
        check=_grasp_free,
    )
    seed: np.ndarray = key(
        Vector(lambda ctx: len(ctx.section["robot"].torque_limits), "rad", n_doc="n (the robot's joints)"),
        doc="IK seed for the initial posture, and the null-space rest posture",
    )
    start_mode: str = key(  # cooperative (44) | independent (46)
        String(("cooperative", "independent")),
        "cooperative",
        "the arm's mode at start (docs/modes.md)",
        check=_cooperative_needs_grasp,
        init_default=True,
    )
    grasped: bool = key(Bool(), True, "attached to the object at start; `cooperative` needs it", init_default=True)
    start_offset: PoseSpec | None = key(  # tool pose in the grasp frame at start (None: on it)
        Nullable(POSE),
        None,
        "with `grasped: false`: the tool's start pose in its grasp frame (`position: [0, 0, -0.1]` is 0.1 m back)",
        check=_offset_only_when_free,
        init_default=True,
    )
    hardware: HardwareSpec = field(
        default=HardwareSpec(),
        metadata={"key": Key(HARDWARE, {}, "what the arm's real driver expects; preset by `driver_profile`")},
    )


ARM = Section.of(ArmSpec, named=True)
ARMS = MappingOf(ARM, placeholder="a", non_empty=True, name_rule=_arm_name)
