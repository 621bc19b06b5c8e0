"""The package graph, read from the imports: the coordinator and the arm modules
are peers over a ROS-free core, the simulator is a leaf a driver replaces, and
every package declares in package.xml what it imports (as rosdep keys)."""

from __future__ import annotations

import ast
import os
import sys
import xml.etree.ElementTree as ET

import pytest

from conftest import REPO

SRC = os.path.join(REPO, "src")
ALLOWED = {
    "coord_common": set(),
    "coord_ros": {"coord_common"},
    "coord_arm_module": {"coord_common", "coord_ros"},
    "coord_coordinator": {"coord_common", "coord_ros"},
    "coord_sim_bridge": {"coord_common", "coord_ros"},
    "coord_eval": {"coord_common", "coord_ros"},
    "coord_bringup": {
        "coord_common",
        "coord_ros",
        "coord_arm_module",
        "coord_coordinator",
        "coord_sim_bridge",
        "coord_eval",
    },
}
# Third-party imports and their rosdep keys.
ROSDEP = {
    "numpy": "python3-numpy",
    "pinocchio": "pinocchio",
    "yaml": "python3-yaml",
    "pybullet": "python3-pybullet",
    "pybullet_data": "python3-pybullet",
    "matplotlib": "python3-matplotlib",
    "quadprog": "python3-quadprog",
    "rosbags": "python3-rosbags",
    "ament_index_python": "ament_index_python",
}


def is_ros(module: str) -> bool:
    return module in ("rclpy", "rcl_interfaces", "builtin_interfaces") or module.endswith(("_msgs", "_srvs"))


def imports_of(package: str) -> set[str]:
    found = set()
    for root, _, files in os.walk(os.path.join(SRC, package, package)):
        for f in files:
            if f.endswith(".py"):
                tree = ast.parse(open(os.path.join(root, f)).read())
                for node in ast.walk(tree):
                    if isinstance(node, ast.Import):
                        found |= {a.name.split(".")[0] for a in node.names}
                    elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                        found.add(node.module.split(".")[0])
    return found - set(sys.stdlib_module_names) - {package}


def test_every_package_is_known():
    assert sorted(d for d in os.listdir(SRC) if d.startswith("coord_")) == sorted(ALLOWED)


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_imports_follow_the_package_graph(package):
    imported = imports_of(package)
    coord = {m for m in imported if m.startswith("coord_")}
    assert coord <= ALLOWED[package], f"{package} imports {sorted(coord - ALLOWED[package])}"
    if package == "coord_common":
        assert not {m for m in imported if is_ros(m)}, "the core must stay ROS-free"
    if package not in ("coord_sim_bridge", "coord_bringup"):
        assert not imported & {"pybullet", "pybullet_data"}, f"{package} must not depend on the simulator"


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_package_xml_declares_what_the_code_imports(package):
    xml = ET.parse(os.path.join(SRC, package, "package.xml")).getroot()
    declared = {e.text for e in xml.findall("exec_depend")}
    needed = set()
    for m in imports_of(package):
        if m.startswith("coord_") or is_ros(m):
            needed.add(m)
        else:
            assert m in ROSDEP, f"{package} imports {m}: add its rosdep key to this test and to package.xml"
            needed.add(ROSDEP[m])
    assert needed <= declared, f"{package}/package.xml misses {sorted(needed - declared)}"
    coord_declared = {d for d in declared if d.startswith("coord_")}
    assert coord_declared <= ALLOWED[package], f"{package} declares {sorted(coord_declared - ALLOWED[package])}"
