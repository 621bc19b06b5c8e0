"""Junctions between parts (memo 3.2 example (1), 3.3 eqs. (36)-(39)): PyBullet's
force/torque sensor's frame and sign on a hanging part, the junction model against each
part's own Newton-Euler equations and against PyBullet's sensor on a moving object, the
squeeze modes and load-sharing options keeping G F_s = f and F_Ic in null(G), and the
scenario checks."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pybullet as p
import pytest

from conftest import scenario_path
from coord_common.cell import initial_joint_positions
from coord_common.config import ConfigError, load_scenario
from coord_common.junctions import JunctionModel, part_mass_shares
from coord_common.object_model import ObjectModel, root_configuration, root_pose
from coord_common.se3 import matrix_to_quat_xyzw
from coord_coordinator.coordinator import CoordinatorCore
from coord_coordinator.coordinator_law import coordinator_from_scenario
from coord_coordinator.distributors import make_split

PLATE = scenario_path("plate_and_bolt")
HINGED = scenario_path("hinged_fold")
GRAVITY = np.array([0.0, 0.0, -9.81])


def squeeze(mode: str, force: float = 5.0) -> str:
    return f"controller.squeeze=[{{junction: seat, force: {force}, axis: [1.0, 0.0, 0.0], mode: {mode}}}]"


# A tree with junctions of every kind the simulator has: the bolt, a plate fixed to it, a
# lever on a revolute joint on the plate, a tip fixed to the lever (no arm: it shares the
# lever's), and a slider on a prismatic joint on the bolt; CoMs, origins and axes general.
TREE = (
    "object.parts={"
    "bolt: {mass: 4.0, size: [0.36, 0.12, 0.12], center: [-0.02, 0, 0], com: [-0.03, 0.01, 0.005]}, "
    "plate: {mass: 0.5, size: [0.02, 0.18, 0.18], center: [0.01, 0, 0], com: [0.012, -0.01, 0.02], "
    "joint: {name: seat, parent: bolt, type: fixed, origin: {position: [0.16, 0.01, 0.0], rpy: [0.1, 0.2, -0.1]}}}, "
    "lever: {mass: 0.8, size: [0.2, 0.03, 0.03], center: [0.1, 0, 0], com: [0.09, 0.004, -0.003], "
    "joint: {name: pivot, parent: plate, type: revolute, origin: {position: [0.02, 0.05, 0.0], rpy: [0, 0.3, 0]}, "
    "axis: [0.1, 1.0, 0.2], initial: 0.2}}, "
    "tip: {mass: 0.3, size: [0.04, 0.04, 0.04], com: [0.01, 0.0, 0.01], "
    "joint: {name: tip_mount, parent: lever, type: fixed, origin: {position: [0.2, 0.0, 0.0], rpy: [0.2, 0, 0]}}}, "
    "slider: {mass: 0.6, size: [0.1, 0.05, 0.05], com: [0.0, 0.01, 0.0], "
    "joint: {name: rail, parent: bolt, type: prismatic, origin: {position: [-0.1, 0.0, 0.1]}, axis: [1.0, 0.2, 0.0], "
    "initial: 0.01}}}"
)
TREE_ARMS = [
    TREE,
    "object.grasps={bolt_end: {part: bolt, position: [-0.2, 0, 0], rpy: [0, 1.5707963267948966, 0]}, "
    "plate_face: {part: plate, position: [0.02, 0, 0], rpy: [0, 1.5707963267948966, 3.141592653589793]}, "
    "lever_end: {part: lever, position: [0.2, 0, 0], rpy: [0, 1.5707963267948966, 3.141592653589793]}, "
    "slider_top: {part: slider, position: [0, 0, 0.025], rpy: [3.141592653589793, 0, 0]}}",
    "arms.third={robot: ur5e, base: {position: [0.2, 0.7, 0.0]}, grasp: lever_end, "
    "seed: [0.0, -1.2, 1.5, -1.8, -1.57, 0.0]}",
    "arms.fourth={robot: ur5e, base: {position: [-0.2, 0.7, 0.0]}, grasp: slider_top, "
    "seed: [0.0, -1.2, 1.5, -1.8, -1.57, 0.0]}",
    "trajectory.waypoints=[{time: 0.0, position: [0.01, -0.15, 0.45]}, {time: 1.0, position: [0.1, -0.1, 0.5], "
    "rpy: [0.2, -0.1, 0.3], joints: {pivot: 0.5, rail: 0.04}}]",
]


def random_state(rng, obj: ObjectModel):
    root = root_configuration(rng.normal(size=3), pin.exp3(rng.normal(size=3)))
    q = np.concatenate([root, 0.3 * rng.normal(size=obj.nj)])
    return q, rng.normal(size=obj.nv)


# ---------------------------------------------------------------------- the model
def subtree_newton_euler(spec, obj: ObjectModel, q, v, a, F) -> dict[str, np.ndarray]:
    """Independently of JunctionModel: each junction's wrench as the sum over the parts below
    it of m a_com - m g and I alpha + w x I w (world axes, each part's CoM from Pinocchio's
    kinematics), minus the grasp wrenches on them, moved to the junction frame."""
    m, d = obj.model, obj.model.createData()
    pin.forwardKinematics(m, d, q, v, a)
    tree = spec.tree
    world = {}
    for name, part in tree.parts.items():
        b, X = obj.part_placements[name]
        oX = d.oMi[b] * X  # the part's frame in the world
        r = X.act(part.com)  # the CoM in the body's frame
        vb, ab = d.v[b], d.a[b]
        w_b = vb.angular
        acc_b = ab.linear + np.cross(ab.angular, r) + np.cross(w_b, vb.linear + np.cross(w_b, r))
        R = d.oMi[b].rotation
        w, alpha = R @ w_b, R @ ab.angular
        I_w = oX.rotation @ part.inertia @ oX.rotation.T
        world[name] = (oX.act(part.com), part.mass * (R @ acc_b - GRAVITY), I_w @ alpha + np.cross(w, I_w @ w))
    grasp_at = {}
    for i, (b, fid) in enumerate(zip(obj.grasp_bodies, obj.grasp_ids)):
        grasp_at.setdefault(obj.grasp_parts[i], []).append((d.oMi[b].act(m.frames[fid].placement.translation), i))
    out = {}
    for j, child in tree.junction_part.items():
        b, X = obj.part_placements[child]
        XJ = d.oMi[b] * X
        f, mom = np.zeros(3), np.zeros(3)
        for part in tree.below(child):
            c, fi, mi = world[part]
            f, mom = f + fi, mom + mi + np.cross(c - XJ.translation, fi)
            for pg, i in grasp_at.get(part, []):
                w = F[6 * i : 6 * i + 6]
                f, mom = f - w[:3], mom - w[3:] - np.cross(pg - XJ.translation, w[:3])
        out[j] = np.concatenate([XJ.rotation.T @ f, XJ.rotation.T @ mom])
    return out


def test_junction_wrenches_are_each_sides_newton_euler(rng):
    """Fixed (with a moving joint hanging from it, and a fixed part without an arm), revolute and
    prismatic junctions, at random states, accelerations and grasp wrenches: the model equals the
    parts' own Newton-Euler summed below each junction, and for a moving joint Pinocchio's
    transmitted force; its linear part D is the map of the grasp wrenches at a fixed acceleration."""
    scn = load_scenario(PLATE, TREE_ARMS)
    obj = ObjectModel.for_arms(scn, scn.arm_names)
    jm = JunctionModel(obj, scn.object.tree)
    assert jm.names == ["seat", "pivot", "tip_mount", "rail"]
    for _ in range(5):
        q, v = random_state(rng, obj)
        a, F = rng.normal(size=obj.nv), 10.0 * rng.normal(size=6 * obj.k)
        W = jm.wrenches(q, v, a, F)
        ref = subtree_newton_euler(scn.object, obj, q, v, a, F)
        for r, j in enumerate(jm.names):
            np.testing.assert_allclose(W[r], ref[j], rtol=0, atol=1e-9 * max(1.0, np.abs(ref[j]).max()))
        for J, row in zip(jm.junctions, W):
            if J.moves:
                np.testing.assert_allclose(row, jm.data.f[J.body].vector, atol=1e-12)
        dF = rng.normal(size=6 * obj.k)
        D = jm.external_map()
        np.testing.assert_allclose(jm.wrenches(q, v, a, F + dF).ravel(), W.ravel() + D @ dF, atol=1e-9)


def test_a_junction_squeeze_at_rest_is_exactly_f_I_and_internal(rng):
    """(36)-(39): the request built from each side's transport W_i is internal (G F = 0) for a
    rigid pair, and at rest (no gravity) the junction carries exactly the squeeze along its axis."""
    scn = load_scenario(PLATE, ["gravity=[0, 0, 0]"])
    law = coordinator_from_scenario(scn)
    obj, jm = law.model, law.junctions
    q, _ = random_state(rng, obj)
    v = np.zeros(obj.nv)
    obj.update(q, v)
    jm.locate(q)
    axis = np.array([0.6, 0.8, 0.0])
    F = 7.0 * jm.squeeze_request(0, axis)
    np.testing.assert_allclose(obj.grasp_map() @ F, 0.0, atol=1e-12)
    W = jm.wrenches(q, v, np.zeros(obj.nv), F)
    np.testing.assert_allclose(W[0], np.concatenate([7.0 * axis, np.zeros(3)]), atol=1e-12)


# ---------------------------------------------------------------------- every mode keeps the motion
MODES = ["constant", "margin", "model", "measured"]
SPLITS = [[], ["distribution.weights=part_mass"], ["distribution.method=junction"]]


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("split", SPLITS, ids=["P=I", "part_mass", "junction"])
@pytest.mark.parametrize("obj_case", ["plate_and_bolt", "tree"])
def test_every_mode_keeps_the_motion_and_f_ic_internal(mode, split, obj_case, rng):
    """In every mode and with every load-sharing option G F_s = f = M_o a + N_o (the motion is
    untouched) and F_Ic lies in null(G), to 1e-9; `model` makes the predicted squeeze f_I, and the
    junction split makes every junction carry only its commanded squeeze."""
    more = TREE_ARMS if obj_case == "tree" else []
    scn = load_scenario(PLATE, [*more, squeeze(mode), *split])
    law = coordinator_from_scenario(scn)
    split_ = make_split(scn)
    obj, jm = law.model, law.junctions
    offsets = np.array([1.5]) if mode == "measured" else None
    for _ in range(4):
        q, v = random_state(rng, obj)
        t = float(rng.uniform(0.0, 1.0))
        out = law.compute(
            t,
            q,
            v,
            distribute=split_.distributor(scn.arm_names, law),
            junction_offsets=offsets,
            relieve_junctions=split_.relieves_junctions,
        )
        G = obj.grasp_map()
        f = obj.mass_matrix() @ out.accel + obj.nonlinear_effects()
        scale = max(1.0, np.abs(f).max())
        np.testing.assert_allclose(G @ out.f_s, f, rtol=0, atol=1e-9 * scale)
        np.testing.assert_allclose(G @ out.f_internal, 0.0, atol=1e-9 * max(1.0, np.abs(out.f_internal).max()))
        np.testing.assert_allclose(np.linalg.norm(out.f_not_internal), 0.0, atol=1e-9) if obj_case != "tree" else None
        W = out.junction_wrenches
        np.testing.assert_allclose(W.ravel(), jm.wrenches(q, v, out.accel, out.f_s).ravel(), atol=1e-9 * scale)
        seat = W[0, :3] @ np.array([1.0, 0.0, 0.0])
        js = law.junction_squeezes[0]
        if split_.relieves_junctions:
            target = js.force + js.margin + (1.5 if mode == "measured" else 0.0)
            expected = law.junction_targets
            assert expected[0, 0] == pytest.approx(target)
            if obj_case == "plate_and_bolt":
                np.testing.assert_allclose(W, expected, atol=1e-9 * scale)
        elif mode == "model":
            assert seat == pytest.approx(5.0, abs=1e-9 * scale)
        assert out.junction_squeeze.shape == (1,)


def test_part_mass_weights_follow_the_parts_masses():
    scn = load_scenario(PLATE, ["distribution.weights=part_mass"])
    np.testing.assert_allclose(part_mass_shares(scn.object.tree, ["bolt", "plate"]), [4.0, 0.5])
    law = coordinator_from_scenario(scn)
    np.testing.assert_allclose(law.P, np.concatenate([np.full(6, 1 / 4.0), np.full(6, 1 / 0.5)]))
    # A part no arm holds gives its mass up the tree (the tip to the lever), else down.
    tree = load_scenario(PLATE, TREE_ARMS).object.tree
    np.testing.assert_allclose(part_mass_shares(tree, ["bolt", "plate", "lever", "slider"]), [4.0, 0.5, 1.1, 0.6])
    np.testing.assert_allclose(part_mass_shares(tree, ["plate", "lever"]), [5.1, 1.1])


def test_measured_mode_integrates_the_sensed_squeeze_from_its_third_step():
    """The wrench sensed at a stamp is a source of that stamp's step; the correction integrates
    gain dt (f_I - u.f) once the law has run two steps (what it senses answers its command)."""
    scn = load_scenario(PLATE, [squeeze("measured")])
    core = CoordinatorCore(scn)
    assert core.junction_sources == ["/junction/seat"]
    sensed = np.array([3.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    from coord_common.stamps import StepClock

    clock = StepClock(scn.dt)
    obj = ObjectModel.for_arms(scn, scn.arm_names)
    q = np.concatenate([root_configuration(scn.object.initial_pose.position, np.eye(3))])
    obj.update(q, np.zeros(6))
    poses = obj.grasp_poses()
    outs = []
    for k in range(4):
        ns = clock.stamp(k)
        assert core.on_junction_wrench("seat", ns, sensed) is None  # the contact states are not in yet
        out = None
        for a, X in zip(scn.arm_names, poses):
            out = core.on_contact(a, ns, X, np.zeros(6)) or out
        outs.append(out)
    assert all(o is not None for o in outs)
    gain_dt = 200.0 * scn.dt
    np.testing.assert_allclose(core.junction_correction, [2 * gain_dt * (5.0 - 3.0)])
    assert outs[0].junction_squeeze[0] == pytest.approx(5.0)
    assert outs[3].junction_squeeze[0] == pytest.approx(5.0 + 2 * gain_dt * 2.0)
    with pytest.raises(ValueError, match="no squeeze in measured mode"):
        core.on_junction_wrench("elsewhere", clock.stamp(5), sensed)


# ---------------------------------------------------------------------- PyBullet's sensor
@pytest.mark.parametrize(
    "name, overrides",
    [("plate_and_bolt", []), ("telescoping_slide", []), ("three_arm_hinge", []),
     ("hinged_fold", ["object.parts.leaf_b.inertia=[0.01, 0.02, 0.025]"])],
)
def test_pybullets_part_inertias_are_the_scenarios(name, overrides):
    """PyBullet 3.2.7 applies a localInertiaDiagonal given with a damping to the base whatever the
    link: every part's principal inertias in the simulator must be the scenario's (the root's
    had been the last link's)."""
    from coord_sim_bridge.sim import PyBulletCell

    scn = load_scenario(scenario_path(name), overrides)
    cell = PyBulletCell(scn, {a: np.asarray(scn.arms[a].seed) for a in scn.arm_names})
    try:
        for part, link in cell.part_link.items():
            info = p.getDynamicsInfo(cell.object, link, physicsClientId=cell.client)
            assert info[0] == scn.object.tree.parts[part].mass
            np.testing.assert_allclose(info[2], np.linalg.eigvalsh(scn.object.tree.parts[part].inertia), rtol=1e-12)
    finally:
        cell.close()


def _hold_base(cell) -> None:
    pos, orn = p.getBasePositionAndOrientation(cell.object, physicsClientId=cell.client)
    cid = p.createConstraint(
        cell.object, -1, -1, -1, p.JOINT_FIXED, [0, 0, 0], [0, 0, 0], pos, [0, 0, 0, 1], orn,
        physicsClientId=cell.client,
    )
    p.changeConstraint(cid, maxForce=1e6, physicsClientId=cell.client)


@pytest.mark.parametrize(
    "path, overrides, junction",
    [
        (PLATE, ["object.initial_pose={position: [0, 0, 1], rpy: [0.3, -0.2, 0.5]}",
                 "object.parts.plate.com=[0.012, -0.03, 0.04]"], "seat"),
        # The leaf folded 90 deg down hangs at rest below its hinge.
        (HINGED, ["object.parts.leaf_b.joint.initial=1.5707963267948966",
                  "trajectory.waypoints=[{time: 0.0, position: [0.0, -0.1, 0.45], "
                  "joints: {hinge: 1.5707963267948966}}]"],
         "hinge"),
    ],
    ids=["fixed", "revolute"],
)
def test_sensor_frame_and_sign_a_hanging_part_carries_its_weight(path, overrides, junction):
    """The object's root held still, no arm attached: the junction's sensed wrench is the child's
    weight held up, [f; m] = [-m g; (c - o) x (-m g)] in the junction frame (o its origin, c the
    child's CoM), i.e. what the parent applies to the child."""
    from coord_sim_bridge.sim import PyBulletCell

    scn = load_scenario(path, overrides)
    cell = PyBulletCell(scn, {a: np.asarray(scn.arms[a].seed) for a in scn.arm_names})  # no arm attached
    try:
        _hold_base(cell)
        for _ in range(200):
            cell.step()
        r = cell.junction_names.index(junction)
        W = cell.junction_wrenches()[r]
        child = scn.object.tree.junction_part[junction]
        X = cell.part_pose(child)  # the junction frame
        part = scn.object.tree.parts[child]
        f = -part.mass * GRAVITY
        m = np.cross(X.rotation @ part.com, f)
        expected = np.concatenate([X.rotation.T @ f, X.rotation.T @ m])
        np.testing.assert_allclose(W, expected, rtol=0, atol=1e-6 * part.mass * 9.81)
        assert W[:3] @ (X.rotation.T @ np.array([0.0, 0.0, 1.0])) > 0.0  # held up, not pulled down
    finally:
        cell.close()


def _set_state(cell, obj, q, v) -> None:
    c, body = cell.client, cell.object
    pos, R = root_pose(q)
    Xc = pin.SE3(R, pos) * cell._obj_inertial
    w = R @ v[3:6]
    p.resetBasePositionAndOrientation(body, Xc.translation.tolist(), matrix_to_quat_xyzw(Xc.rotation).tolist(),
                                      physicsClientId=c)
    p.resetBaseVelocity(body, (R @ v[:3] + np.cross(w, Xc.translation - pos)).tolist(), w.tolist(), physicsClientId=c)
    for link, qj, vj in zip(cell.object_joints, q[7:], v[6:]):
        p.resetJointState(body, link, qj, vj, physicsClientId=c)


def _push(cell, scn, obj, F) -> None:
    links = [cell.part_link[scn.object.grasp_part(scn.arms[a].grasp)] for a in scn.arm_names]
    for i, (Xg, link) in enumerate(zip(obj.grasp_poses(), links)):
        p.applyExternalForce(cell.object, link, F[6 * i : 6 * i + 3].tolist(), Xg.translation.tolist(), p.WORLD_FRAME,
                             physicsClientId=cell.client)
        p.applyExternalTorque(cell.object, link, F[6 * i + 3 : 6 * i + 6].tolist(), p.WORLD_FRAME,
                              physicsClientId=cell.client)


@pytest.mark.parametrize("case", ["plate_and_bolt", "tree"])
def test_predicted_junction_wrench_matches_pybullets_sensor_on_a_moving_object(case, rng):
    """A free object moving (any velocity of translation, joints at rest) under random wrenches at
    its grasps, which accelerate it and turn it: PyBullet's sensed junction wrenches equal the
    model's prediction from the same state and wrenches, within 1 % (seen: 1e-7)."""
    from coord_sim_bridge.sim import PyBulletCell

    scn = load_scenario(PLATE, TREE_ARMS if case == "tree" else [])
    cell = PyBulletCell(scn, {a: np.asarray(scn.arms[a].seed) for a in scn.arm_names})  # no arm attached
    p.setTimeStep(1e-4, physicsClientId=cell.client)
    obj = ObjectModel.for_arms(scn, scn.arm_names)
    jm = JunctionModel(obj, scn.object.tree)
    assert cell.junction_names == jm.names
    try:
        worst = 0.0
        for _ in range(4):
            q, v = random_state(rng, obj)
            v[3:] = 0.0  # no rotation: see the next test
            F = 10.0 * rng.normal(size=6 * obj.k)
            obj.update(q, v)
            _set_state(cell, obj, q, v)
            _push(cell, scn, obj, F)
            p.stepSimulation(physicsClientId=cell.client)
            predicted = jm.wrenches(q, v, jm.acceleration(q, v, F), F)
            sensed = cell.junction_wrenches()
            worst = max(worst, np.abs(sensed - predicted).max() / np.abs(predicted).max())
        assert worst < 0.01, worst
    finally:
        cell.close()


def test_pybullets_sensor_errs_on_a_rotating_floating_base():
    """The limit found (docs/junctions.md): PyBullet 3.2.7's sensor on a floating base adds a
    velocity-product term once the base rotates (its joint-feedback pass after the constraint
    solve adds velocity terms again). The bolt turning at 2 rad/s about z while moving at 1 m/s
    along x, no force: the plate needs 0.34 N towards the axis, and the sensor reads 0.67 N
    more, across. Bounded by the base's own bias m ω v (8 N). If this fails, update the docs."""
    from coord_sim_bridge.sim import PyBulletCell

    scn = load_scenario(PLATE, ["gravity=[0, 0, 0]"])
    cell = PyBulletCell(scn, {a: initial_joint_positions(scn, a) for a in scn.arm_names})
    p.setTimeStep(1e-4, physicsClientId=cell.client)
    obj = ObjectModel.for_arms(scn, scn.arm_names)
    jm = JunctionModel(obj, scn.object.tree)
    try:
        q = np.concatenate([root_configuration(np.array([0.0, 0.0, 1.0]), np.eye(3))])
        v = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 2.0])
        obj.update(q, v)
        _set_state(cell, obj, q, v)
        p.stepSimulation(physicsClientId=cell.client)
        predicted = jm.wrenches(q, v, jm.acceleration(q, v, np.zeros(12)), np.zeros(12))[0]
        sensed = cell.junction_wrenches()[0]
        np.testing.assert_allclose(predicted, [-0.5 * 2.0**2 * 0.1689, 0, 0, 0, 0, 0], atol=1e-3)  # m w² r
        error = np.linalg.norm(sensed[:3] - predicted[:3])
        assert 0.1 < error < 4.0 * 2.0 * 1.0, error
    finally:
        cell.close()


# ---------------------------------------------------------------------- the scenario checks
@pytest.mark.parametrize(
    "override, key, text",
    [
        ("controller.squeeze=[{junction: nowhere, force: 5}]", "controller.squeeze[0].junction", "unknown junction"),
        ("controller.squeeze=[{force: 5}]", "controller.squeeze[0].between", "or give `junction`"),
        ("controller.squeeze=[{between: [left, right], junction: seat, force: 5}]", "controller.squeeze[0].junction",
         "not both"),
        ("controller.squeeze=[{between: [left, right], force: 5, mode: model}]", "controller.squeeze[0].mode",
         "only a squeeze at a junction"),
        ("controller.squeeze=[{junction: seat, force: 5, mode: measured, gain: 600}]", "controller.squeeze[0].gain",
         "below 0.5"),
        ("controller.squeeze=[{junction: seat, force: 5, mode: sometimes}]", "controller.squeeze[0].mode",
         "must be one of"),
        ("controller.squeeze=[{junction: seat, force: 5, axis: [0, 0, 0]}]", "controller.squeeze[0].axis",
         "must not be zero"),
        ("arms.right.grasp=bolt_end", "arms.right.grasp", ""),
    ],
)
def test_bad_junction_squeezes_name_their_key(override, key, text):
    with pytest.raises(ConfigError) as err:
        load_scenario(PLATE, [override])
    assert err.value.key == key or str(err.value).startswith(key), str(err.value)
    assert text in str(err.value)


def test_junction_squeezes_refused_where_they_cannot_act():
    # A slide transmits no force along itself.
    with pytest.raises(ConfigError, match="prismatic joint") as err:
        load_scenario(scenario_path("telescoping_slide"), ["controller.squeeze=[{junction: extension, force: 5}]"])
    assert str(err.value).startswith("controller.squeeze[0].axis")
    # Across it, it does.
    load_scenario(
        scenario_path("telescoping_slide"), ["controller.squeeze=[{junction: extension, force: 5, axis: [0, 0, 1]}]"]
    )
    # A side no arm holds: both arms on the bolt.
    two_on_bolt = [
        "object.grasps.plate_face.part=bolt",
        "object.grasps.plate_face.position=[0.16, 0, 0]",
    ]
    with pytest.raises(ConfigError, match="no arm grasps the child side of seat") as err:
        load_scenario(PLATE, two_on_bolt)
    assert str(err.value).startswith("controller.squeeze[0].junction")
    with pytest.raises(ConfigError, match="junction needs an object with junctions") as err:
        load_scenario(scenario_path("two_arm_transport"), ["distribution.method=junction"])
    assert str(err.value).startswith("distribution.method")
    with pytest.raises(ConfigError, match="part_mass weights are for") as err:
        load_scenario(PLATE, ["distribution.method=squeeze_free", "distribution.weights=part_mass"])


def test_fixed_joints_are_named_uniquely():
    with pytest.raises(ConfigError, match="named twice") as err:
        load_scenario(PLATE, ["object.parts.plate.joint.name=bolt_mount", "object.parts.bolt.joint=null",
                              "object.parts.extra={mass: 0.1, size: [0.01, 0.01, 0.01], joint: "
                              "{name: bolt_mount, parent: bolt, type: fixed}}"])
    assert "object.parts.extra.joint.name" in str(err.value)
