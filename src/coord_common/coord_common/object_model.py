"""The object, or parts-matching system, as a Pinocchio model with a free-flyer root.

Generalized coordinates x are Pinocchio's configuration q (root position and
quaternion, then any relative joints between parts); generalized velocities
xd are Pinocchio's v (root twist in the root's own axes, then joint rates).
Contact twists and wrenches are taken at each grasp frame's origin with
world-aligned axes (Pinocchio's LOCAL_WORLD_ALIGNED).

With G := J_o^T (READING-NOTES section 1) the memo's (3) and (9) read

    M_o(x) xdd + N_o(x, xd) = G(x) F_o          (3)
    v_cont = G(x)^T xd                           (9)

where F_o stacks the wrenches the arms apply to the object. A relative joint
(prismatic, revolute, helical) between two parts is one more Pinocchio joint:
nothing here assumes nv = 6 (docs/parts.md).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin

from coord_common.arm_model import lower_triangle, symmetric_from_upper
from coord_common.config import JointSpec, ObjectSpec, Scenario
from coord_common.se3 import cross3

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class ObjectModel:
    """Dynamics and grasp map of the object. Call `update(q, v)` once per cycle,
    then read the cached quantities."""

    def __init__(self, model: pin.Model, grasp_frames: list[str]):
        if model.joints[1].shortname() != "JointModelFreeFlyer":
            raise ValueError("the object's first joint must be a free flyer")
        self.model = model
        self.data = model.createData()
        self.grasp_names = list(grasp_frames)
        self.grasp_ids = []
        for name in grasp_frames:
            if not model.existFrame(name):
                raise ValueError(f"object model has no frame {name!r}")
            self.grasp_ids.append(model.getFrameId(name))
        self.k = len(grasp_frames)
        self.nq, self.nv = model.nq, model.nv
        self.nj = model.nv - 6  # joint coordinates after the root's
        for j in range(2, model.njoints):
            if model.joints[j].nq != 1 or model.joints[j].nv != 1:
                raise ValueError(f"object joint {model.names[j]!r}: only one-coordinate joints are supported")
        self.joint_names = [model.names[j] for j in range(2, model.njoints)]
        self.grasp_bodies = [model.frames[f].parentJoint for f in self.grasp_ids]  # Pinocchio joint of each grasp
        self.joint_damping = np.zeros(self.nv)  # viscous, on the joint coordinates (a model from a spec)
        self.part_frames: dict[str, int] = {}  # part -> its frame (a model from a spec)
        # A model from a spec: each part's Pinocchio joint and frame in it, its inertia, each grasp's part.
        self.part_placements: dict[str, tuple[int, pin.SE3]] = {}
        self.part_inertias: dict[str, pin.Inertia] = {}
        self.grasp_parts: list[str] = []
        self._zero_v = np.zeros(self.nv)
        self.G = np.zeros((self.nv, 6 * self.k))
        self.drift = np.zeros(6 * self.k)
        self.M = np.zeros((self.nv, self.nv))
        self._lower = lower_triangle(self.nv)
        self.N = np.zeros(self.nv)

    @classmethod
    def from_spec(cls, spec: ObjectSpec, gravity: np.ndarray, mass_scale: float = 1.0) -> ObjectModel:
        """The object's tree of parts from a scenario's object section: a free-flyer root
        (the root part), then one Pinocchio joint per moving joint, in declaration order;
        a fixed part is merged into its parent's body. Grasp frames sit on their parts.
        `mass_scale` scales every mass and inertia (a controller model that is off)."""
        model = pin.Model()
        model.gravity = pin.Motion(np.asarray(gravity, dtype=float), np.zeros(3))
        jid = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "object_root")
        tree = spec.tree
        on: dict[str, tuple[int, pin.SE3]] = {}  # part -> (Pinocchio joint, part frame in that joint's frame)
        damping = np.zeros(6)
        for name, part in tree.parts.items():
            inertia = pin.Inertia(part.mass * mass_scale, part.com, part.inertia * mass_scale)
            j = part.joint
            if j is None:  # the root part
                model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
                model.addFrame(pin.Frame("object", jid, 0, pin.SE3.Identity(), pin.FrameType.BODY))
                on[name] = (jid, pin.SE3.Identity())
                continue
            parent, X_parent = on[j.parent]
            X = X_parent * j.origin.se3()
            if not j.moves:
                model.appendBodyToJoint(parent, inertia, X)
                on[name] = (parent, X)
            else:
                child = model.addJoint(parent, joint_model(j), X, j.name)
                model.appendBodyToJoint(child, inertia, pin.SE3.Identity())
                if j.limits is not None:
                    iq = model.joints[child].idx_q
                    model.lowerPositionLimit[iq], model.upperPositionLimit[iq] = j.limits
                on[name] = (child, pin.SE3.Identity())
                damping = np.append(damping, j.damping)
            model.addFrame(pin.Frame(f"part_{name}", on[name][0], 0, on[name][1], pin.FrameType.BODY))
        names = []
        for name, pose in spec.grasps.items():
            fname = f"grasp_{name}"
            joint, X = on[spec.grasp_part(name)]
            placement = pose.se3() if spec.grasp_part(name) == tree.root else X * pose.se3()
            model.addFrame(pin.Frame(fname, joint, 0, placement, pin.FrameType.OP_FRAME))
            names.append(fname)
        obj = cls(model, names)
        obj.joint_damping = damping
        obj.part_placements = on
        obj.part_inertias = {
            name: pin.Inertia(part.mass * mass_scale, part.com, part.inertia * mass_scale)
            for name, part in tree.parts.items()
        }
        obj.grasp_parts = [spec.grasp_part(name) for name in spec.grasps]
        obj.part_frames = {p: model.getFrameId("object" if p == tree.root else f"part_{p}") for p in tree.parts}
        return obj

    @classmethod
    def for_arms(cls, scenario: Scenario, arm_names: list[str], mass_scale: float = 1.0) -> ObjectModel:
        """The scenario's object with the grasp frames of `arm_names`, in that order
        (the order of the columns of G and of the stacked wrenches)."""
        o = scenario.object
        grasps = {scenario.arms[a].grasp: o.grasps[scenario.arms[a].grasp] for a in arm_names}
        return cls.from_spec(dataclasses.replace(o, grasps=grasps), scenario.gravity, mass_scale)

    # ------------------------------------------------------------------
    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        m, d = self.model, self.data
        pin.computeJointJacobians(m, d, q)
        # Zero acceleration: the frame's classical acceleration is then the drift.
        pin.forwardKinematics(m, d, q, v, self._zero_v)
        pin.updateFramePlacements(m, d)
        for i, fid in enumerate(self.grasp_ids):
            J = pin.getFrameJacobian(m, d, fid, LWA)
            self.G[:, 6 * i : 6 * i + 6] = J.T
            self.drift[6 * i : 6 * i + 6] = pin.getFrameClassicalAcceleration(m, d, fid, LWA).vector
        symmetric_from_upper(self.M, pin.crba(m, d, q), self._lower)
        self.N[:] = pin.nonLinearEffects(m, d, q, v)
        if self.nj:
            self.N[6:] += self.joint_damping[6:] * v[6:]

    def grasp_map_at(self, q: np.ndarray) -> np.ndarray:
        """G at configuration q alone (kinematics only; does not touch the cached state)."""
        m, d = self.model, self.data
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacements(m, d)
        return np.hstack([pin.getFrameJacobian(m, d, fid, LWA).T for fid in self.grasp_ids])

    def joint_units(self) -> list[str]:
        """'m' for a prismatic joint, 'rad' for the others."""
        return ["m" if "Prismatic" in self.model.joints[j].shortname() else "rad" for j in range(2, self.model.njoints)]

    def grasp_map(self) -> np.ndarray:
        """G(x), n_x x 6k, with v_cont = G^T xd and generalized force G F (3, 9)."""
        return self.G

    def grasp_drift(self) -> np.ndarray:
        """(d/dt G^T) xd: the contact points' classical acceleration at xdd = 0 (10, 43)."""
        return self.drift

    def mass_matrix(self) -> np.ndarray:
        """M_o(x) of (3)."""
        return self.M

    def nonlinear_effects(self) -> np.ndarray:
        """N_o(x, xd) of (3): Coriolis, centrifugal and gravity terms."""
        return self.N

    def grasp_poses(self) -> list[pin.SE3]:
        """World poses of the grasp frames (after `update`)."""
        return [self.data.oMf[fid] for fid in self.grasp_ids]

    def part_poses(self) -> dict[str, pin.SE3]:
        """World poses of the parts' frames (after `update`)."""
        return {p: self.data.oMf[f] for p, f in self.part_frames.items()}

    def grasp_placements(self) -> list[pin.SE3]:
        """Grasp frames in the root body's frame (rigid part of the object)."""
        return [self.model.frames[fid].placement for fid in self.grasp_ids]


def joint_model(spec: JointSpec) -> pin.JointModel:
    """The Pinocchio joint of a moving object joint (a new joint type goes here, and
    its coordinate in `joint_coordinate`)."""
    if spec.type == "revolute":
        return pin.JointModelRevoluteUnaligned(spec.unit_axis)
    if spec.type == "prismatic":
        return pin.JointModelPrismaticUnaligned(spec.unit_axis)
    if spec.type == "helical":
        return pin.JointModelHelicalUnaligned(spec.unit_axis, spec.pitch)
    raise ValueError(f"joint {spec.name!r}: no Pinocchio joint for type {spec.type!r}")


# ----------------------------------------------------------------------
# Root state <-> world quantities.


def root_configuration(position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """Pinocchio free-flyer configuration [p; quat(x,y,z,w)]."""
    q = pin.Quaternion(np.asarray(rotation, dtype=float))
    q.normalize()
    return np.concatenate([position, [q.x, q.y, q.z, q.w]])


def root_pose(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    quat = pin.Quaternion(q[6], q[3], q[4], q[5])
    quat.normalize()
    return q[:3].copy(), quat.toRotationMatrix()


def root_velocity_from_world(R: np.ndarray, v_world: np.ndarray, w_world: np.ndarray) -> np.ndarray:
    """Free-flyer v (root axes) from the world-axes linear and angular velocity of the root origin."""
    return np.concatenate([R.T @ v_world, R.T @ w_world])


def root_world_velocity(R: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World-axes linear and angular velocity of the root origin from free-flyer v."""
    return R @ v[:3], R @ v[3:6]


def root_acceleration_from_world(
    R: np.ndarray, v: np.ndarray, a_world: np.ndarray, alpha_world: np.ndarray
) -> np.ndarray:
    """Free-flyer vdot (root axes) giving the world-axes linear acceleration
    a_world and angular acceleration alpha_world of the root origin.

    v_lin = R^T pdot, so d/dt v_lin = R^T pdd - w_b x v_lin; w_b = R^T w, so
    d/dt w_b = R^T wdot."""
    w_b = v[3:6]
    v_b = v[:3]
    return np.concatenate([R.T @ a_world - cross3(w_b, v_b), R.T @ alpha_world])


def estimate_root_state(
    tool_poses: list[pin.SE3], tool_twists: list[np.ndarray], grasp_placements: list[pin.SE3]
) -> tuple[np.ndarray, np.ndarray]:
    """Object root (q, v) of a rigid object from the grasping arms' tool frames.

    Each grasp gives X_o = X_tool X_grasp^-1; positions are averaged, rotations
    averaged in the tangent space of the first. Each tool twist (world axes,
    at the tool origin) is moved to the object origin and averaged."""
    k = len(tool_poses)
    X = [tp * gp.inverse() for tp, gp in zip(tool_poses, grasp_placements)]
    p = sum(x.translation for x in X) / k
    R = X[0].rotation
    if k > 1:
        R = R @ pin.exp3(sum(pin.log3(R.T @ x.rotation) for x in X[1:]) / k)
    v_world = np.zeros(3)
    w_world = np.zeros(3)
    for tp, tw in zip(tool_poses, tool_twists):
        w = tw[3:]
        v_world += tw[:3] + cross3(w, p - tp.translation)
        w_world += w
    return root_configuration(p, R), root_velocity_from_world(R, v_world / k, w_world / k)


# ----------------------------------------------------------------------
# The state of a parts-matching object from the contact states alone.

TWO_PI = 2.0 * np.pi


def _angle_about(R: np.ndarray, axis: np.ndarray) -> float:
    """theta of R = exp(theta axis), in (-pi, pi]: atan2 of sin theta = axis . vee(R - R^T)/2
    and cos theta = (tr R - 1)/2, well conditioned at every angle."""
    s = 0.5 * (axis[0] * (R[2, 1] - R[1, 2]) + axis[1] * (R[0, 2] - R[2, 0]) + axis[2] * (R[1, 0] - R[0, 1]))
    return float(np.arctan2(s, 0.5 * (np.trace(R) - 1.0)))


def _nearest_turn(theta: float, reference: float) -> float:
    return theta + TWO_PI * round((reference - theta) / TWO_PI)


def joint_coordinate(joint: pin.JointModel, M: pin.SE3, reference: float | None = None) -> float:
    """A one-coordinate joint's q from its motion M (the child frame in the joint's
    origin frame). A rotation is taken to the turn nearest `reference` (the last
    estimate); a helical joint's turn count comes from its translation."""
    kind, jm = joint.shortname(), joint.extract()
    if kind == "JointModelPrismaticUnaligned":
        return float(jm.axis @ M.translation)
    theta = _angle_about(M.rotation, jm.axis)
    if kind == "JointModelHelicalUnaligned":
        return _nearest_turn(theta, float(jm.axis @ M.translation) / jm.pitch)
    if kind == "JointModelRevoluteUnaligned":
        return theta if reference is None else _nearest_turn(theta, reference)
    raise ValueError(f"no coordinate estimate for a {kind}")


def average_pose(poses: list[pin.SE3]) -> pin.SE3:
    """Positions averaged, rotations averaged in the tangent space of the first."""
    k = len(poses)
    p = sum(X.translation for X in poses) / k
    R = poses[0].rotation
    if k > 1:
        R = R @ pin.exp3(sum(pin.log3(R.T @ X.rotation) for X in poses[1:]) / k)
    return pin.SE3(R, p)


def estimate_parts_state(
    obj: ObjectModel,
    tool_poses: list[pin.SE3],
    tool_twists: list[np.ndarray],
    reference_q: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(x, xd) of a parts-matching object from the grasping arms' tool frames, one per
    grasp of `obj` in order. Each part's pose is the average over its grasps of
    X_tool X_grasp^-1; the root's gives the root coordinates, and each joint's
    coordinate comes from the relative pose of its two parts. xd is the least-squares
    solution of v_cont = G^T xd (9), G at the estimated x."""
    m = obj.model
    seen: dict[int, list[pin.SE3]] = {}
    for X_tool, body, fid in zip(tool_poses, obj.grasp_bodies, obj.grasp_ids):
        seen.setdefault(body, []).append(X_tool * m.frames[fid].placement.inverse())
    missing = [m.names[b] for b in range(1, m.njoints) if b not in seen]
    if missing:
        raise ValueError(f"no grasp on the part(s) moved by {', '.join(missing)}: x cannot be estimated")
    X = {b: average_pose(poses) for b, poses in seen.items()}
    q = np.empty(m.nq)
    q[:7] = root_configuration(X[1].translation, X[1].rotation)
    for b in range(2, m.njoints):
        M = (X[m.parents[b]] * m.jointPlacements[b]).inverse() * X[b]
        ref = None if reference_q is None else float(reference_q[m.joints[b].idx_q])
        q[m.joints[b].idx_q] = joint_coordinate(m.joints[b], M, ref)
    G = obj.grasp_map_at(q)
    v = np.linalg.lstsq(G.T, np.concatenate(tool_twists), rcond=None)[0]
    return q, v


def state_to_world(q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x and xd as a stamped JointState carries them (every entry world-axes, n = 6 + joints):
    [p, log R, joint coordinates] and [pd, omega, joint rates]."""
    p, R = root_pose(q)
    lin, ang = root_world_velocity(R, v)
    return np.concatenate([p, pin.log3(R), q[7:]]), np.concatenate([lin, ang, v[6:]])


def state_from_world(position: np.ndarray, velocity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The inverse of `state_to_world`."""
    R = pin.exp3(np.asarray(position[3:6], dtype=float))
    q = np.concatenate([root_configuration(np.asarray(position[:3], dtype=float), R), position[6:]])
    v = np.concatenate([root_velocity_from_world(R, velocity[:3], velocity[3:6]), velocity[6:]])
    return q, v
