"""Parts-matching objects (memo 2.1): the schema and its rank condition, the model of a
tree of parts against finite differences, against each part's own Newton-Euler
equations and against PyBullet's articulated body, the state estimate from the
contact states, the decentralized law against (17), and the leave check."""

from __future__ import annotations

import os

import numpy as np
import pinocchio as pin
import pybullet as p
import pytest
from test_decentralized_equals_centralized import closed_chain_accelerations, random_arms

from conftest import REPO, scenario_path
from coord_common.arm_law import arm_torque
from coord_common.cell import initial_joint_positions
from coord_common.config import ConfigError, load_robots, load_scenario
from coord_common.config.objects import OBJECT
from coord_common.config.readers import Context
from coord_common.object_model import (
    ObjectModel,
    estimate_parts_state,
    root_configuration,
    root_pose,
    state_from_world,
    state_to_world,
)
from coord_common.se3 import matrix_to_quat_xyzw
from coord_common.trajectory import JointTrajectory, SE3Trajectory
from coord_coordinator.centralized import centralized_torque
from coord_coordinator.coordinator import CoordinatorCore
from coord_coordinator.coordinator_law import CoordinatorLaw

ROBOTS = load_robots(os.path.join(REPO, "config", "robots", "robots.yaml"))
GRAVITY = np.array([0.0, 0.0, -9.81])
HINGED = scenario_path("hinged_fold")


def read_object(raw: dict):
    return OBJECT.read(raw, "object", Context())


def _pose(rng, spread=0.2):
    return {"position": rng.uniform(-spread, spread, 3).tolist(), "rpy": rng.uniform(-np.pi, np.pi, 3).tolist()}


def _part(rng, joint=None):
    part = {
        "mass": float(rng.uniform(0.5, 3.0)),
        "size": rng.uniform(0.05, 0.3, 3).tolist(),
        "center": rng.uniform(-0.1, 0.1, 3).tolist(),
        "com": rng.uniform(-0.1, 0.1, 3).tolist(),
    }
    if joint is not None:
        part["joint"] = joint
    return part


def _joint(rng, parent, kind, **more):
    return {"parent": parent, "type": kind, "origin": _pose(rng), "axis": rng.normal(size=3).tolist(), **more}


def random_parts_object(rng, case: str, k: int):
    """A random tree of parts with k grasps.
    `revolute` (nv 7) and `prismatic` (nv 7), `helical` (nv 7): two parts; `tree` (nv 8): a
    root with a revolute part and a prismatic part, one grasp on each; `series` (nv 8, 2 grasps):
    a revolute then a prismatic joint in series through a light middle part nobody holds (G has
    full rank all the same: the memo's every-part condition is sufficient, not necessary)."""
    if case in ("revolute", "prismatic", "helical"):
        extra = {"pitch": 0.02} if case == "helical" else {}
        parts = {"a": _part(rng), "b": _part(rng, _joint(rng, "a", case, **extra))}
        on = ["a", "b", "a"][:k]
    elif case == "tree":
        parts = {
            "a": _part(rng),
            "b": _part(rng, _joint(rng, "a", "revolute")),
            "c": _part(rng, _joint(rng, "a", "prismatic")),
        }
        on = ["a", "b", "c"][:k]
    else:
        middle = _part(rng, _joint(rng, "a", "revolute"))
        middle["mass"] = 0.05
        parts = {"a": _part(rng), "b": middle, "c": _part(rng, _joint(rng, "b", "prismatic"))}
        on = ["a", "c"]
    grasps = {f"g{i}": {**_pose(rng, 0.3), "part": part} for i, part in enumerate(on)}
    spec = read_object({"initial_pose": {}, "parts": parts, "grasps": grasps})
    return spec, ObjectModel.from_spec(spec, GRAVITY)


def random_state(rng, obj: ObjectModel):
    q = np.concatenate([root_configuration(rng.normal(size=3), pin.exp3(rng.normal(size=3))), rng.normal(size=obj.nj)])
    return q, rng.normal(size=obj.nv)


CASES = [("revolute", 2), ("prismatic", 2), ("helical", 2), ("revolute", 3), ("tree", 3), ("series", 2)]


# ---------------------------------------------------------------------- the schema
def test_a_part_no_arm_holds_is_refused_naming_the_part():
    with pytest.raises(ConfigError) as info:
        load_scenario(HINGED, ["object.grasps.right_edge.part=leaf_a"])
    assert info.value.key == "object.parts.leaf_b"
    assert "no arm grasps part 'leaf_b'" in str(info.value) and "rank" in str(info.value)
    # A part fixed to another shares that part's arms.
    scn = load_scenario(
        HINGED,
        [
            "object.parts.leaf_b.joint={parent: leaf_a, type: fixed}",
            "object.grasps.right_edge.part=leaf_a",
            "trajectory.waypoints=[{time: 0.0, position: [0.0, -0.1, 0.45]}]",
        ],
    )
    assert scn.object.joint_names == [] and scn.object.tree.bodies == ["leaf_a"]


def test_the_starting_group_must_hold_every_part():
    with pytest.raises(ConfigError) as info:
        load_scenario(HINGED, ["arms.right.start_mode=independent"])
    assert info.value.key == "object.parts.leaf_b" and "starting cooperative" in str(info.value)


@pytest.mark.parametrize(
    "override, key",
    [
        ("object.mass=3.0", "object.mass"),
        ("object.grasps.left_edge.part=leaf_c", "object.grasps.left_edge.part"),
        ("object.parts.leaf_b.joint.parent=leaf_b", "object.parts.leaf_b.joint.parent"),
        ("object.parts.leaf_b.joint.type=screw", "object.parts.leaf_b.joint.type"),
        ("object.parts.leaf_b.joint.axis=[0, 0, 0]", "object.parts.leaf_b.joint.axis"),
        ("object.parts.leaf_b.joint.limits=[1.0, 0.5]", "object.parts.leaf_b.joint.limits"),
        ("object.parts.leaf_b.joint.initial=2.0", "object.parts.leaf_b.joint.initial"),
        ("object.parts.leaf_b.joint.pitch=0.01", "object.parts.leaf_b.joint.pitch"),
        ("object.parts.leaf_b.joint.type=helical", "object.parts.leaf_b.joint.pitch"),
        ("object.parts.leaf_a.joint={parent: leaf_b, type: fixed}", "object.parts.leaf_a.joint.parent"),
        ("object.parts.leaf_b.joint=null", "object.parts.leaf_b.joint"),
        ("trajectory.waypoints[3].joints.hinge=2.0", "trajectory.waypoints[3].joints.hinge"),
        ("controller.joint_kp={flap: 1.0}", "controller.joint_kp.flap"),
    ],
)
def test_bad_parts_values_name_their_key(override, key, tmp_path):
    if override.startswith("trajectory"):  # --set cannot index a list: write the file
        import yaml

        raw = yaml.safe_load(open(HINGED))
        raw["trajectory"]["waypoints"][3]["joints"]["hinge"] = 2.0
        raw["robots_file"] = os.path.join(REPO, "config", "robots", "robots.yaml")
        path = tmp_path / "bad.yaml"
        path.write_text(yaml.safe_dump(raw))
        args = (str(path), [])
    else:
        args = (HINGED, [override])
    with pytest.raises(ConfigError) as info:
        load_scenario(*args)
    assert info.value.key == key, str(info.value)


def test_waypoints_fill_joint_coordinates_and_gains_take_a_mapping():
    scn = load_scenario(HINGED, ["controller.joint_kp={hinge: 100.0}"])
    assert [w.joints["hinge"] for w in scn.waypoints] == pytest.approx([0, 0, 0, np.pi / 3, np.pi / 3])
    assert scn.controller.joint_kp.tolist() == [100.0] and scn.controller.joint_kv.tolist() == [40.0]
    assert scn.object.total_mass == 3.0 and scn.object.tree.joints[0].unit == "rad"
    rigid = load_scenario(scenario_path("two_arm_transport"))
    assert rigid.object.joint_names == [] and list(rigid.object.tree.parts) == ["object"]
    assert rigid.waypoints[0].joints == {} and rigid.object.total_mass == rigid.object.mass


# ---------------------------------------------------------------------- the model
@pytest.mark.parametrize("case, k", CASES)
def test_grasp_map_and_drift_against_finite_differences(case, k):
    rng = np.random.default_rng(hash((case, k)) % 2**32)
    _, obj = random_parts_object(rng, case, k)
    assert obj.nv == {"tree": 8, "series": 8}.get(case, 7)
    for _ in range(3):
        q, v = random_state(rng, obj)
        obj.update(q, v)
        G, drift = obj.grasp_map().copy(), obj.grasp_drift().copy()
        assert G.shape == (obj.nv, 6 * k) and np.linalg.matrix_rank(G) == obj.nv
        h = 1e-6
        X0 = [X.copy() for X in obj.grasp_poses()]
        obj.update(pin.integrate(obj.model, q, h * v), v)
        for i, (A, B) in enumerate(zip(X0, obj.grasp_poses())):
            twist = np.concatenate([(B.translation - A.translation) / h, pin.log3(B.rotation @ A.rotation.T) / h])
            np.testing.assert_allclose(G[:, 6 * i : 6 * i + 6].T @ v, twist, atol=1e-4 * max(1, np.abs(twist).max()))
        Gp = obj.grasp_map_at(pin.integrate(obj.model, q, h * v)).T @ v
        Gm = obj.grasp_map_at(pin.integrate(obj.model, q, -h * v)).T @ v
        np.testing.assert_allclose((Gp - Gm) / (2 * h), drift, atol=1e-5 * max(1, np.abs(drift).max()))


@pytest.mark.parametrize("case", ["revolute", "prismatic", "helical", "tree"])
def test_mass_matrix_and_bias_are_each_parts_newton_euler(case):
    """M_o = sum_p J_p^T I_p J_p and N_o = sum_p J_p^T (I_p Jd_p v + V_p x* I_p V_p - gravity),
    each part's body Jacobian at its CoM checked by a finite difference of its pose."""
    rng = np.random.default_rng(len(case))
    spec, obj = random_parts_object(rng, case, 3 if case == "tree" else 2)
    m = obj.model
    frames = {}
    for name, part in spec.tree.parts.items():
        joint, X = m.frames[obj.part_frames[name]].parentJoint, m.frames[obj.part_frames[name]].placement
        com = X * pin.SE3(np.eye(3), part.com)
        frames[name] = m.addFrame(pin.Frame(f"com_{name}", joint, 0, com, pin.FrameType.OP_FRAME))
    obj.data = m.createData()  # the model's data must know the new frames
    d = m.createData()
    for _ in range(3):
        q, v = random_state(rng, obj)
        obj.update(q, v)
        pin.computeJointJacobians(m, d, q)
        pin.forwardKinematics(m, d, q, v, np.zeros(obj.nv))
        pin.updateFramePlacements(m, d)
        M, N = np.zeros((obj.nv, obj.nv)), np.zeros(obj.nv)
        for name, part in spec.tree.parts.items():
            fid = frames[name]
            J = pin.getFrameJacobian(m, d, fid, pin.LOCAL)
            X0 = d.oMf[fid].copy()
            h = 1e-6
            d2 = m.createData()
            pin.framesForwardKinematics(m, d2, pin.integrate(m, q, h * v))
            np.testing.assert_allclose(J @ v, pin.log6(X0.inverse() * d2.oMf[fid]).vector / h, atol=1e-4)
            inertia = np.block([[part.mass * np.eye(3), np.zeros((3, 3))], [np.zeros((3, 3)), part.inertia]])
            V = J @ v
            A = pin.getFrameAcceleration(m, d, fid, pin.LOCAL).vector  # Jd v, spatial, at qdd = 0
            lin, ang = V[:3], V[3:]
            gyro = np.concatenate([np.cross(ang, part.mass * lin), np.cross(ang, part.inertia @ ang)])
            grav = np.concatenate([part.mass * X0.rotation.T @ GRAVITY, np.zeros(3)])
            M += J.T @ inertia @ J
            N += J.T @ (inertia @ A + gyro - grav)
        np.testing.assert_allclose(obj.mass_matrix(), M, atol=1e-10)
        np.testing.assert_allclose(obj.nonlinear_effects(), N, atol=1e-9 * max(1, np.abs(N).max()))


def test_model_matches_pybullets_articulated_body():
    """The hinged object, its CoMs, joint origin and axis made general: PyBullet's part
    poses equal Pinocchio's, and its first velocity step under wrenches at the grasps
    (semi-implicit Euler: v1 = v0 + dt a0) gives the acceleration M_o^-1 (G F - N_o)."""
    from coord_sim_bridge.sim import PyBulletCell

    scn = load_scenario(
        HINGED,
        [
            "object.parts.leaf_a.com=[-0.12, -0.02, 0.005]",
            "object.parts.leaf_b.com=[0.1, 0.03, -0.01]",
            "object.parts.leaf_b.joint.origin={position: [0.01, 0.02, 0.0], rpy: [0.1, 0.0, 0.2]}",
            "object.parts.leaf_b.joint.axis=[0.2, 1.0, 0.1]",
            "object.parts.leaf_b.joint.limits=null",
        ],
    )
    cell = PyBulletCell(scn, {a: initial_joint_positions(scn, a) for a in scn.arm_names})
    c, body, dt = cell.client, cell.object, 1e-5
    p.setTimeStep(dt, physicsClientId=c)
    obj = ObjectModel.for_arms(scn, scn.arm_names)
    com_frame = obj.model.addFrame(pin.Frame("root_com", 1, 0, cell._obj_inertial, pin.FrameType.OP_FRAME))
    obj.data, data = obj.model.createData(), obj.model.createData()  # both must know the new frame
    links = [cell.part_link[scn.object.grasp_part(scn.arms[a].grasp)] for a in scn.arm_names]
    rng = np.random.default_rng(3)
    try:
        for _ in range(3):
            q = np.concatenate(
                [root_configuration(rng.normal(size=3) * 0.2 + [0, 0, 1], pin.exp3(rng.normal(size=3))), [rng.normal()]]
            )
            v, F = rng.normal(size=7), 5.0 * rng.normal(size=12)
            obj.update(q, v)
            pos, R = root_pose(q)
            Xc = pin.SE3(R, pos) * cell._obj_inertial
            w = R @ v[3:6]
            p.resetBasePositionAndOrientation(
                body, Xc.translation.tolist(), matrix_to_quat_xyzw(Xc.rotation).tolist(), physicsClientId=c
            )
            p.resetBaseVelocity(
                body, (R @ v[:3] + np.cross(w, Xc.translation - pos)).tolist(), w.tolist(), physicsClientId=c
            )
            p.resetJointState(body, cell.object_joints[0], q[7], v[6], physicsClientId=c)
            truth, model = cell.part_poses(), obj.part_poses()
            for part in truth:
                D = truth[part].inverse() * model[part]
                assert np.abs(D.translation).max() < 1e-6 and np.abs(pin.log3(D.rotation)).max() < 1e-6
            np.testing.assert_allclose(cell.object_joint_state()[0], q[7:], atol=1e-12)
            for i, (Xg, link) in enumerate(zip(obj.grasp_poses(), links)):
                p.applyExternalForce(body, link, F[6 * i : 6 * i + 3].tolist(), Xg.translation.tolist(), p.WORLD_FRAME)
                p.applyExternalTorque(body, link, F[6 * i + 3 : 6 * i + 6].tolist(), p.WORLD_FRAME)
            lin0, ang0 = map(np.array, p.getBaseVelocity(body, physicsClientId=c))
            rate0 = cell.object_joint_state()[1]
            p.stepSimulation(physicsClientId=c)
            lin1, ang1 = map(np.array, p.getBaseVelocity(body, physicsClientId=c))
            measured = np.concatenate(
                [(lin1 - lin0) / dt, (ang1 - ang0) / dt, (cell.object_joint_state()[1] - rate0) / dt]
            )
            a = np.linalg.solve(obj.mass_matrix(), obj.grasp_map() @ F - obj.nonlinear_effects())
            pin.forwardKinematics(obj.model, data, q, v, a)
            pin.updateFramePlacements(obj.model, data)
            com_acc = pin.getFrameClassicalAcceleration(obj.model, data, com_frame, pin.LOCAL_WORLD_ALIGNED).vector
            expected = np.concatenate([com_acc, a[6:]])
            np.testing.assert_allclose(measured, expected, rtol=0, atol=1e-8 * np.abs(expected).max())
    finally:
        cell.close()


def test_pybullet_has_no_helical_joint():
    from coord_sim_bridge.sim import PyBulletCell

    scn = load_scenario(HINGED, ["object.parts.leaf_b.joint.type=helical", "object.parts.leaf_b.joint.pitch=0.01"])
    with pytest.raises(ValueError, match=r"object\.parts\.leaf_b\.joint\.type: PyBullet has no helical joint"):
        PyBulletCell(scn, {a: initial_joint_positions(scn, a) for a in scn.arm_names})


# ---------------------------------------------------------------------- estimation
@pytest.mark.parametrize("case, k", CASES[:-1])  # the series case leaves a part without a grasp
def test_state_estimate_round_trip_through_the_contact_states(case, k):
    rng = np.random.default_rng(7 + k + len(case))
    _, obj = random_parts_object(rng, case, k)
    for _ in range(5):
        q, v = random_state(rng, obj)
        if case in ("revolute", "helical"):
            q[7] = rng.uniform(-12.0, 12.0)  # several turns: taken nearest the reference (or the thread)
        obj.update(q, v)
        tools = [X.copy() for X in obj.grasp_poses()]
        twists = [obj.grasp_map()[:, 6 * i : 6 * i + 6].T @ v for i in range(k)]
        reference = q + 0.3 * rng.uniform(-1, 1, obj.nq) if case != "helical" else None
        q_est, v_est = estimate_parts_state(obj, tools, twists, reference)
        np.testing.assert_allclose(q_est[:3], q[:3], atol=1e-12)
        np.testing.assert_allclose(root_pose(q_est)[1], root_pose(q)[1], atol=1e-12)
        np.testing.assert_allclose(q_est[7:], q[7:], atol=1e-9)
        np.testing.assert_allclose(v_est, v, atol=1e-9)
        position, velocity = state_to_world(q_est, v_est)
        q2, v2 = state_from_world(position, velocity)
        np.testing.assert_allclose(q2[7:], q[7:], atol=1e-9)
        np.testing.assert_allclose(v2, v, atol=1e-9)


def test_estimate_averages_the_grasps_of_a_part_and_needs_one_on_each():
    rng = np.random.default_rng(11)
    _, obj = random_parts_object(rng, "revolute", 3)  # two grasps on the root part
    q, v = random_state(rng, obj)
    obj.update(q, v)
    tools = [X.copy() for X in obj.grasp_poses()]
    twists = [obj.grasp_map()[:, 6 * i : 6 * i + 6].T @ v for i in range(3)]
    bumped = [tools[0] * pin.SE3(np.eye(3), np.array([1e-3, 0, 0])), tools[1], tools[2]]
    q_est, _ = estimate_parts_state(obj, bumped, twists)
    # One of two root grasps off by 1 mm moves the root by about half of it.
    assert np.linalg.norm(q_est[:3] - q[:3]) == pytest.approx(0.5e-3, rel=0.05)
    _, lone = random_parts_object(rng, "series", 2)
    lone.update(*random_state(rng, lone))
    with pytest.raises(ValueError, match="no grasp on the part"):
        estimate_parts_state(lone, [X.copy() for X in lone.grasp_poses()], [np.zeros(6), np.zeros(6)])


# ---------------------------------------------------------------------- the law
def _law(rng, obj: ObjectModel, k: int) -> CoordinatorLaw:
    A = rng.normal(size=(6 * k, 6 * k))
    traj = SE3Trajectory([0.0, 1.0], [np.zeros(3), rng.normal(size=3)], [np.eye(3), pin.exp3(rng.normal(size=3))])
    joints = JointTrajectory([0.0, 1.0], rng.normal(size=(2, obj.nj)))
    pairs = [(0, 1, 20.0)] + ([(1, 2, 7.0)] if k > 2 else [])
    kp, kv = rng.uniform(100, 400, obj.nj), rng.uniform(10, 40, obj.nj)
    return CoordinatorLaw(
        obj, traj, np.full(6, 400.0), np.full(6, 40.0), A @ A.T + np.eye(6 * k), pairs, joints, kp, kv
    )


@pytest.mark.parametrize("robot", ["ur5e", "iiwa14"])
@pytest.mark.parametrize("case, k", CASES)
def test_decentralized_equals_centralized_for_parts(robot, case, k):
    """(40)-(44) stacked = (17) with M_h, N_h of (15)-(16), for nv = 7 and 8."""
    rng = np.random.default_rng(100 * k + len(case) + len(robot))
    for _ in range(5):
        arms, postures = random_arms(rng, robot, k)
        _, obj = random_parts_object(rng, case, k)
        law = _law(rng, obj, k)
        q, v = random_state(rng, obj)
        out = law.compute(float(rng.uniform(0.0, 1.0)), q, v)
        assert out.accel.shape == (obj.nv,) and out.error.shape == (obj.nv,)
        tau_dec = np.concatenate(
            [
                arm_torque(a, out.psi[6 * i : 6 * i + 6], out.f_s[6 * i : 6 * i + 6], p)
                for i, (a, p) in enumerate(zip(arms, postures))
            ]
        )
        tau_cen = centralized_torque(arms, law.model, out.accel, law.P, out.f_internal, postures)
        np.testing.assert_allclose(tau_dec, tau_cen, rtol=0.0, atol=1e-9 * max(1.0, np.abs(tau_cen).max()))
        # Physics: the closed chain's own dynamics under these torques.
        arms, postures = random_arms(rng, robot, k, damping=0.0)
        out = law.compute(float(rng.uniform(0.0, 1.0)), q, v)
        tau = np.concatenate(
            [
                arm_torque(a, out.psi[6 * i : 6 * i + 6], out.f_s[6 * i : 6 * i + 6], p)
                for i, (a, p) in enumerate(zip(arms, postures))
            ]
        )
        _, xdd, lam = closed_chain_accelerations(arms, law.model, tau)
        np.testing.assert_allclose(xdd, out.accel, rtol=0.0, atol=1e-7 * max(1.0, np.abs(out.accel).max()))
        np.testing.assert_allclose(lam, out.f_s, rtol=0.0, atol=1e-7 * max(1.0, np.abs(out.f_s).max()))


def test_joint_error_and_its_gains_enter_the_commanded_acceleration():
    rng = np.random.default_rng(5)
    _, obj = random_parts_object(rng, "tree", 3)
    law = _law(rng, obj, 3)
    q, v = random_state(rng, obj)
    t = 0.4
    a, e, ed = law.desired_acceleration(t, q, v)
    d = law.joint_trajectory.sample(t)
    np.testing.assert_allclose(e[6:], q[7:] - d.position)
    np.testing.assert_allclose(ed[6:], v[6:] - d.velocity)
    np.testing.assert_allclose(a[6:], d.acceleration - law.joint_kv * ed[6:] - law.joint_kp * e[6:])
    with pytest.raises(ValueError, match="joint trajectory"):
        CoordinatorLaw(obj, law.trajectory, law.kp, law.kv, law.P)


# ---------------------------------------------------------------------- the group
def test_the_last_arm_of_a_part_may_not_leave():
    scn = load_scenario(scenario_path("three_arm_hinge"))
    core = CoordinatorCore(scn)
    ok, note = core.leave_check("right")
    assert not ok and "last arm on part light_leaf" in note
    assert core.parts_without_arm(["left", "front"]) == ["light_leaf"]
    assert core.parts_without_arm(["front", "right"]) == []
    with pytest.raises(ValueError, match="contact_odom"):
        CoordinatorCore(scn, "object_odom")


def test_the_coordinator_computes_from_contact_states_alone():
    """Contact states of a known hinged state in, the estimate and a command out."""
    scn = load_scenario(HINGED)
    core = CoordinatorCore(scn)
    model = core.law.model
    q = np.concatenate([root_configuration(np.array([0.0, -0.1, 0.45]), np.eye(3)), [0.2]])
    v = np.array([0.01, 0.0, 0.02, 0.0, 0.1, 0.0, 0.3])
    model.update(q, v)
    out = None
    for i, a in enumerate(core.members):
        out = core.on_contact(a, 0, model.grasp_poses()[i].copy(), model.grasp_map()[:, 6 * i : 6 * i + 6].T @ v)
    ns, q_est, v_est = core.last_estimate
    np.testing.assert_allclose(q_est, q, atol=1e-12)
    np.testing.assert_allclose(v_est, v, atol=1e-12)
    assert out.error[6] == pytest.approx(0.2) and out.psi.shape == (12,)
    np.testing.assert_allclose(model.grasp_map() @ out.f_s, model.mass_matrix() @ out.accel + model.nonlinear_effects())
