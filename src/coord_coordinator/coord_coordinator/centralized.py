"""The centralized law (17) with M_h, N_h of (15)-(16), sign of (16) corrected.

    M_h = M_m J_m^-1 G^T + J_m^T G_P^+ M_o                              (15)
    N_h = M_m J_m^-1 [(d/dt G^T) xd - Jd_m thetad] + J_m^T G_P^+ N_o + N_m  (16)
    tau = M_h a + N_h + J_m^T F_Ic,   a = xdd_d - K_v ed - K_p e          (17)

Kept as the reference the decentralized split (40)-(44) is tested against, so it
shares none of the arm law's code: J_m^-1 and the null-space posture term of
redundant arms are computed here on their own, from the stated definitions
(the dynamically consistent inverse M^-1 J^T (J M^-1 J^T + lambda^2 I)^-1, and
the posture acceleration -k_p (theta - theta_rest) - k_v thetad in its null space).
"""

from __future__ import annotations

import numpy as np

from coord_common.arm_law import PostureGains
from coord_common.arm_model import ArmModel
from coord_common.distribution import block_diag, weighted_pinv
from coord_common.object_model import ObjectModel


def reference_inverse(M: np.ndarray, J: np.ndarray, damping: float) -> np.ndarray:
    """M^-1 J^T (J M^-1 J^T + lambda^2 I)^-1 through a Cholesky factor of M (for 6
    joints with lambda = 0 this is J^-1 itself; with M = I it is the damped J^+)."""
    L = np.linalg.cholesky(M)
    B = np.linalg.solve(L, J.T)  # L^-1 J^T
    W = B.T @ B + damping**2 * np.eye(J.shape[0])  # J M^-1 J^T + lambda^2 I
    return np.linalg.solve(L.T, B) @ np.linalg.inv(W)


def hybrid_dynamics(
    arms: list[ArmModel], obj: ObjectModel, P: np.ndarray, postures: list[PostureGains]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M_h (15), N_h (16) and J_m for arms and object already updated."""
    G = obj.grasp_map()
    GP = weighted_pinv(G, P)
    M_m = block_diag([a.M for a in arms])
    J_m = block_diag([a.J for a in arms])
    # The arm law takes the damped inverse for every arm; 6 joints: the identity weight
    # (a square J makes M irrelevant when lambda = 0, and lambda only guards singularities).
    Jinv_m = block_diag(
        [reference_inverse(a.M if a.n > 6 else np.eye(a.n), a.J, p.damping) for a, p in zip(arms, postures)]
    )
    N_m = np.concatenate([a.N for a in arms])
    Jd_m = np.concatenate([a.Jdot_qdot for a in arms])
    M_h = M_m @ Jinv_m @ G.T + J_m.T @ GP @ obj.mass_matrix()
    N_h = M_m @ Jinv_m @ (obj.grasp_drift() - Jd_m) + J_m.T @ GP @ obj.nonlinear_effects() + N_m
    # Null-space posture of redundant arms: M_m (I - J^# J) thetadd_0.
    qdd0 = []
    for a, p in zip(arms, postures):
        qdd0.append(-p.kp * (a.q - p.rest) - p.kv * a.v if a.n > 6 else np.zeros(a.n))
    qdd0 = np.concatenate(qdd0)
    N_h = N_h + M_m @ (qdd0 - Jinv_m @ (J_m @ qdd0))
    return M_h, N_h, J_m


def centralized_torque(
    arms: list[ArmModel], obj: ObjectModel, a: np.ndarray, P: np.ndarray, F_Ic: np.ndarray, postures: list[PostureGains]
) -> np.ndarray:
    """Stacked joint torques of (17)."""
    M_h, N_h, J_m = hybrid_dynamics(arms, obj, P, postures)
    return M_h @ a + N_h + J_m.T @ F_Ic
