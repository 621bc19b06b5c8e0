"""The whole scenario: its top-level keys, and loading a file."""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from coord_common.config.arms import ARMS, ArmSpec
from coord_common.config.checks import INPUT_CHECKS, InputChecksSpec
from coord_common.config.control import (
    CONTROLLER,
    COORDINATOR,
    DISTRIBUTION,
    ControllerSpec,
    CoordinatorSpec,
    DistributionSpec,
)
from coord_common.config.environment import ENVIRONMENT, SIM, SimSpec, TableSpec
from coord_common.config.errors import ConfigError
from coord_common.config.faults import FAULT_RESPONSE, FaultResponseSpec
from coord_common.config.hardware import PROFILES
from coord_common.config.modes import MODES, SCHEDULE, EventSpec, ModesSpec
from coord_common.config.objects import OBJECT, ObjectSpec, every_part_grasped
from coord_common.config.overrides import apply_overrides
from coord_common.config.readers import Context, Number, String, Vector
from coord_common.config.robots import DEFAULT_REGISTRY, RegistryFile, default_registry
from coord_common.config.schema import Computed, Key, Section
from coord_common.config.verdict import VERDICT, VerdictSpec
from coord_common.config.waypoints import TRAJECTORY, WaypointSpec
from coord_common.config.yaml_io import read_mapping_file

MAX_DT = 0.02  # s: coarser steps are too coarse for this law
MAX_STEPS = 2_000_000  # duration / dt: 33 min at 1 ms
# `name` becomes the output folder out/<name>/: a plain file name, no path.
NAME_CHARS = r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}"
NAME_PATTERN = r"(?!.*\.\.)" + NAME_CHARS


@dataclass(frozen=True)
class Scenario:
    name: str
    path: str
    dt: float
    duration: float
    gravity: np.ndarray
    object: ObjectSpec
    arms: dict[str, ArmSpec]
    waypoints: tuple[WaypointSpec, ...]
    controller: ControllerSpec
    sim: SimSpec
    distribution: DistributionSpec
    modes: ModesSpec
    table: TableSpec | None = None
    schedule: tuple[EventSpec, ...] = ()
    raw: dict = field(repr=False, default_factory=dict)
    coordinator: CoordinatorSpec = field(default_factory=CoordinatorSpec)
    input_checks: InputChecksSpec = field(default_factory=InputChecksSpec)
    verdict: VerdictSpec = field(default_factory=VerdictSpec)
    fault_response: FaultResponseSpec = field(default_factory=FaultResponseSpec)

    @property
    def arm_names(self) -> list[str]:
        return list(self.arms)


def _steps(duration: float, path: str, ctx: Context) -> None:
    dt = ctx.section["dt"]
    if duration < dt:
        raise ConfigError(path, f"{duration} s is shorter than one step (dt = {dt} s)")
    if duration / dt > MAX_STEPS:
        raise ConfigError(
            path,
            f"{duration} s at dt = {dt} s is {duration / dt:.3g} steps, more than the {MAX_STEPS:,} allowed: "
            "shorten the run or raise dt",
        )


ROOT = Section(
    {
        "name": Key(
            String(
                pattern=NAME_PATTERN,
                rule="must be a file name of letters, digits, _ . - (at most 64, no '..'): it names the output folder",
                what="file name",
            ),
            doc=f"the report's and the output folder's name: `{NAME_CHARS}`, no `..`",
        ),
        "dt": Key(Number("s", positive=True, maximum=MAX_DT), doc="control and simulation step"),
        "duration": Key(
            Number("s", positive=True),
            doc=f"simulated time: at least one step, at most {MAX_STEPS:,} steps (duration / dt)",
            check=_steps,
        ),
        "gravity": Key(Vector(3, "m/s²"), [0.0, 0.0, -9.81], "world gravity"),
        "robots_file": Key(
            RegistryFile(),
            Computed(default_registry, "the robot registry"),
            "the robot registry, relative to the scenario",
            default_doc=f"`{DEFAULT_REGISTRY}` if it exists, else the installed registry",
        ),
        "driver_profile": Key(
            String(PROFILES),
            "ideal",
            "what the arms' drivers are, unless `arms.<a>.hardware.profile` says: `ideal` (the simulator as it "
            "always was), `franka` (franka_ros2, FR3) or `ur` (ur_robot_driver, effort mode); the bridge then "
            "behaves like that driver (docs/hardware.md)",
        ),
        "object": Key(OBJECT, doc="the carried object"),
        "arms": Key(ARMS, doc="the arms, by name (a ROS name part: letters, digits, _)"),
        "trajectory": Key(TRAJECTORY, doc="the desired object path x_d(t)"),
        "controller": Key(CONTROLLER, {}, "the coordinated law (17), (30), (36)–(44)"),
        "coordinator": Key(COORDINATOR, {}, "how the coordinator runs: its rate, delay compensation, stamp matching"),
        "sim": Key(SIM, {}, "the simulator"),
        "distribution": Key(DISTRIBUTION, {}, "the load distribution"),
        "modes": Key(MODES, {}, "mode switching (45)–(46), docs/modes.md"),
        "input_checks": Key(INPUT_CHECKS, {}, "bounds on the stamps and values of every input (docs/safety.md)"),
        "fault_response": Key(
            FAULT_RESPONSE, {}, "the torque slew limit, and the grasp hold when the coordinator stops (docs/safety.md)"
        ),
        "environment": Key(ENVIRONMENT, {}, "static things in the cell"),
        "schedule": Key(SCHEDULE, [], "events for the sequencer, sorted by time"),
        "verdict": Key(VERDICT, {}, "when the run counts as failed: bounds on the report's figures (report `verdict`)"),
    },
    root=True,
    checks=(every_part_grasped,),
)


def parse_scenario(
    raw: dict, base_dir: str, path: str = "<memory>", default_robots_file: str | None = None
) -> Scenario:
    """Validate a raw scenario (relative paths start at `base_dir`). Without
    `robots_file` it uses ../robots/robots.yaml, else `default_robots_file`."""
    try:
        v = ROOT.read(raw, "", Context(base_dir=base_dir, default_robots_file=default_robots_file))
    except ConfigError as exc:
        exc.in_file(None if path == "<memory>" else path)
        raise
    return Scenario(
        v["name"],
        path,
        v["dt"],
        v["duration"],
        v["gravity"],
        v["object"],
        v["arms"],
        v["trajectory"]["waypoints"],
        v["controller"],
        v["sim"],
        v["distribution"],
        v["modes"],
        v["environment"]["table"],
        tuple(sorted(v["schedule"], key=lambda ev: ev.time)),
        raw,
        v["coordinator"],
        v["input_checks"],
        v["verdict"],
        v["fault_response"],
    )


def load_scenario(
    path: str, overrides: list[str] | None = None, default_robots_file: str | None = None
) -> Scenario:
    """Read, override and validate a scenario file; every problem is a ConfigError whose `file` is set.
    `default_robots_file`: the registry when the file gives none and has no ../robots/robots.yaml."""
    try:
        raw = apply_overrides(read_mapping_file(path), overrides or [])
    except ConfigError as exc:
        exc.in_file(os.fspath(path))
        raise
    return parse_scenario(raw, os.path.dirname(os.path.abspath(path)), path, default_robots_file)
