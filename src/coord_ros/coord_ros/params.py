"""Node parameters: the scenario (validated at start-up) and declared, checked
node parameters. A bad value stops the node with exit code 2 and a FATAL log
line that names the parameter or the scenario's dotted key."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor, ParameterType

from coord_common.config import ConfigError, Scenario
from coord_ros.config_files import load_resolved_scenario


def declare_scenario(node) -> Scenario:
    """Declare and read `scenario_file` and `overrides`; load and validate the
    scenario. A bad file raises SystemExit after an error that names the key."""
    node.declare_parameter(
        "scenario_file",
        "",
        ParameterDescriptor(
            type=ParameterType.PARAMETER_STRING, description="Path of the scenario YAML (config/scenarios/*.yaml)"
        ),
    )
    node.declare_parameter(
        "overrides",
        [""],
        ParameterDescriptor(
            type=ParameterType.PARAMETER_STRING_ARRAY, description="key=value overrides of scenario values"
        ),
    )
    path = node.get_parameter("scenario_file").value
    overrides = [o for o in node.get_parameter("overrides").value if o]
    if not path:
        node.get_logger().fatal("parameter scenario_file: missing (give --ros-args --params-file FILE)")
        raise SystemExit(2)
    try:
        return load_resolved_scenario(path, overrides)
    except ConfigError as exc:
        node.get_logger().fatal(f"bad scenario: {exc.in_file(path).one_line()}")
        raise SystemExit(2) from exc


def declare_validated(node, name: str, default: Any, description: str, check: Callable | None = None) -> Any:
    """Declare a parameter and validate it; SystemExit naming it when invalid."""
    node.declare_parameter(name, default, ParameterDescriptor(description=description))
    value = node.get_parameter(name).value
    if check is not None:
        problem = check(value)
        if problem:
            node.get_logger().fatal(f"parameter {name}: {problem} (got {value!r})")
            raise SystemExit(2)
    return value


def positive(v) -> str | None:
    return None if v > 0 else "must be > 0"


def nonnegative(v) -> str | None:
    return None if v >= 0 else "must be >= 0"


def declare_timing(node) -> str:
    """The `timing` parameter: lockstep (deterministic) or realtime (docs/timing.md)."""
    return declare_validated(
        node,
        "timing",
        "lockstep",
        "lockstep | realtime",
        lambda v: None if v in ("lockstep", "realtime") else "lockstep or realtime",
    )


def declare_settle(node, default_s: float) -> float:
    """`start_settle_s`: wall time to let discovery settle once every peer is seen."""
    return declare_validated(
        node, "start_settle_s", default_s, "wall time to let discovery settle once every peer is seen", nonnegative
    )
