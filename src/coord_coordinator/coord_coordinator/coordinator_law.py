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

A squeeze may be felt at a junction between two parts instead of between two
grasps (memo 3.3, Figures 5-7; docs/junctions.md): F_Ic of (37)-(39) from each
side's transport W_i to the junction, its size set by the entry's mode, and the
junction wrenches predicted every step from the parts' inertias and F_s.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from coord_common.config import Scenario
from coord_common.distribution import (
    block_diag,
    internal_force,
    squeeze_request,
    weighted_pinv,
)
from coord_common.junctions import JunctionModel, part_mass_shares, path_samples, peak_part_inertial_force
from coord_common.linalg import solve
from coord_common.object_model import (
    ObjectModel,
    root_acceleration_from_world,
    root_pose,
    root_world_velocity,
    state_from_world,
)
from coord_common.se3 import rotation_log
from coord_common.trajectory import (
    JointSample,
    JointTrajectory,
    PoseSample,
    SE3Trajectory,
    joint_trajectory_of,
    pose_error,
)

# (G, P, f, psi, F_Ic) -> F with G F = f: a split of f other than G_P^+ f.
Distributor = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def check_weights(P: np.ndarray, n: int) -> None:
    """P of (30): a 6k diagonal (1-D) or a 6k x 6k SPD matrix; ValueError otherwise."""
    if P.shape not in ((n,), (n, n)):
        raise ValueError(f"P must be {n} (diagonal) or {n}x{n}, got {P.shape}")
    if not np.all(np.isfinite(P)) or (P.ndim == 1 and np.any(P <= 0.0)):
        raise ValueError("P must be finite and positive definite")


@dataclass
class JunctionSqueeze:
    """A squeeze felt at a junction (controller.squeeze entry with `junction`)."""

    junction: int  # its index in the law's JunctionModel
    name: str
    force: float  # f_I, N of compression along `axis`
    mode: str  # constant | margin | model | measured
    axis: np.ndarray  # unit, junction axes, from the parent part into the child
    margin: float = 0.0  # margin mode: the path's peak inertial force, added (N)


@dataclass
class CoordinatorOutput:
    psi: np.ndarray  # 6k desired contact accelerations (classical, world axes)
    f_s: np.ndarray  # 6k contact wrenches on the object (world axes, at grasp origins)
    error: np.ndarray  # e (6 + joints): position, orientation, joint coordinates
    error_rate: np.ndarray  # ed (6 + joints)
    accel: np.ndarray  # a, root-axes generalized acceleration (nv)
    f_internal: np.ndarray  # F_Ic actually commanded (in null(G))
    f_not_internal: np.ndarray  # the part of the squeeze request dropped
    # Objects with junctions: each junction's predicted wrench under f_s (rows; [f; m] in its frame),
    # and the size of each junction squeeze's F_Ic (N; f_I at rest).
    junction_wrenches: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    junction_squeeze: np.ndarray = field(default_factory=lambda: np.zeros(0))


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
        junctions: JunctionModel | None = None,
        junction_squeezes: list[JunctionSqueeze] | None = None,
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
        self.junctions = junctions  # predicts each junction's wrench (objects with junctions)
        self.junction_squeezes = list(junction_squeezes or [])
        if self.junction_squeezes and junctions is None:
            raise ValueError("a squeeze at a junction needs the object's junction model")
        self._squeeze_units: list[np.ndarray] = []  # per junction squeeze: F_Ic of 1 N (in null(G)), this step
        self.junction_targets: np.ndarray | None = None  # this step's wrench each junction should carry

    def desired_acceleration(self, t: float, q: np.ndarray, v: np.ndarray, rate: tuple[float, float] | None = None):
        """a (root axes, then the joints) and the error e, ed (world axes, then the joints) at time t.
        `rate` = (r, rdot): t is the path's own time tau (coord_common.path_clock), running at
        r = dtau/dt, so x_d = X(tau), xd_d = X'(tau) r, xdd_d = X''(tau) r^2 + X'(tau) rdot."""
        p, R = root_pose(q)
        vel, omega = root_world_velocity(R, v)
        d = self.trajectory.sample(t)
        if rate is not None:
            d = _time_scaled(d, *rate)
        e, ed = pose_error(p, R, vel, omega, d)
        acc_w = np.concatenate([d.acceleration, d.angular_acceleration]) - self.kv * ed - self.kp * e
        a = root_acceleration_from_world(R, v, acc_w[:3], acc_w[3:])
        if self.joint_trajectory is None:
            return a, e, ed
        dj = self.joint_trajectory.sample(t)
        if rate is not None:
            dj = _time_scaled(dj, *rate)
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

    def internal_force_command(
        self, pair_scales: np.ndarray | None = None, junction_sizes: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """F_Ic from the configured squeezes, projected onto null(G) (36)-(39);
        `pair_scales` (per grasp) scales each squeeze by the smaller of its two (a
        junction's by the smallest of its grasps). `junction_sizes` gives each junction
        squeeze's size (N, default its `force`): the request of (37)-(38) is built at
        the junction (JunctionModel.squeeze_request, after `junctions.locate`)."""
        G = self.model.grasp_map()
        if not self.squeeze_pairs and not self.junction_squeezes:
            z = np.zeros(G.shape[1])
            return z, z.copy()
        F_Ic, dropped = np.zeros(G.shape[1]), np.zeros(G.shape[1])
        if self.squeeze_pairs:
            pairs = self.squeeze_pairs
            if pair_scales is not None:
                pairs = [(i, j, f * min(pair_scales[i], pair_scales[j])) for i, j, f in pairs]
            positions = [X.translation for X in self.model.grasp_poses()]
            F_Ic, dropped = internal_force(G, squeeze_request(positions, pairs))
        self._squeeze_units = []
        for n, js in enumerate(self.junction_squeezes):
            request = self.junctions.squeeze_request(js.junction, js.axis)
            unit, off = internal_force(G, request)
            if pair_scales is not None:  # a side's arm ramping in or out ramps the squeeze
                used = np.flatnonzero(np.abs(request).reshape(-1, 6).sum(axis=1) > 0.0)
                scale = float(min(pair_scales[i] for i in used)) if used.size else 1.0
                unit, off = scale * unit, scale * off
            size = js.force if junction_sizes is None else junction_sizes[n]
            self._squeeze_units.append(unit)
            F_Ic, dropped = F_Ic + size * unit, dropped + size * off
        return F_Ic, dropped

    def junction_sizes(self, offsets: np.ndarray | None = None) -> np.ndarray:
        """Each junction squeeze's commanded size before the model's correction: f_I, plus the
        path's peak inertial force in `margin` mode, plus `offsets` (the `measured` mode's
        correction from the sensed junction wrench)."""
        sizes = np.array([js.force + js.margin for js in self.junction_squeezes])
        return sizes if offsets is None else sizes + offsets

    def _targets(self, sizes: np.ndarray) -> np.ndarray:
        """The wrench each junction should carry: its squeeze along its axis, nothing else."""
        T = np.zeros((len(self.junctions), 6))
        for js, size in zip(self.junction_squeezes, sizes):
            T[js.junction, :3] += size * js.axis
        return T

    def relieve_junctions(self, G: np.ndarray, P: np.ndarray, f: np.ndarray, F_Ic: np.ndarray) -> np.ndarray:
        """Beyond the memo (distribution.method junction): the split nearest G_P^+ f with which
        every junction carries only its commanded squeeze (junction_targets), F_Ic included;
        returned without F_Ic, as a Distributor's split is."""
        from coord_common.junctions import junction_relief_split

        jm, m = self.junctions, self.model
        F0 = weighted_pinv(G, P) @ f + F_Ic
        a = solve(m.mass_matrix(), f - m.nonlinear_effects())
        W0 = jm.wrenches(self._q, self._v, a, F0)
        F = junction_relief_split(G, F0, jm.external_map(), self.junction_targets.ravel(), W0.ravel())
        return F - F_Ic

    def compute(
        self,
        t: float,
        q: np.ndarray,
        v: np.ndarray,
        P: np.ndarray | None = None,
        distribute: Distributor | None = None,
        load_scale: float = 1.0,
        pair_scales: np.ndarray | None = None,
        junction_offsets: np.ndarray | None = None,
        relieve_junctions: bool = False,
        rate: tuple[float, float] | None = None,
    ) -> CoordinatorOutput:
        """psi and F_s at time t. `P` replaces the configured weights for this step
        (capacity weights, or a share ramp); `distribute` replaces G_P^+ f (41) by
        another split of f; `load_scale` < 1 takes only that part of the object's
        load (a group taking it up from a support); `pair_scales` ramps the
        squeezes of arms joining or leaving; `junction_offsets` adds to each junction
        squeeze's size (the measured mode's correction); `relieve_junctions`: the
        split (`distribute`) itself makes each junction carry its squeeze, so the
        model mode need not correct F_Ic; `rate`: t is the path's time, running at that
        rate (desired_acceleration; None: the run's time, the path as planned)."""
        m = self.model
        m.update(q, v)
        a, e, ed = self.desired_acceleration(t, q, v, rate)
        G = m.grasp_map()
        psi = G.T @ a + m.grasp_drift()
        jm = self.junctions
        if jm is not None:
            self._q, self._v = q, v
            jm.locate(q)
        sizes = self.junction_sizes(junction_offsets) if self.junction_squeezes else None
        F_Ic, dropped = self.internal_force_command(pair_scales, sizes)
        f = m.mass_matrix() @ a + m.nonlinear_effects()
        if load_scale != 1.0:
            f, F_Ic = load_scale * f, load_scale * F_Ic
            sizes = None if sizes is None else load_scale * sizes
        if jm is not None:
            self.junction_targets = self._targets(np.zeros(0) if sizes is None else sizes)
        P = self.P if P is None else P
        if distribute is None:
            f_s = weighted_pinv(G, P) @ f + F_Ic  # (41)
        else:
            f_s = distribute(G, P, f, psi, F_Ic) + F_Ic
        out = CoordinatorOutput(psi, f_s, e, ed, a, F_Ic, dropped)
        if jm is not None:
            self.predict_junctions(out, q, v, sizes, load_scale, relieve_junctions)
        return out

    def predict_junctions(
        self,
        out: CoordinatorOutput,
        q: np.ndarray,
        v: np.ndarray,
        sizes: np.ndarray | None,
        load_scale: float,
        relieved: bool,
    ) -> None:
        """Each junction's wrench under f_s, from the parts' inertias (the object's acceleration
        under f_s, M_o^-1 (G f_s - N_o), which F_Ic in null(G) leaves as it is). `model` mode
        (solution 2) then adds to its F_Ic, in null(G), what makes the predicted squeeze along
        its axis its f_I."""
        jm = self.junctions
        accel = jm.acceleration(q, v, out.f_s)
        W = jm.wrenches(q, v, accel, out.f_s)
        sizes = np.zeros(0) if sizes is None else sizes.copy()
        model = [n for n, js in enumerate(self.junction_squeezes) if js.mode == "model"]
        if model and not relieved:
            D = jm.external_map()
            rows = []
            for n in model:
                js = self.junction_squeezes[n]
                rows.append(np.concatenate([js.axis, np.zeros(3)]) @ D[6 * js.junction : 6 * js.junction + 6])
            C = np.array([[r @ self._squeeze_units[i] for i in model] for r in rows])
            have = np.array([self.junction_squeezes[n].axis @ W[self.junction_squeezes[n].junction, :3] for n in model])
            want = np.array([load_scale * self.junction_squeezes[n].force for n in model])
            change = np.linalg.lstsq(C, want - have, rcond=None)[0]
            dF = sum(c * self._squeeze_units[i] for c, i in zip(change, model))
            out.f_s = out.f_s + dF
            out.f_internal = out.f_internal + dF
            W = W + (D @ dF).reshape(-1, 6)
            sizes[model] += change
        out.junction_wrenches = W
        out.junction_squeeze = sizes


def _time_scaled(d, r: float, rdot: float):
    """A path sample at tau, as the path run at rate r = dtau/dt (and rdot) gives it."""
    if isinstance(d, JointSample):
        return JointSample(d.position, d.velocity * r, d.acceleration * (r * r) + d.velocity * rdot)
    return PoseSample(
        d.position,
        d.rotation,
        d.velocity * r,
        d.angular_velocity * r,
        d.acceleration * (r * r) + d.velocity * rdot,
        d.angular_acceleration * (r * r) + d.angular_velocity * rdot,
    )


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


def part_mass_weights(scenario: Scenario, arm_names: list[str]) -> np.ndarray:
    """P of `distribution.weights: part_mass` (memo 3.2, example (1)): each arm's block is
    diag(controller.weights.<a>) / m_a, m_a the mass of the part it holds shared among that
    part's arms, so that the load shares follow the ratio of the parts' masses."""
    o = scenario.object
    masses = part_mass_shares(o.tree, [o.grasp_part(scenario.arms[a].grasp) for a in arm_names])
    return np.concatenate([np.diag(scenario.controller.weights[a]) / m for a, m in zip(arm_names, masses)])


def junction_margin(scenario: Scenario, model: ObjectModel | None = None) -> float:
    """The `margin` mode's addition (memo 3.3, solution 3): the path's peak sum_p m_p |a_p| with
    the controller's part masses. It depends on the path and the parts alone, not on the group:
    compute it once (a sample every dt)."""
    if model is None:
        model = ObjectModel.for_arms(scenario, scenario.arm_names, scenario.controller.object_mass_scale)
    trajectory = SE3Trajectory.from_waypoints(scenario.waypoints)
    samples = path_samples(trajectory, joint_trajectory_of(scenario.waypoints), scenario.dt)
    return peak_part_inertial_force(model, samples)


def junction_squeezes_of(
    scenario: Scenario, model: ObjectModel, junctions: JunctionModel, margin: float | None = None
) -> list[JunctionSqueeze]:
    """The scenario's squeezes at junctions, with the `margin` mode's peak inertial force
    (`margin`, computed here if not given)."""
    out = []
    tree = scenario.object.tree
    for s in scenario.controller.squeeze:
        if s.junction is None:
            continue
        joint = tree.parts[tree.junction_part[s.junction]].joint
        axis = joint.unit_axis if s.axis is None else np.asarray(s.axis, dtype=float) / np.linalg.norm(s.axis)
        extra = 0.0
        if s.mode == "margin":
            if margin is None:
                margin = junction_margin(scenario, model)
            extra = float(np.sign(s.force)) * margin
        out.append(JunctionSqueeze(junctions.index[s.junction], s.junction, s.force, s.mode, axis, extra))
    return out


def coordinator_from_scenario(
    scenario, arm_names: list[str] | None = None, junction_margin: float | None = None
) -> CoordinatorLaw:
    """The coordinator law of a scenario, over `arm_names` (default: all arms); `junction_margin`:
    the `margin` mode's addition when already known (it is the same for every group)."""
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
        if s.between is not None and s.between[0] in index and s.between[1] in index
    ]
    junctions, squeezes = None, []
    if scenario.object.tree.junction_names:
        junctions = JunctionModel(model, scenario.object.tree)
        squeezes = junction_squeezes_of(scenario, model, junctions, junction_margin)
    if scenario.distribution.weights == "part_mass":
        P = part_mass_weights(scenario, names)
    else:
        P = weight_matrix(ctrl.weights, names)
    return CoordinatorLaw(
        model,
        trajectory,
        ctrl.kp,
        ctrl.kv,
        P,
        pairs,
        joint_trajectory_of(scenario.waypoints),
        ctrl.joint_kp,
        ctrl.joint_kv,
        junctions,
        squeezes,
    )
