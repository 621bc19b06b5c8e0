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
nothing here assumes nv = 6.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin

from coord_common.config import ObjectSpec, Scenario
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
        self._zero_v = np.zeros(self.nv)
        self.G = np.zeros((self.nv, 6 * self.k))
        self.drift = np.zeros(6 * self.k)
        self.M = np.zeros((self.nv, self.nv))
        self.N = np.zeros(self.nv)

    @classmethod
    def from_spec(cls, spec: ObjectSpec, gravity: np.ndarray, mass_scale: float = 1.0) -> ObjectModel:
        """A single rigid body from a scenario's object section. `mass_scale`
        scales mass and inertia together (a controller model that is off)."""
        model = pin.Model()
        model.gravity = pin.Motion(np.asarray(gravity, dtype=float), np.zeros(3))
        jid = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "object_root")
        inertia = pin.Inertia(spec.mass * mass_scale, spec.com, spec.inertia * mass_scale)
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        model.addFrame(pin.Frame("object", jid, 0, pin.SE3.Identity(), pin.FrameType.BODY))
        names = []
        for name, pose in spec.grasps.items():
            fname = f"grasp_{name}"
            model.addFrame(pin.Frame(fname, jid, 0, pose.se3(), pin.FrameType.OP_FRAME))
            names.append(fname)
        return cls(model, names)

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
        M = pin.crba(m, d, q)
        self.M[:] = np.triu(M) + np.triu(M, 1).T
        self.N[:] = pin.nonLinearEffects(m, d, q, v)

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

    def grasp_placements(self) -> list[pin.SE3]:
        """Grasp frames in the root body's frame (rigid part of the object)."""
        return [self.model.frames[fid].placement for fid in self.grasp_ids]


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
