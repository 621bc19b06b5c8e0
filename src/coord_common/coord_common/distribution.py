"""Load distribution and internal forces (memo (4), (30), (36)-(39), Appendix).

G is the grasp map (n_x x 6k), F stacks the k contact wrenches. Moments are
taken about each grasp frame's origin, axes world-aligned, in N and N*m: the
weighted norm F^T P F depends on that choice (READING-NOTES section 6).
"""

from __future__ import annotations

import numpy as np

from coord_common.linalg import solve
from coord_common.se3 import norm, scaled_identity


def weighted_pinv(G: np.ndarray, P: np.ndarray) -> np.ndarray:
    """G_P^+ = P^-1 G^T (G P^-1 G^T)^-1 (4, 30, A2).

    `P` is SPD: a full matrix, or a 1-D array holding a diagonal. Then
    G G_P^+ = I and G_P^+ f minimizes F^T P F over G F = f (Appendix, claim 2).
    """
    if P.ndim == 1:
        PinvGt = G.T / P[:, None]
    else:
        PinvGt = solve(P, G.T)
    A = G @ PinvGt
    return solve(A, PinvGt.T).T  # A symmetric: (A^-1 (P^-1 G^T)^T)^T


def null_space_projector(G: np.ndarray) -> np.ndarray:
    """Orthogonal projector onto null(G) (the internal forces):
    I - G^T (G G^T)^-1 G, G of full row rank (memo assumption (3))."""
    return scaled_identity(G.shape[1]) - G.T @ solve(G @ G.T, G)


def internal_force(G: np.ndarray, F_request: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split a requested contact-wrench vector into its internal part F_I in
    null(G) (Euclidean projection) and the rest, which would move the object
    and is therefore not a squeeze (36)-(39). Returns (F_I, not_internal)."""
    F_I = null_space_projector(G) @ F_request
    return F_I, F_request - F_I


def squeeze_request(grasp_positions: list[np.ndarray], pairs: list[tuple[int, int, float]]) -> np.ndarray:
    """Contact wrenches for squeezes between pairs of grasps (36)-(39).

    For pair (i, j, f) grasp i pushes towards grasp j with force f and grasp j
    towards grasp i with f (f < 0 pulls apart). The two forces are equal,
    opposite and along the line through both origins, so for a rigid object
    the request is internal: it lies in null(G)."""
    k = len(grasp_positions)
    F = np.zeros(6 * k)
    for i, j, f in pairs:
        d = grasp_positions[j] - grasp_positions[i]
        n = norm(d)
        if n < 1e-9:
            raise ValueError(f"grasps {i} and {j} coincide: a squeeze between them has no direction")
        u = d / n
        F[6 * i : 6 * i + 3] += f * u
        F[6 * j : 6 * j + 3] -= f * u
    return F


def block_diag(blocks: list[np.ndarray]) -> np.ndarray:
    """Block-diagonal matrix of square or rectangular blocks."""
    rows = sum(b.shape[0] for b in blocks)
    cols = sum(b.shape[1] for b in blocks)
    out = np.zeros((rows, cols))
    r = c = 0
    for b in blocks:
        out[r : r + b.shape[0], c : c + b.shape[1]] = b
        r += b.shape[0]
        c += b.shape[1]
    return out


def capacity_alpha(J: np.ndarray, tau_m: np.ndarray, tau_max: np.ndarray) -> np.ndarray:
    """alpha of (32), corrected (READING-NOTES 6), for the 6 wrench directions
    of one grasp: the largest beta with |beta (J^T xhat)_j| <= tau_max,j - |tau_m,j|
    for every joint j, xhat the unit force or moment along world x, y, z.
    `tau_m` is the torque that moves the arm itself; zero where it already
    exceeds the limit."""
    left = np.maximum(np.asarray(tau_max) - np.abs(tau_m), 0.0)
    alpha = np.empty(6)
    for d in range(6):
        col = np.abs(J[d, :])  # (J^T xhat)_j = J[d, j]
        with np.errstate(divide="ignore"):
            ratios = np.where(col > 1e-12, left / np.where(col > 1e-12, col, 1.0), np.inf)
        alpha[d] = ratios.min()
    return alpha


def capacity_weights(alphas: list[np.ndarray], form: str = "inverse", q: float | None = None) -> np.ndarray:
    """Diagonal of P from each grasp's capacities (33): 1/alpha, or the
    complement q - alpha of remark (2) with q above every alpha."""
    a = np.concatenate(alphas)
    if np.any(a <= 0.0):
        raise ValueError("an arm has no torque left in some direction: alpha <= 0")
    if form == "inverse":
        return 1.0 / a
    if form == "complement":
        q = float(q if q is not None else 1.1 * a.max())
        if q <= a.max():
            raise ValueError(f"q = {q} must exceed every alpha (max {a.max():.3g})")
        return q - a
    raise ValueError(f"unknown weight form {form!r}: use 'inverse' or 'complement'")


def joint_space_distribution(G: np.ndarray, Jsharp_m: np.ndarray, P_joint: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Distribute f in joint-torque space (34)-(35), and return the contact wrenches.

    Joint torques tau_o reach the object as f = G J_m^-T tau_o, so with
    A := G J_m^-T the distributor of (34) is J_moP^+ = P^-1 A^T (A P^-1 A^T)^-1 =
    weighted_pinv(A, P); tau_o = J_moP^+ f (35) minimizes tau_o^T P tau_o. The
    arm modules take wrenches, so F_s = J_m^-T tau_o is returned (J_m^-T the
    transposed generalized inverse of the stacked arm Jacobians)."""
    A = G @ Jsharp_m.T
    tau_o = weighted_pinv(A, P_joint) @ f
    return Jsharp_m.T @ tau_o


def squeeze_free_distribution(G: np.ndarray, f: np.ndarray) -> np.ndarray:
    """F = G^+ f with the Moore-Penrose G^+ = G^T (G G^T)^-1 (beyond the memo).

    Walker, Freeman & Marcus (1991) show this split induces no internal loading;
    in the Euclidean metric the report measures internal force with, it is the
    only split whose projection onto null(G) is zero, so it cannot follow a P:
    the freedom to shift load between arms is exactly null(G), docs/distribution.md."""
    return G.T @ solve(G @ G.T, f)


def friction_cone_rows(normal: np.ndarray, mu: float, facets: int = 8) -> np.ndarray:
    """Rows A with A f >= 0 iff the force f lies in a pyramid inscribed in the
    cone |f_t| <= mu f_n about `normal`: every facet is inside the true cone,
    so the constraint is exact-safe (never admits a slipping force)."""
    n = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    t1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    mu_in = mu * np.cos(np.pi / facets)  # inscribed: the facets touch the cone from inside
    rows = [mu_in * n - (np.cos(a) * t1 + np.sin(a) * t2) for a in 2 * np.pi * np.arange(facets) / facets]
    return np.array(rows)


class InfeasibleDistribution(ValueError):
    """No contact wrenches realize f within the joint torque limits."""


def torque_limited_distribution(
    G: np.ndarray,
    P: np.ndarray,
    f: np.ndarray,
    jacobians: list[np.ndarray],
    tau_m: list[np.ndarray],
    tau_max: list[np.ndarray],
    F_Ic: np.ndarray | None = None,
    normals: list[np.ndarray] | None = None,
    mu: float | None = None,
    min_normal: float = 0.0,
) -> np.ndarray:
    """The memo's cost with the limits enforced exactly (beyond the memo):

        min F^T P F  s.t.  G F = f,  |J_i^T (F_i + F_Ic,i) + tau_im| <= tau_max,i  for every arm i,

    and, with `mu`, each grasp's force f_i + f_Ic,i inside its friction cone about
    `normals[i]` (pointing into the object), with a normal force of at least
    `min_normal`. Solved with quadprog. Returns F (without F_Ic); raises
    InfeasibleDistribution."""
    import quadprog

    k = len(jacobians)
    n = 6 * k
    F_Ic = np.zeros(n) if F_Ic is None else F_Ic
    H = 2.0 * (np.diag(P) if P.ndim == 1 else 0.5 * (P + P.T))
    rows, bounds = [G], [f]
    for i, (J, tm, tmax) in enumerate(zip(jacobians, tau_m, tau_max)):
        Ai = np.zeros((J.shape[1], n))
        Ai[:, 6 * i : 6 * i + 6] = J.T
        base = tm + J.T @ F_Ic[6 * i : 6 * i + 6]
        rows += [-Ai, Ai]  # -J^T F >= base - tau_max  and  J^T F >= -tau_max - base
        bounds += [base - tmax, -tmax - base]
    if mu is not None:
        for i, nrm in enumerate(normals):
            base = F_Ic[6 * i : 6 * i + 3]
            for A3, shift in (
                (friction_cone_rows(nrm, mu), 0.0),
                (np.asarray(nrm)[None, :] / np.linalg.norm(nrm), min_normal),
            ):
                Ai = np.zeros((A3.shape[0], n))
                Ai[:, 6 * i : 6 * i + 3] = A3
                rows.append(Ai)  # A (F_i + F_Ic,i) >= shift
                bounds.append(shift - A3 @ base)
    C = np.vstack(rows).T
    b = np.concatenate(bounds)
    try:
        return quadprog.solve_qp(H, np.zeros(n), C, b, G.shape[0])[0]
    except ValueError as exc:  # quadprog: "constraints are inconsistent, no solution"
        raise InfeasibleDistribution(str(exc)) from None
