"""Scenario files: loading, `--set` overrides, and validation.

Every scenario value lives in YAML under config/. `load_scenario` checks each
key's presence, type, shape and range, and raises `ConfigError` naming the
dotted key (e.g. ``arms.left.base.position``) so a bad file fails at start-up.
Each key is declared once, with its reader, default, check and meaning, on the
dataclass it fills (schema.py); docs.py generates docs/scenarios.md's table from
those declarations. Feasibility checks that need the arm models are in
coord_common.scenario_checks.
"""

from coord_common.config.arms import ArmSpec
from coord_common.config.control import ControllerSpec, CoordinatorSpec, DistributionSpec, SqueezeSpec
from coord_common.config.environment import SimSpec, TableSpec
from coord_common.config.errors import ConfigError
from coord_common.config.faults import FaultResponseSpec
from coord_common.config.hardware import ClockSpec, HardwareSpec
from coord_common.config.modes import EventSpec, ModesSpec, TargetSpec
from coord_common.config.objects import GraspSpec, JointSpec, ObjectSpec, ObjectTree, PartSpec, box_inertia
from coord_common.config.overrides import apply_overrides
from coord_common.config.pose import PoseSpec
from coord_common.config.robots import RobotSpec, load_robots
from coord_common.config.scenario import Scenario, load_scenario, parse_scenario
from coord_common.config.verdict import VerdictSpec
from coord_common.config.waypoints import WaypointSpec

__all__ = [
    "ArmSpec",
    "ClockSpec",
    "ConfigError",
    "ControllerSpec",
    "CoordinatorSpec",
    "DistributionSpec",
    "EventSpec",
    "FaultResponseSpec",
    "GraspSpec",
    "HardwareSpec",
    "JointSpec",
    "ModesSpec",
    "ObjectSpec",
    "ObjectTree",
    "PartSpec",
    "PoseSpec",
    "RobotSpec",
    "Scenario",
    "SimSpec",
    "SqueezeSpec",
    "TableSpec",
    "TargetSpec",
    "VerdictSpec",
    "WaypointSpec",
    "apply_overrides",
    "box_inertia",
    "load_robots",
    "load_scenario",
    "parse_scenario",
]
