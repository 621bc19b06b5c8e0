"""The robot registry (config/robots/robots.yaml): each robot's URDF, tool
frame, real torque limits and joint damping."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from coord_common.config.errors import ConfigError
from coord_common.config.pose import POSE, PoseSpec
from coord_common.config.readers import Context, MappingOf, Number, Reader, String, Vector
from coord_common.config.schema import Section, key
from coord_common.config.yaml_io import read_mapping_file


def resolve_path(p: str, base_dir: str) -> str:
    """`p` relative to `base_dir` (the controllers read the URDF too: it must not live
    in the simulator's data package)."""
    return p if os.path.isabs(p) else os.path.normpath(os.path.join(base_dir, p))


class ExistingFile(Reader):
    """A path to an existing file, relative to the file that names it; returns it absolute."""

    def read(self, v: Any, path: str, ctx: Context) -> str:
        p = resolve_path(String().read(v, path), ctx.base_dir)
        if not os.path.isfile(p):
            raise ConfigError(path, f"no such file: {p}")
        return p

    def describe(self) -> str:
        return "path"


@dataclass(frozen=True)
class RobotSpec:
    name: str
    urdf: str = key(ExistingFile(), doc="relative to the registry")  # absolute path
    tool_link: str = key(String(what="link name"), doc="the link the tool (grasp) frame is fixed to")
    tool_offset: PoseSpec = key(POSE, {}, "the tool frame in the link's frame")
    torque_limits: np.ndarray = key(
        Vector(None, "N·m", positive=True, n_doc="n"), doc="the real actuators' limits, one per joint"
    )
    # The simulator applies it and the arm model includes it.
    joint_damping: float = key(Number("N·m·s/rad", nonneg=True), 0.0, "viscous damping of every joint")
    source: str = key(String(what="text"), "unspecified", "where the numbers come from")


ROBOT = Section.of(RobotSpec, named=True)
REGISTRY = MappingOf(ROBOT, placeholder="robot")


def load_robots(path: str) -> dict[str, RobotSpec]:
    """The robot registry (config/robots/robots.yaml)."""
    path = os.fspath(path)
    try:
        raw = read_mapping_file(path, "robot registry")
        return REGISTRY.read(raw, "robots", Context(base_dir=os.path.dirname(os.path.abspath(path))))
    except ConfigError as exc:
        exc.in_file(path)
        raise


DEFAULT_REGISTRY = "../robots/robots.yaml"  # relative to the scenario, as in config/


def default_registry(values: Any, ctx: Context) -> dict[str, RobotSpec]:
    """`robots_file` not given: ../robots/robots.yaml next to the scenario when it
    exists (a scenario in config/scenarios/), else the caller's default registry."""
    local = resolve_path(DEFAULT_REGISTRY, ctx.base_dir)
    if os.path.isfile(local) or ctx.default_robots_file is None:
        return RegistryFile().read(DEFAULT_REGISTRY, "robots_file", ctx)
    return load_robots(ctx.default_robots_file)


class RegistryFile(Reader):
    """The scenario's `robots_file`: read as the registry it names."""

    def read(self, v: Any, path: str, ctx: Context) -> dict[str, RobotSpec]:
        return load_robots(ExistingFile().read(v, path, ctx))

    def describe(self) -> str:
        return "path"
