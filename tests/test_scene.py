"""The cell as the bag describes it for a 3D replay (coord_sim_bridge.scene): the
URDFs on <arm>/robot_description and object/robot_description, read back by
Pinocchio, put every link where /tf says the simulator has it."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pybullet as p
import pytest

from conftest import scenario_path
from coord_common.cell import initial_joint_positions
from coord_common.config import load_scenario
from coord_common.se3 import pose_from_wire
from coord_ros.recording import link_transforms
from coord_sim_bridge.scene import object_urdf, part_frame, prefixed_urdf, table_urdf
from coord_sim_bridge.sim import PyBulletCell


def _frames(model: pin.Model, q: np.ndarray) -> dict[str, pin.SE3]:
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    return {f.name: data.oMf[i] for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY}


def _close(X: pin.SE3, Y: pin.SE3, tol: float = 1e-6) -> bool:  # PyBullet's link states are float32
    return bool(np.allclose(X.translation, Y.translation, atol=tol) and np.allclose(X.rotation, Y.rotation, atol=tol))


@pytest.fixture(scope="module")
def cell():
    scn = load_scenario(scenario_path("three_arm_hinge"))  # two iiwa, a UR5e, a hinged object
    c = PyBulletCell(scn, {a: initial_joint_positions(scn, a) for a in scn.arm_names})
    yield scn, c
    c.close()


def test_each_arm_urdf_puts_its_links_where_tf_has_them(cell):
    scn, c = cell
    for arm in scn.arm_names:
        with open(scn.arms[arm].robot.urdf) as f:
            text = prefixed_urdf(f.read(), f"{arm}/", arm)
        model = pin.buildModelFromXML(text)
        assert model.name == arm
        q, _, _ = c.joint_state(arm)
        links = _frames(model, q)
        tf = {t.child: t for t in link_transforms(0, c.link_poses(arm), prefix=f"{arm}/")}
        assert set(tf) == set(links) and all(name.startswith(f"{arm}/") for name in links)
        base = scn.arms[arm].base.se3()
        for name, X in links.items():
            assert _close(base * X, pose_from_wire(tf[name].translation, tf[name].rotation)), (arm, name)


def test_the_object_urdf_puts_its_parts_where_tf_has_them(cell):
    scn, c = cell
    model = pin.buildModelFromXML(object_urdf(scn))
    p.resetJointState(c.object, c.object_joints[0], 0.4, 0.0, physicsClientId=c.client)  # folded a little
    (q_hinge,), _ = c.object_joint_state()
    assert q_hinge == pytest.approx(0.4)
    q = pin.neutral(model)
    q[model.joints[model.getJointId("object/hinge")].idx_q] = q_hinge
    parts = _frames(model, q)
    poses = c.part_poses()
    assert set(parts) == {part_frame(scn, p) for p in poses} == {"object", "object/light_leaf"}
    X0 = poses[scn.object.tree.root]
    for part, X in poses.items():
        assert _close(X0 * parts[part_frame(scn, part)], X), part


def test_urdf_prefixing_keeps_everything_else():
    text = (
        '<?xml version="1.0"?>\n<!-- licence -->\n<robot name="r"><link name="a"/><link name="b"/>'
        '<joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint></robot>'
    )
    out = prefixed_urdf(text, "left/")
    assert "<!-- licence -->" in out and '<robot name="r">' in out
    assert '<link name="left/a"/>' in out and '<parent link="left/a"/>' in out and '<joint name="left/j"' in out


def test_the_table_is_a_box():
    scn = load_scenario(scenario_path("handover"))
    model = pin.buildModelFromXML(table_urdf(scn))
    assert [f.name for f in model.frames if f.type == pin.FrameType.BODY] == ["table"]
