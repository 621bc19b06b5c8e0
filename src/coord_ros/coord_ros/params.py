"""Node parameters, declared once per node in a table (the way ros2_controllers'
generate_parameter_library does): name, default, type, description, check and
read-only. From the table the node declares and validates its parameters, its
executable answers --help, and docs/interfaces.md's tables are generated
(python -m coord_bringup.parameter_docs --write docs/interfaces.md).

Every parameter here is read once at start-up, so every one is read-only: a
`ros2 param set` is refused instead of reporting a success that changes nothing.
A bad value stops the node with exit code 2 and a FATAL line naming the
parameter, or the scenario's dotted key.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor, ParameterType

from coord_common.config import ConfigError, Scenario
from coord_ros.config_files import load_resolved_scenario

# A check gets the value and the scenario (None while reading scenario_file itself);
# it returns what is wrong, or None.
Check = Callable[[Any, Scenario | None], str | None]

TYPES = {
    "string": ParameterType.PARAMETER_STRING,
    "bool": ParameterType.PARAMETER_BOOL,
    "double": ParameterType.PARAMETER_DOUBLE,
    "integer": ParameterType.PARAMETER_INTEGER,
    "string_array": ParameterType.PARAMETER_STRING_ARRAY,
}


@dataclass(frozen=True)
class Param:
    """One node parameter. `default` may be a function of the scenario (then
    `default_doc` says what it is); `type` is one of TYPES."""

    name: str
    type: str
    default: Any
    description: str
    check: Check | None = None
    read_only: bool = True
    default_doc: str | None = None
    constraints: str = ""  # shown in --help, the docs and `ros2 param describe`

    def default_for(self, scenario: Scenario | None) -> Any:
        return self.default(scenario) if callable(self.default) else self.default

    def doc_default(self) -> str:
        if self.default_doc is not None:
            return self.default_doc
        d = self.default
        if d == "" or d == [""]:
            return "(none)" if d == "" else "`[]`"
        if isinstance(d, bool):
            return f"`{str(d).lower()}`"
        return f"`{d}`"


@dataclass(frozen=True)
class NodeParameters:
    """A node's parameter table, and how to start it."""

    node: str
    package: str
    executable: str
    summary: str
    params: tuple[Param, ...]
    example: str  # the arguments after `ros2 run PACKAGE EXECUTABLE`

    def __getitem__(self, name: str) -> Param:
        for p in self.params:
            if p.name == name:
                return p
        raise KeyError(name)


# ---------------------------------------------------------------------- shared entries
def positive(v: Any, scenario: Scenario | None = None) -> str | None:
    return None if v > 0 else "must be > 0"


def nonnegative(v: Any, scenario: Scenario | None = None) -> str | None:
    return None if v >= 0 else "must be >= 0"


def one_of(*allowed: str) -> Check:
    def check(v: Any, scenario: Scenario | None = None) -> str | None:
        return None if v in allowed else " or ".join(allowed)

    return check


SCENARIO_FILE = Param(
    "scenario_file",
    "string",
    "",
    "the scenario: a YAML file, or an installed scenario's name (share/coord_bringup/config/scenarios/)",
    lambda v, _: None if v else "missing (give --ros-args --params-file FILE or -p scenario_file:=NAME)",
    default_doc="(required)",
)
OVERRIDES = Param("overrides", "string_array", [""], "`key=value` overrides of scenario values")
TIMING = Param(
    "timing",
    "string",
    "lockstep",
    "`lockstep` (deterministic: step when every input of the step is in) or `realtime` (docs/timing.md)",
    one_of("lockstep", "realtime"),
    constraints="lockstep | realtime",
)


RECORD_DIR = Param(
    "record_dir",
    "string",
    "",
    "folder for this node's recording of what it publishes (merged into the run's rosbag2 afterwards); "
    "empty: no recording",
)


def settle(default_s: float) -> Param:
    """`start_settle_s`: wall time to let discovery settle once every peer is seen."""
    return Param(
        "start_settle_s", "double", default_s, "wall time to let discovery settle once every peer is seen", nonnegative
    )


# ---------------------------------------------------------------------- declaring
class Values(dict):
    """The declared parameters' values by name, and the loaded scenario."""

    scenario: Scenario | None = None

    def __getattr__(self, name: str) -> Any:
        try:
            return self[name]
        except KeyError:
            raise AttributeError(name) from None


def _descriptor(p: Param) -> ParameterDescriptor:
    return ParameterDescriptor(
        name=p.name,
        type=TYPES[p.type],
        description=p.description,
        additional_constraints=p.constraints,
        read_only=p.read_only,
    )


def _fatal(node, text: str) -> SystemExit:
    node.get_logger().fatal(text)
    return SystemExit(2)


def _declare(node, p: Param, scenario: Scenario | None) -> Any:
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

    try:
        value = node.declare_parameter(p.name, p.default_for(scenario), _descriptor(p)).value
    except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
        raise _fatal(node, f"parameter {p.name}: {exc}") from None
    if p.type == "string_array":
        value = [v for v in value if v]  # [""] stands for [] (rcl cannot type an empty list)
    problem = p.check(value, scenario) if p.check is not None else None
    if problem:
        raise _fatal(node, f"parameter {p.name}: {problem} (got {value!r})")
    return value


def declare_parameters(node, table: NodeParameters) -> Values:
    """Declare every parameter of `table` on `node` and check it; with scenario_file
    in the table, load and check the scenario first (defaults and checks may use it).
    SystemExit(2) after a FATAL log line on any bad value."""
    values = Values()
    names = [p.name for p in table.params]
    if "scenario_file" in names:
        path = _declare(node, table["scenario_file"], None)
        overrides = _declare(node, table["overrides"], None) if "overrides" in names else []
        values["scenario_file"], values["overrides"] = path, overrides
        try:
            values.scenario = load_resolved_scenario(path, overrides)
        except ConfigError as exc:
            raise _fatal(node, f"bad scenario: {exc.in_file(path).one_line()}") from exc
    for p in table.params:
        if p.name not in values:
            values[p.name] = _declare(node, p, values.scenario)
    return values


# ---------------------------------------------------------------------- --help and docs
def wants_help(argv: list[str]) -> bool:
    """-h or --help among the executable's own arguments (before --ros-args)."""
    own = argv[1:]
    if "--ros-args" in own:
        own = own[: own.index("--ros-args")]
    return any(a in ("-h", "--help") for a in own)


def help_text(table: NodeParameters) -> str:
    width = max(len(p.name) for p in table.params)
    lines = [
        f"usage: ros2 run {table.package} {table.executable} [--ros-args [--params-file FILE] [-p NAME:=VALUE ...]"
        " [-r __ns:=/NS]]",
        "",
        table.summary,
        "",
        f"parameters of node '{table.node}' (all read once at start-up, so read-only):",
    ]
    for p in table.params:
        default = p.doc_default().replace("`", "")
        more = f"; {p.constraints}" if p.constraints else ""
        lines.append(f"  {p.name:<{width}}  {p.type}, default {default}{more}")
        lines.append(f"  {'':<{width}}  {p.description.replace('`', '')}")
    lines += [
        "",
        "example:",
        f"  ros2 run {table.package} {table.executable} {table.example}",
        f"  install/lib/{table.package}/{table.executable} {table.example}",
        "",
        "docs/interfaces.md describes the node's topics and services.",
    ]
    return "\n".join(lines)


def markdown_table(table: NodeParameters) -> str:
    """The docs table of a node's parameters."""
    rows = [
        "| parameter | type | default | meaning |",
        "|---|---|---|---|",
    ]
    for p in table.params:
        ro = "" if p.read_only else " (settable at run time)"
        cells = (f"`{p.name}`", p.type, p.doc_default(), p.description + ro)
        rows.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(rows)
