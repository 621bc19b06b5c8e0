"""The arm module's law (44) and the independent mode (45)-(46).

    tau_i = N_i + M_i J_i^-1 (psi_i - Jd_i thetad_i) + J_i^T F_s,i        (44)

with Jd_i thetad_i the classical drift of the tool frame (READING-NOTES 3).
For 6 joints J_i^-1 is the (damped) inverse. For 7 joints (READING-NOTES 4)

    thetadd_i = J^# (psi_i - Jd thetad) + (I - J^# J) thetadd_0,
    J^# = M^-1 J^T (J M^-1 J^T)^-1   (dynamically consistent),
    thetadd_0 = -k_p (theta - theta_rest) - k_v thetad   (posture and damping),

so tau_i = M_i thetadd_i + N_i + J_i^T F_s,i. A damping lambda^2 added to the
6x6 matrix keeps the inverse bounded near singularities.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coord_common.arm_model import ArmModel
from coord_common.linalg import inv, solve
from coord_common.se3 import scaled_identity
from coord_common.trajectory import PoseSample, pose_error


@dataclass
class PostureGains:
    """Null-space posture task of a redundant arm (ignored for 6 joints), and the
    damping lambda of the inverse. Values: `controller.posture_*` of the scenario."""

    rest: np.ndarray
    kp: float
    kv: float
    damping: float


def posture_gains(scenario, rest: np.ndarray) -> PostureGains:
    """The scenario's posture gains about `rest` (the arm's initial posture)."""
    c = scenario.controller
    return PostureGains(np.array(rest, dtype=float), c.posture_kp, c.posture_kv, c.damping)


def generalized_inverse(arm: ArmModel, damping: float) -> np.ndarray:
    """J^#: J^-1 for 6 joints, M^-1 J^T (J M^-1 J^T + lambda^2 I)^-1 for more."""
    J = arm.J
    lam2 = damping * damping
    if arm.n == 6:
        return J.T @ inv(J @ J.T + scaled_identity(6, lam2)) if lam2 else inv(J)
    MinvJt = solve(arm.M, J.T)
    return MinvJt @ inv(J @ MinvJt + scaled_identity(6, lam2))


def joint_acceleration(arm: ArmModel, psi: np.ndarray, posture: PostureGains) -> np.ndarray:
    """thetadd_i giving the tool frame the classical acceleration psi (11)."""
    Jsharp = generalized_inverse(arm, posture.damping)
    qdd = Jsharp @ (psi - arm.Jdot_qdot)
    if arm.n > 6:
        qdd0 = -posture.kp * (arm.q - posture.rest) - posture.kv * arm.v
        qdd += qdd0 - Jsharp @ (arm.J @ qdd0)
    return qdd


def own_torque(arm: ArmModel, psi: np.ndarray, posture: PostureGains) -> np.ndarray:
    """tau_im = M_i thetadd_i + N_i: the part of (44) that moves the arm itself
    (what (32) subtracts from the limits, and what the torque-limited QP predicts)."""
    return arm.M @ joint_acceleration(arm, psi, posture) + arm.N


def arm_torques(
    arm: ArmModel, psi: np.ndarray, f_s: np.ndarray, posture: PostureGains
) -> tuple[np.ndarray, np.ndarray]:
    """(tau_i, tau_im) of (44): the whole torque, and tau_im (`own_torque`)."""
    tau_m = own_torque(arm, psi, posture)
    return tau_m + arm.J.T @ f_s, tau_m


def arm_torque(arm: ArmModel, psi: np.ndarray, f_s: np.ndarray, posture: PostureGains) -> np.ndarray:
    """tau_i of (44), for an `arm` already updated to the current state."""
    return arm_torques(arm, psi, f_s, posture)[0]


def resolved_acceleration(arm: ArmModel, target: PoseSample, kp: np.ndarray, kv: np.ndarray) -> np.ndarray:
    """psi_i of (45) for the independent mode: ydd_d - k_v e_yd - k_p e_y on the
    tool frame (signs as corrected in READING-NOTES 2). Feed it to `arm_torque`
    with F_s,i = 0 to get (46)."""
    X = arm.tool_pose
    tw = arm.tool_twist
    e, ed = pose_error(X.translation, X.rotation, tw[:3], tw[3:], target)
    ydd = np.concatenate([target.acceleration, target.angular_acceleration])
    return ydd - kv * ed - kp * e


def hold_torque(arm: ArmModel, q_hold: np.ndarray, kp: float, kv: float) -> np.ndarray:
    """Joint-space PD with gravity and Coriolis compensation: the safe fallback
    when no fresh coordinator command is available."""
    return arm.M @ (-kp * (arm.q - q_hold) - kv * arm.v) + arm.N
