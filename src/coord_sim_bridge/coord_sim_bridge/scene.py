"""The cell in the run's bag as a 3D viewer (Foxglove, RViz) replays it: /tf of every
arm link and object part from the simulator's truth, and a URDF per arm, for the
object and for the table, each a latched std_msgs/String.

Frames, all children of `world` (a flat tree: each link's world pose as PyBullet has
it, so no viewer needs the joint states): `<arm>/<URDF link>` for the arms (two arms
of one robot type share link names), `object` for the object frame (the root part's,
odometry's child frame) and `object/<part>` for the other parts, `table`. The URDFs
on `<arm>/robot_description`, `object/robot_description` and `table/robot_description`
name their links the same way, so a URDF layer needs no frame prefix. /tf is recorded
every `tf_period_s` of sim time (not every step: recording must stay cheap) and never
published (a live viewer gets the truth topics); the table, which never moves, is on
/tf_static once.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from xml.dom import minidom

import numpy as np

from coord_common.config import Scenario
from coord_common.se3 import pose_to_wire
from coord_ros.recording import (
    TF_MESSAGE,
    TF_QOS,
    TF_STATIC_QOS,
    TF_STATIC_TOPIC,
    TF_TOPIC,
    NodeRecording,
    TransformData,
    link_transforms,
)

OBJECT_FRAME = "object"
TABLE_FRAME = "table"
PART_COLOURS = ("0.8 0.5 0.2 1", "0.2 0.5 0.8 1", "0.3 0.7 0.3 1", "0.7 0.3 0.6 1")  # as the simulator's


def prefixed_urdf(text: str, prefix: str, robot_name: str | None = None) -> str:
    """The URDF with every link and joint name (and each joint's parent and child)
    prefixed, e.g. 'left/': the frames /tf gives that arm. Everything else, comments
    (the licence) included, is kept."""
    doc = minidom.parseString(text)
    root = doc.documentElement
    if robot_name is not None:
        root.setAttribute("name", robot_name)
    for tag, attr in (("link", "name"), ("joint", "name"), ("parent", "link"), ("child", "link"), ("mimic", "joint")):
        for el in root.getElementsByTagName(tag):
            if el.hasAttribute(attr):
                el.setAttribute(attr, prefix + el.getAttribute(attr))
    return doc.toxml()


def _xyz(v) -> str:
    return " ".join(repr(float(x)) for x in v)


def part_frame(scenario: Scenario, part: str) -> str:
    return OBJECT_FRAME if part == scenario.object.tree.root else f"{OBJECT_FRAME}/{part}"


def _box_link(robot: ET.Element, name: str, size, center, colour: str) -> None:
    link = ET.SubElement(robot, "link", name=name)
    visual = ET.SubElement(link, "visual")
    ET.SubElement(visual, "origin", xyz=_xyz(center), rpy="0 0 0")
    ET.SubElement(ET.SubElement(visual, "geometry"), "box", size=_xyz(size))
    ET.SubElement(ET.SubElement(visual, "material", name=f"{name}_colour"), "color", rgba=colour)


def object_urdf(scenario: Scenario) -> str:
    """The object as a URDF: each part its box (as the simulator has it), each joint as
    declared (revolute with no limits: continuous). Visuals only."""
    tree = scenario.object.tree
    robot = ET.Element("robot", name=OBJECT_FRAME)
    for i, (name, part) in enumerate(tree.parts.items()):
        _box_link(robot, part_frame(scenario, name), part.size, part.center, PART_COLOURS[i % len(PART_COLOURS)])
    for name, part in tree.parts.items():
        j = part.joint
        if j is None:
            continue
        kind = j.type
        if kind in ("revolute", "helical") and j.limits is None:
            kind = "continuous"  # URDF has no helical joint; the simulator refuses it before this
        elif kind == "helical":
            kind = "revolute"
        joint = ET.SubElement(robot, "joint", name=f"{OBJECT_FRAME}/{j.name}", type=kind)
        ET.SubElement(joint, "parent", link=part_frame(scenario, j.parent))
        ET.SubElement(joint, "child", link=part_frame(scenario, name))
        ET.SubElement(joint, "origin", xyz=_xyz(j.origin.position), rpy=_xyz(j.origin.rpy))
        if kind != "fixed":
            ET.SubElement(joint, "axis", xyz=_xyz(j.unit_axis))
        if kind in ("revolute", "prismatic"):
            lo, hi = j.limits if j.limits is not None else (-10.0, 10.0)  # prismatic needs limits in URDF
            ET.SubElement(joint, "limit", lower=repr(float(lo)), upper=repr(float(hi)), effort="0", velocity="0")
    return ET.tostring(robot, encoding="unicode")


def table_urdf(scenario: Scenario) -> str:
    robot = ET.Element("robot", name=TABLE_FRAME)
    _box_link(robot, TABLE_FRAME, scenario.table.size, np.zeros(3), "0.5 0.5 0.5 1")
    return ET.tostring(robot, encoding="unicode")


class SceneRecording:
    """Records the descriptions at once, and /tf every `period_steps` steps (0: never)."""

    def __init__(self, rec: NodeRecording, scenario: Scenario, cell, period_steps: int):
        self.rec, self.scenario, self.cell = rec, scenario, cell
        self.every = int(period_steps) if rec else 0
        self.records = 0
        if not rec:
            return
        for a in scenario.arm_names:
            with open(scenario.arms[a].robot.urdf) as f:
                rec.robot_description(prefixed_urdf(f.read(), f"{a}/", a), f"{a}/robot_description")
        rec.robot_description(object_urdf(scenario), f"{OBJECT_FRAME}/robot_description")
        if scenario.table is not None:
            rec.robot_description(table_urdf(scenario), f"{TABLE_FRAME}/robot_description")
            static = rec.channel(TF_STATIC_TOPIC, TF_MESSAGE, TF_STATIC_QOS)
            t = TransformData(0, "world", TABLE_FRAME, tuple(float(x) for x in scenario.table.position), (0, 0, 0, 1))
            rec.record_tf(static, [t])
        self.channel = rec.channel(TF_TOPIC, TF_MESSAGE, TF_QOS) if self.every else 0

    def transforms(self, stamp_ns: int) -> list[TransformData]:
        """Every arm link and object part, in world, now."""
        out = []
        for a in self.scenario.arm_names:
            out += link_transforms(stamp_ns, self.cell.link_poses(a), prefix=f"{a}/")
        poses = {}
        for part, X in self.cell.part_poses().items():
            poses[part_frame(self.scenario, part)] = pose_to_wire(X)
        return out + link_transforms(stamp_ns, poses)

    def step(self, k: int, stamp_ns: int) -> None:
        """The state of step k has been published: record /tf when due."""
        if self.every and k % self.every == 0:
            self.rec.record_tf(self.channel, self.transforms(stamp_ns))
            self.records += 1
