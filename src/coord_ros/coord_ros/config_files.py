"""The installed configuration, found through the ament index: scenarios by name
and the default robot registry, so an installed workspace runs from any folder.

coord_bringup installs config/ as share/coord_bringup/config/ (scenarios/*.yaml,
robots/robots.yaml and the URDFs). This module only looks it up by package name;
coord_common stays free of the ament index and gets the registry injected.
"""

from __future__ import annotations

import os

from coord_common.config import ConfigError, Scenario
from coord_common.scenario_checks import load_checked_scenario

CONFIG_PACKAGE = "coord_bringup"


def config_dir() -> str | None:
    """share/<CONFIG_PACKAGE>/config of the installed workspace, or None when it is not installed."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        d = os.path.join(get_package_share_directory(CONFIG_PACKAGE), "config")
    except (PackageNotFoundError, KeyError, ValueError):  # KeyError: AMENT_PREFIX_PATH unset
        return None
    return d if os.path.isdir(d) else None


def installed_robots_file() -> str | None:
    """The installed robot registry, the default of a scenario that names none."""
    d = config_dir()
    p = os.path.join(d, "robots", "robots.yaml") if d else None
    return p if p and os.path.isfile(p) else None


def scenario_names() -> list[str]:
    """The installed scenarios' names."""
    d = config_dir()
    folder = os.path.join(d, "scenarios") if d else None
    if not folder or not os.path.isdir(folder):
        return []
    return sorted(f[: -len(".yaml")] for f in os.listdir(folder) if f.endswith(".yaml"))


def resolve_scenario(name_or_path: str) -> str:
    """An existing file as an absolute path; a bare name (`two_arm_transport` or
    `two_arm_transport.yaml`) as the installed scenario of that name. Any other
    path comes back as given, for the loader to report; an unknown name is a ConfigError."""
    if os.path.isfile(name_or_path):
        return os.path.abspath(name_or_path)
    if os.sep in name_or_path or (os.altsep and os.altsep in name_or_path) or os.path.exists(name_or_path):
        return name_or_path
    name = name_or_path[: -len(".yaml")] if name_or_path.endswith(".yaml") else name_or_path
    d = config_dir()
    p = os.path.join(d, "scenarios", f"{name}.yaml") if d else ""
    if p and os.path.isfile(p):
        return p
    known = scenario_names()
    where = f"installed: {', '.join(known)}" if known else f"none installed: {CONFIG_PACKAGE} not found"
    raise ConfigError("<file>", f"no such scenario file or name: {name_or_path!r} ({where})")


def load_resolved_scenario(name_or_path: str, overrides: list[str] | None = None) -> Scenario:
    """Resolve, load and check a scenario; the installed registry is the default `robots_file`."""
    return load_checked_scenario(resolve_scenario(name_or_path), overrides, installed_robots_file())
