"""One arm as a Pinocchio model, placed in the world, with its tool (grasp) frame.

The memo's (6): M_i(theta) thetadd + N_i(theta, thetad) = tau_i + J_i^T F_i,
with J_i the tool frame's Jacobian at the tool origin, world-aligned axes.
N_i includes the viscous joint damping the hardware (or simulator) has.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from coord_common.config import ArmSpec

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def load_placed_model(urdf: str, base: pin.SE3, gravity: np.ndarray | None = None) -> pin.Model:
    """Pinocchio model of a fixed-base URDF, its base moved to `base` in the world."""
    model = pin.buildModelFromUrdf(urdf)
    for j in range(1, model.njoints):
        if model.parents[j] == 0:
            model.jointPlacements[j] = base * model.jointPlacements[j]
    for f in model.frames:
        if f.parentJoint == 0 and f.name != "universe":
            f.placement = base * f.placement
    if gravity is not None:
        model.gravity = pin.Motion(np.asarray(gravity, dtype=float), np.zeros(3))
    return model


def lower_triangle(n: int) -> tuple[np.ndarray, np.ndarray]:
    """symmetric_from_upper's `lower` for n x n matrices: the flat indices of the strict
    lower triangle, and of their mirror images in the upper one."""
    r, c = np.tril_indices(n, -1)
    return r * n + c, c * n + r


def symmetric_from_upper(dst: np.ndarray, upper: np.ndarray, lower: tuple[np.ndarray, np.ndarray]) -> None:
    """dst (C-contiguous) = the symmetric matrix whose upper triangle (with the diagonal)
    is `upper`'s (crba fills only that); `lower` = lower_triangle(n). The same numbers as
    triu(M) + triu(M, 1).T, without its ~20 us of temporaries; the mirror copy through
    flat indices costs 0.9 us against 2.4 us for a 2-D fancy index (timeit here)."""
    if not dst.flags.c_contiguous:  # reshape would copy, and the mirror would be lost
        raise ValueError("symmetric_from_upper: dst must be C-contiguous")
    dst[:] = upper
    flat = dst.reshape(-1)
    flat[lower[0]] = flat[lower[1]]


def order_joint_state(expected: list[str], names, position, velocity) -> tuple[np.ndarray, np.ndarray]:
    """(q, v) in the `expected` joint order from a JointState's fields; ValueError
    on wrong lengths, unknown or missing joints, or non-finite values."""
    n = len(expected)
    if len(position) != len(names) or len(velocity) != len(names):
        raise ValueError(f"joint_states: {len(names)} names, {len(position)} positions, {len(velocity)} velocities")
    if list(names) == list(expected):
        q, v = np.asarray(position, dtype=float), np.asarray(velocity, dtype=float)
    else:
        index = {name: i for i, name in enumerate(expected)}
        try:
            idx = [index[name] for name in names]
        except KeyError as exc:
            raise ValueError(f"joint_states: unknown joint {exc.args[0]!r}") from None
        if sorted(idx) != list(range(n)):
            raise ValueError(f"joint_states: expected joints {list(expected)}, got {list(names)}")
        q, v = np.empty(n), np.empty(n)
        q[idx], v[idx] = position, velocity
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
        raise ValueError("joint_states: non-finite position or velocity")
    return q, v


class ArmModel:
    """Kinematics and dynamics of one arm at its current state. Call
    `update(q, v)` once per cycle, then read the cached quantities."""

    def __init__(self, spec: ArmSpec, gravity: np.ndarray):
        robot = spec.robot
        self.name = spec.name
        self.model = load_placed_model(robot.urdf, spec.base.se3(), gravity)
        if not self.model.existFrame(robot.tool_link):
            raise ValueError(f"arms.{spec.name}: URDF {robot.urdf} has no link {robot.tool_link!r}")
        link = self.model.frames[self.model.getFrameId(robot.tool_link)]
        tool = pin.Frame(
            "tool",
            link.parentJoint,
            self.model.getFrameId(robot.tool_link),
            link.placement * robot.tool_offset.se3(),
            pin.FrameType.OP_FRAME,
        )
        self.tool_id = self.model.addFrame(tool)
        self.data = self.model.createData()
        self.n = self.model.nv
        if len(robot.torque_limits) != self.n:
            raise ValueError(
                f"robots.{robot.name}.torque_limits: {len(robot.torque_limits)} values for {self.n} joints"
            )
        self.torque_limits = np.asarray(robot.torque_limits, dtype=float)
        self.damping = robot.joint_damping
        self.joint_names = [self.model.names[j] for j in range(1, self.model.njoints)]
        self.lower = self.model.lowerPositionLimit.copy()
        self.upper = self.model.upperPositionLimit.copy()
        self._zero = np.zeros(self.n)
        self.q = np.zeros(self.n)
        self.v = np.zeros(self.n)
        self.J = np.zeros((6, self.n))
        self.Jdot_qdot = np.zeros(6)
        self.M = np.zeros((self.n, self.n))
        self._lower = lower_triangle(self.n)
        self.N = np.zeros(self.n)

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        m, d = self.model, self.data
        self.q[:] = q
        self.v[:] = v
        pin.computeJointJacobians(m, d, q)
        pin.forwardKinematics(m, d, q, v, self._zero)
        pin.updateFramePlacement(m, d, self.tool_id)
        self.J[:] = pin.getFrameJacobian(m, d, self.tool_id, LWA)
        # Classical, not spatial, acceleration at qdd = 0 is Jd qd (READING-NOTES 3).
        self.Jdot_qdot[:] = pin.getFrameClassicalAcceleration(m, d, self.tool_id, LWA).vector
        symmetric_from_upper(self.M, pin.crba(m, d, q), self._lower)
        self.N[:] = pin.nonLinearEffects(m, d, q, v) + self.damping * v

    @property
    def tool_pose(self) -> pin.SE3:
        return self.data.oMf[self.tool_id]

    @property
    def tool_twist(self) -> np.ndarray:
        """[v; w] of the tool origin, world axes."""
        return self.J @ self.v

    def manipulability(self) -> float:
        """Yoshikawa's measure sqrt(det(J J^T)) at the tool frame."""
        return float(np.sqrt(max(np.linalg.det(self.J @ self.J.T), 0.0)))

    def gravity_torque(self, q: np.ndarray) -> np.ndarray:
        return np.asarray(pin.computeGeneralizedGravity(self.model, self.data, q))

    def forward_tool_pose(self, q: np.ndarray) -> pin.SE3:
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.tool_id].copy()

    def solve_ik(self, target: pin.SE3, seed: np.ndarray, tol: float = 1e-10, max_iter: int = 500) -> np.ndarray:
        """Joint angles placing the tool frame at `target`, damped least squares
        from `seed`, the null space (7 joints) pulled towards the seed."""
        m, d = self.model, self.data
        q = np.array(seed, dtype=float)
        for it in range(max_iter):
            pin.computeJointJacobians(m, d, q)
            pin.updateFramePlacement(m, d, self.tool_id)
            X = d.oMf[self.tool_id]
            err = np.concatenate([target.translation - X.translation, pin.log3(target.rotation @ X.rotation.T)])
            if np.linalg.norm(err) < tol:
                break
            J = pin.getFrameJacobian(m, d, self.tool_id, LWA)
            Jp = J.T @ np.linalg.inv(J @ J.T + 1e-8 * np.eye(6))
            # Pull the null space towards the seed first, then finish with plain Newton
            # steps (the damped projector is not exact and would stall convergence).
            pull = 0.1 if it < max_iter // 2 else 0.0
            dq = Jp @ err + pull * (np.eye(self.n) - Jp @ J) @ (seed - q)
            q = q + dq
        else:
            raise ValueError(
                f"arms.{self.name}: no inverse kinematics solution near the seed (residual {np.linalg.norm(err):.2e})"
            )
        if np.any(q < self.lower - 1e-9) or np.any(q > self.upper + 1e-9):
            raise ValueError(
                f"arms.{self.name}: inverse kinematics solution violates joint limits: {np.round(q, 3).tolist()}"
            )
        return q
