"""Mode switching (45)-(46): ramps, the independent mode, and the sequencer's schedule."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from coord_common.config.errors import ConfigError
from coord_common.config.pose import PoseSpec
from coord_common.config.readers import Bool, Context, Gain, ListOf, Nullable, Number, Ref, String, Vector
from coord_common.config.schema import ABSENT, Key, Section, key


@dataclass(frozen=True)
class ModesSpec:
    """Mode switching (45)-(46): ramps, the independent mode's gains and moves, checks."""

    transition_s: float = key(  # share ramp of an arm joining or leaving; load take-up of a new group
        Number("s", positive=True), 0.3, "share ramp of an arm joining or leaving; load take-up of a new group"
    )
    kp: np.ndarray = key(Gain(6), 400.0, "(45) tool-frame K_p of the independent mode")
    kv: np.ndarray = key(Gain(6), 40.0, "(45) tool-frame K_v of the independent mode")
    max_speed: float = key(Number("m/s", positive=True), 0.2, "speed of an independent move")
    max_angular_speed: float = key(Number("rad/s", positive=True), 1.0, "angular speed of an independent move")
    min_move_s: float = key(Number("s", positive=True), 0.5, "shortest independent move")
    reach_tolerance_m: float = key(
        Number("m", positive=True), 1e-4, "IK residual above which a tool target is out of reach"
    )
    grasp_tolerance_m: float = key(
        Number("m", positive=True),
        0.005,
        "the gripper refuses to close farther from the grasp frame (and 10 × this in rad)",
    )
    leave_utilization_max: float = key(  # remaining arms' capacity use above which leaving is refused
        Number(positive=True, maximum=1.0),
        0.8,
        "a leave is refused if a remaining arm would need more of its capacity α (a fraction)",
    )
    leave_at_rest_s: float = key(  # the path must be at rest this long after a leave ramp ends
        Number("s", nonneg=True),
        0.5,
        "a leave is refused unless the path is at rest from the request to this long after the ramp "
        "(the arm, out but still attached, holds its pose until released)",
    )
    torque_step_bound_Nm: float = key(  # largest one-step torque change allowed around a switch (report check)
        Number("N·m", positive=True), 1.0, "the one-step torque change around a switch that the report checks"
    )


MODES = Section.of(ModesSpec)


@dataclass(frozen=True)
class TargetSpec:
    """A tool target: a world pose, or a grasp frame on the object at the desired
    object pose of time `object_time` (default: the event's time), backed off
    `standoff` m along the grasp frame's -z."""

    pose: PoseSpec | None
    grasp: str | None
    standoff: float
    object_time: float | None


def _one_kind_of_target(v: dict[str, Any], path: str, ctx: Context) -> None:
    if "grasp" in ctx.given:
        if "position" in ctx.given or "rpy" in ctx.given:
            raise ConfigError(path, "give either a world pose (position, rpy) or a grasp frame, not both")
    elif "standoff" in ctx.given or "object_time" in ctx.given:
        raise ConfigError(path, "standoff and object_time go with a grasp target")


def _target(v: dict[str, Any], ctx: Context) -> TargetSpec:
    pose = None if v["grasp"] is not None else PoseSpec(v["position"], v["rpy"])
    return TargetSpec(pose, v["grasp"], v["standoff"], v["object_time"])


TARGET = Section(
    {
        "position": Key(Vector(3, "m"), [0.0, 0.0, 0.0], "a world pose target: its position"),
        "rpy": Key(Vector(3, "rad"), [0.0, 0.0, 0.0], "a world pose target: its roll, pitch, yaw"),
        "grasp": Key(
            Ref(lambda ctx: ctx.scenario["object"].grasps, "grasp frame", "object has"),
            None,
            "a grasp target: this grasp frame on the object at its desired pose",
        ),
        "standoff": Key(Number("m", nonneg=True), 0.0, "a grasp target: backed off this along the grasp's −z"),
        "object_time": Key(
            Nullable(Number("s", nonneg=True)),
            None,
            "a grasp target: the object's desired pose at this time",
            default_doc="the event's time",
        ),
    },
    build=_target,
    checks=(_one_kind_of_target,),
    doc_type="`{position, rpy}` or `{grasp, standoff, object_time}`",
)


@dataclass(frozen=True)
class EventSpec:
    time: float
    arm: str
    action: str  # target | grasp | cooperative
    value: Any  # TargetSpec | bool
    expect: str  # ok | refused


ACTIONS = ("target", "grasp", "cooperative")


def _before_end(t: float, path: str, ctx: Context) -> None:
    duration = ctx.scenario["duration"]
    if t > duration:
        raise ConfigError(path, f"{t} s is after the end of the run ({duration} s)")


def _one_action(v: dict[str, Any], path: str, ctx: Context) -> None:
    if sum(a in v for a in ACTIONS) != 1:
        raise ConfigError(path, "exactly one of target, grasp, cooperative")


def _event(v: dict[str, Any], ctx: Context) -> EventSpec:
    action = next(a for a in ACTIONS if a in v)
    return EventSpec(v["time"], v["arm"], action, v[action], v["expect"])


EVENT = Section(
    {
        "time": Key(Number("s", nonneg=True), doc="when the sequencer sends it; within the run", check=_before_end),
        "arm": Key(Ref(lambda ctx: ctx.scenario["arms"], "arm", "scenario has"), doc="the arm it is for"),
        "target": Key(TARGET, ABSENT, "move the tool there (independent mode); one action per event"),
        "grasp": Key(Bool(), ABSENT, "close (true) or open (false) the gripper"),
        "cooperative": Key(Bool(), ABSENT, "join (true) or leave (false) the cooperative group"),
        "expect": Key(String(("ok", "refused")), "ok", "`refused`: a request that must be refused"),
    },
    build=_event,
    checks=(_one_action,),
    doc_type="`{time, arm, target | grasp | cooperative, expect}`",
)
SCHEDULE = ListOf(EVENT)
