"""What each arm's real driver expects (`arms.<a>.hardware`, preset by `driver_profile`),
and how the simulator's stand-in driver stamps its states (`sim.clock`).

A profile presets the other keys: `ideal` is the bridge as it always was (the
registry's joint names, τ with gravity, one state per step); `franka` is
franka_ros2 with an FR3 (gravity compensated by the robot, names prefixed, the
hand's two finger joints in joint_states, 1 kHz); `ur` is ur_robot_driver in
effort mode (gravity compensated by the robot, `tf_prefix`-prefixed names in
alphabetical order, a gripper joint, 500 Hz). docs/hardware.md.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from coord_common.config.errors import ConfigError, show
from coord_common.config.readers import Bool, Context, Integer, ListOf, MappingOf, Nullable, Number, Reader, String
from coord_common.config.schema import Computed, Key, Section, key

PROFILES = ("ideal", "franka", "ur")


@dataclass(frozen=True)
class Preset:
    gravity_compensated: bool
    prefixed: bool  # names prefixed `<arm>_` (franka_ros2's arm_prefix, ur_robot_driver's tf_prefix)
    extra_joints: tuple[str, ...]  # what the driver adds to joint_states (a gripper), before the prefix
    rate_hz: float | None  # None: one state per step (1/dt)
    sorted_state: bool  # joint_states in alphabetical order (what the emulation publishes for `ur`)


PRESETS = {
    "ideal": Preset(False, False, (), None, False),
    "franka": Preset(True, True, ("fr3_finger_joint1", "fr3_finger_joint2"), 1000.0, False),
    "ur": Preset(True, True, ("robotiq_85_left_knuckle_joint",), 500.0, True),
}

TOPIC_PATTERN = r"[A-Za-z][A-Za-z0-9_]*(/[A-Za-z][A-Za-z0-9_]*)*"
STAMP_MODES = ("sim", "offset", "wall")


class Prefix(Reader):
    """A joint name prefix: any string without spaces or '/', empty allowed."""

    def read(self, v: Any, path: str, ctx: Context | None = None) -> str:
        if not isinstance(v, str) or any(c.isspace() or c == "/" for c in v):
            raise ConfigError(path, f"expected a string without spaces or '/' (\"\" for none), got {show(v)}")
        return v

    def describe(self) -> str:
        return "string (may be empty)"


def both(reader: Reader, yaml_default: Any, doc: str, code_default: Any, **kw: Any) -> Any:
    """A field that is a YAML key (default `yaml_default`, maybe Computed) and has a
    default of its own when the dataclass is built in code."""
    meta = {"key": Key(reader, yaml_default, doc, **kw)}
    if isinstance(code_default, dict):
        return field(default_factory=lambda: dict(code_default), metadata=meta)
    return field(default=code_default, metadata=meta)


def _preset(values: Any) -> Preset:
    return PRESETS[values["profile"]]


def _prefix(values: Any, ctx: Context) -> str:
    return f"{ctx.name}_" if _preset(values).prefixed else ""


def _whole_steps(rate: float | None, path: str, ctx: Context) -> None:
    if rate is None:
        return
    dt = ctx.scenario["dt"]
    n = 1.0 / (rate * dt)
    if n < 1.0 - 1e-9 or abs(n - round(n)) > 1e-6:
        raise ConfigError(path, f"the driver's period 1/{rate:g} s must be a whole number of steps (dt = {dt:g} s)")


def _distinct(names: tuple[str, ...], path: str, ctx: Context) -> None:
    if len(set(names)) != len(names):
        raise ConfigError(path, "names a joint twice")


@dataclass(frozen=True)
class HardwareSpec:
    profile: str = both(
        String(PROFILES),
        Computed(lambda v, ctx: ctx.scenario["driver_profile"], "`driver_profile`"),
        "the driver: presets the keys below (docs/hardware.md)",
        "ideal",
    )
    gravity_compensated: bool = both(
        Bool(),
        Computed(lambda v, ctx: _preset(v).gravity_compensated, "`franka`, `ur`: true"),
        "the robot adds g(q) to the command itself (franka_ros2, ur_robot_driver in effort mode): "
        "the arm module sends τ − g(q)",
        False,
    )
    joint_prefix: str = both(
        Prefix(),
        Computed(_prefix, "`franka`, `ur`: `<a>_`"),
        "the driver's joint names are this + the URDF's (`left_` + `fr3_joint1`)",
        "",
    )
    ignore_joints: tuple[str, ...] = both(
        ListOf(String(what="joint name")),
        Computed(
            lambda v, ctx: tuple(v["joint_prefix"] + j for j in _preset(v).extra_joints),
            "`franka`: `<prefix>fr3_finger_joint1`, `…2`; `ur`: `<prefix>robotiq_85_left_knuckle_joint`",
        ),
        "joints in joint_states that are not the arm's (a gripper): skipped; any other unknown joint is refused",
        (),
        check=_distinct,
    )
    command_topic: str = both(
        String(pattern=TOPIC_PATTERN, rule="a relative topic name", what="topic"),
        "effort_controller/commands",
        "the effort forward_command_controller's topic, in the arm's namespace (the arm's joints, in URDF order)",
        "effort_controller/commands",
    )
    rate_hz: float | None = both(
        Nullable(Number("Hz", positive=True)),
        Computed(lambda v, ctx: _preset(v).rate_hz, "`franka`: 1000, `ur`: 500, `ideal`: null (every step)"),
        "the driver's cycle, a whole number of steps: in realtime timing the bridge publishes this arm's state "
        "and takes its command at this rate (lockstep: every step)",
        None,
        check=_whole_steps,
    )

    @property
    def sorted_state(self) -> bool:
        return PRESETS[self.profile].sorted_state


HARDWARE = Section.of(HardwareSpec)


def _jitter_bound(v: float, path: str, ctx: Context) -> None:
    if v >= 0.25 * ctx.scenario["dt"]:
        raise ConfigError(path, f"must be < dt / 4 = {0.25 * ctx.scenario['dt']:g} s (each stamp stays on its step)")


@dataclass(frozen=True)
class ClockSpec:
    """The stand-in driver's clock: what its joint_states stamps look like."""

    stamps: str = key(
        String(STAMP_MODES),
        "sim",
        "`sim`: k·dt; `offset`: `offset_s` + k·dt; `wall`: the wall clock at the start + k·dt (stamps like "
        "joint_state_broadcaster's, advancing with the simulated robot). /clock follows the same base",
        init_default=True,
    )
    offset_s: float = key(Number("s"), 0.0, "`offset` stamps start here", init_default=True)
    skew_s: dict[str, float] = both(
        MappingOf(Number("s"), placeholder="a", keys=lambda ctx: ctx.scenario["arms"], fill=0.0),
        {},
        "each arm's driver clock ahead of the base by this (two drivers are never in step)",
        {},
        default_doc="0 for every arm",
    )
    jitter_s: float = key(
        Number("s", nonneg=True),
        0.0,
        "each stamp moved by a uniform random amount within ± this (< dt / 4)",
        check=_jitter_bound,
        init_default=True,
    )
    seed: int = key(Integer(minimum=0), 0, "the jitter's random seed", init_default=True)


def _stamps_not_negative(v: dict[str, Any], path: str, ctx: Context) -> None:
    # ROS time is never negative, and a bag cannot hold a negative stamp.
    base = v["offset_s"] if v["stamps"] == "offset" else 0.0
    if v["stamps"] != "wall" and base + min(v["skew_s"].values(), default=0.0) - v["jitter_s"] < 0.0:
        raise ConfigError(path, "the first stamps would be negative: raise offset_s (stamps: offset) or the skews")


CLOCK = Section.of(ClockSpec, checks=(_stamps_not_negative,))
