"""The coordinator's half of the decentralized law (40)-(43), corrected.

    a    = xdd_d - K_v ed - K_p e                         (17, 40, 41)
    psi  = G^T a + (d/dt G^T) xd                           (43)
    F_s  = G_P^+ (M_o a + N_o) + F_Ic,  F_Ic in null(G)     (41, 39)

e = x - x_d is taken in world axes at the object's root origin, position
error p - p_d and orientation error log(R R_d^T) (READING-NOTES 5); the
commanded world acceleration is then converted to Pinocchio's root-axes
generalized acceleration, so that M_o a + N_o is exact. For a parts-matching
object x goes on with the joint coordinates between parts (memo 2.1, (2)):
their errors are plain differences q - q_d with gains of their own, and
G, M_o, N_o and the drift span all of them (docs/parts.md).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from coord_common.distribution import (
    block_diag,
    internal_force,
    squeeze_request,
    weighted_pinv,
)
from coord_common.object_model import (
    ObjectModel,
    root_acceleration_from_world,
    root_pose,
    root_world_velocity,
    state_from_world,
)
from coord_common.se3 import rotation_log
from coord_common.trajectory import JointTrajectory, SE3Trajectory, joint_trajectory_of, pose_error

# (G, P, f, psi, F_Ic) -> F with G F = f: a split of f other than G_P^+ f.
Distributor = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def check_weights(P: np.ndarray, n: int) -> None:
    """P of (30): a 6k diagonal (1-D) or a 6k x 6k SPD matrix; ValueError otherwise."""
    if P.shape not in ((n,), (n, n)):
        raise ValueError(f"P must be {n} (diagonal) or {n}x{n}, got {P.shape}")
    if not np.all(np.isfinite(P)) or (P.ndim == 1 and np.any(P <= 0.0)):
        raise ValueError("P must be finite and positive definite")


@dataclass
class CoordinatorOutput:
    psi: np.ndarray  # 6k desired contact accelerations (classical, world axes)
    f_s: np.ndarray  # 6k contact wrenches on the object (world axes, at grasp origins)
    error: np.ndarray  # e (6 + joints): position, orientation, joint coordinates
    error_rate: np.ndarray  # ed (6 + joints)
    accel: np.ndarray  # a, root-axes generalized acceleration (nv)
    f_internal: np.ndarray  # F_Ic actually commanded (in null(G))
    f_not_internal: np.ndarray  # the part of the squeeze request dropped


class CoordinatorLaw:
    """Computes psi and F_s for the grasping arms from the object's state."""

    def __init__(
        self,
        model: ObjectModel,
        trajectory: SE3Trajectory,
        kp: np.ndarray,
        kv: np.ndarray,
        P: np.ndarray,
        squeeze_pairs: list[tuple[int, int, float]] | None = None,
        joint_trajectory: JointTrajectory | None = None,
        joint_kp: np.ndarray | None = None,
        joint_kv: np.ndarray | None = None,
    ):
        nj = model.nj
        if nj and (joint_trajectory is None or joint_trajectory.n != nj):
            raise ValueError(f"the object has {nj} joint coordinates: give a joint trajectory of as many")
        self.model = model
        self.trajectory = trajectory
        self.joint_trajectory = joint_trajectory if nj else None
        self.kp = np.asarray(kp, dtype=float)
        self.kv = np.asarray(kv, dtype=float)
        self.joint_kp = np.broadcast_to(np.asarray(400.0 if joint_kp is None else joint_kp, dtype=float), (nj,))
        self.joint_kv = np.broadcast_to(np.asarray(40.0 if joint_kv is None else joint_kv, dtype=float), (nj,))
        check_weights(P, 6 * model.k)
        self.P = P  # the configured weights of (30); a caller may pass others per step
        self.squeeze_pairs = list(squeeze_pairs or [])

    def desired_acceleration(self, t: float, q: np.ndarray, v: np.ndarray):
        """a (root axes, then the joints) and the error e, ed (world axes, then the joints) at time t."""
        p, R = root_pose(q)
        vel, omega = root_world_velocity(R, v)
        d = self.trajectory.sample(t)
        e, ed = pose_error(p, R, vel, omega, d)
        acc_w = np.concatenate([d.acceleration, d.angular_acceleration]) - self.kv * ed - self.kp * e
        a = root_acceleration_from_world(R, v, acc_w[:3], acc_w[3:])
        if self.joint_trajectory is None:
            return a, e, ed
        dj = self.joint_trajectory.sample(t)
        ej, edj = q[7:] - dj.position, v[6:] - dj.velocity
        aj = dj.acceleration - self.joint_kv * edj - self.joint_kp * ej
        return np.concatenate([a, aj]), np.concatenate([e, ej]), np.concatenate([ed, edj])

    def desired_state(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(q_d, v_d): the path's configuration and velocity at time t."""
        d = self.trajectory.sample(t)
        position = np.concatenate([d.position, rotation_log(d.rotation)])
        velocity = np.concatenate([d.velocity, d.angular_velocity])
        if self.joint_trajectory is not None:
            dj = self.joint_trajectory.sample(t)
            position, velocity = np.concatenate([position, dj.position]), np.concatenate([velocity, dj.velocity])
        return state_from_world(position, velocity)

    def path_load(self, t: float) -> tuple[np.ndarray, bool]:
        """(f, moving): f = M_o a_d + N_o on the path at time t, what the arms must apply
        as it is followed, and whether the path moves there (v_d or a_d nonzero)."""
        q, v = self.desired_state(t)
        a, _, _ = self.desired_acceleration(t, q, v)
        self.model.update(q, v)
        moving = bool(np.any(np.abs(v) > 1e-9) or np.any(np.abs(a) > 1e-9))
        return self.model.mass_matrix() @ a + self.model.nonlinear_effects(), moving

    def path_loads(self, period_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t_k, f(t_k), moving(t_k)): path_load every period_s from 0 to the end (included)."""
        end = self.trajectory.end_time
        times = np.append(np.arange(0.0, end, period_s), end)
        loads, moving = zip(*(self.path_load(t) for t in times))
        return times, np.array(loads), np.array(moving)

    def internal_force_command(self, pair_scales: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """F_Ic from the configured squeezes, projected onto null(G) (36)-(39);
        `pair_scales` (per grasp) scales each squeeze by the smaller of its two."""
        G = self.model.grasp_map()
        if not self.squeeze_pairs:
            z = np.zeros(G.shape[1])
            return z, z.copy()
        pairs = self.squeeze_pairs
        if pair_scales is not None:
            pairs = [(i, j, f * min(pair_scales[i], pair_scales[j])) for i, j, f in pairs]
        positions = [X.translation for X in self.model.grasp_poses()]
        return internal_force(G, squeeze_request(positions, pairs))

    def compute(
        self,
        t: float,
        q: np.ndarray,
        v: np.ndarray,
        P: np.ndarray | None = None,
        distribute: Distributor | None = None,
        load_scale: float = 1.0,
        pair_scales: np.ndarray | None = None,
    ) -> CoordinatorOutput:
        """psi and F_s at time t. `P` replaces the configured weights for this step
        (capacity weights, or a share ramp); `distribute` replaces G_P^+ f (41) by
        another split of f; `load_scale` < 1 takes only that part of the object's
        load (a group taking it up from a support); `pair_scales` ramps the
        squeezes of arms joining or leaving."""
        m = self.model
        m.update(q, v)
        a, e, ed = self.desired_acceleration(t, q, v)
        G = m.grasp_map()
        psi = G.T @ a + m.grasp_drift()
        F_Ic, dropped = self.internal_force_command(pair_scales)
        f = m.mass_matrix() @ a + m.nonlinear_effects()
        if load_scale != 1.0:
            f, F_Ic = load_scale * f, load_scale * F_Ic
        P = self.P if P is None else P
        if distribute is None:
            f_s = weighted_pinv(G, P) @ f + F_Ic  # (41)
        else:
            f_s = distribute(G, P, f, psi, F_Ic) + F_Ic
        return CoordinatorOutput(psi, f_s, e, ed, a, F_Ic, dropped)


def peak_inertial_force(trajectory: SE3Trajectory, mass: float, dt: float) -> float:
    """max_t m |xdd_d(t)| along the path: the feed-forward squeeze margin of
    memo section 3.3, solution (3), so contacts stay in compression (of the root's
    path and the total mass, for a parts-matching object)."""
    n = int(np.ceil(trajectory.end_time / dt)) + 1
    return mass * max(np.linalg.norm(trajectory.sample(i * dt).acceleration) for i in range(n))


def weight_matrix(weights: dict[str, np.ndarray], arm_names: list[str]) -> np.ndarray:
    """P for the grasping arms, in their order: block-diagonal of each arm's
    6x6 weight (diagonal blocks give the memo's (31))."""
    return block_diag([weights[a] for a in arm_names])


def coordinator_from_scenario(scenario, arm_names: list[str] | None = None) -> CoordinatorLaw:
    """The coordinator law of a scenario, over `arm_names` (default: all arms)."""
    names = arm_names or scenario.arm_names
    ctrl = scenario.controller
    model = ObjectModel.for_arms(scenario, names, ctrl.object_mass_scale)
    index = {a: i for i, a in enumerate(names)}
    trajectory = SE3Trajectory.from_waypoints(scenario.waypoints)
    margin = 0.0
    if ctrl.squeeze_margin > 0.0:
        mass = scenario.object.total_mass * ctrl.object_mass_scale
        margin = ctrl.squeeze_margin * peak_inertial_force(trajectory, mass, scenario.dt)
    pairs = [
        (index[s.between[0]], index[s.between[1]], s.force + np.sign(s.force) * margin)
        for s in ctrl.squeeze
        if s.between[0] in index and s.between[1] in index
    ]
    return CoordinatorLaw(
        model,
        trajectory,
        ctrl.kp,
        ctrl.kv,
        weight_matrix(ctrl.weights, names),
        pairs,
        joint_trajectory_of(scenario.waypoints),
        ctrl.joint_kp,
        ctrl.joint_kv,
    )
