"""Load-distribution strategies, chosen once from the scenario's `distribution`
section (docs/distribution.md). Each gives, for a group, the split of f that
replaces G_P^+ f of (41), or None for G_P^+ itself."""

from __future__ import annotations

import numpy as np

from coord_common.arm_law import generalized_inverse, own_torque, posture_gains
from coord_common.arm_model import ArmModel
from coord_common.cell import initial_joint_positions
from coord_common.config import Scenario
from coord_common.distribution import (
    InfeasibleDistribution,
    block_diag,
    joint_space_distribution,
    squeeze_free_distribution,
    torque_limited_distribution,
    weighted_pinv,
)
from coord_coordinator.coordinator_law import CoordinatorLaw, Distributor

# The QP keeps this fraction of each limit: a torque on the limit itself is clipped
# by rounding (seen on three_arm_load_sharing: 2.3 % of arm-steps counted saturated
# at 1.0, none at 0.95).
QP_HEADROOM = 0.95


class ArmStates:
    """The coordinator's own models of the arms, fed from their joint states
    (needed only to distribute in joint space or within torque limits; not
    timing-critical, memo 3.4)."""

    def __init__(self, scenario: Scenario):
        self.models = {a: ArmModel(scenario.arms[a], scenario.gravity) for a in scenario.arm_names}
        self.postures = {
            a: posture_gains(scenario, initial_joint_positions(scenario, a, self.models[a]))
            for a in scenario.arm_names
        }
        self.jsharp: dict[str, np.ndarray] = {}

    def update(self, arm: str, q: np.ndarray, v: np.ndarray) -> None:
        model = self.models[arm]
        model.update(q, v)
        self.jsharp[arm] = generalized_inverse(model, self.postures[arm].damping)

    def known(self, arms: list[str]) -> bool:
        return all(a in self.jsharp for a in arms)


class WeightedSplit:
    """G_P^+ f of (30), (41)."""

    arm_states: ArmStates | None = None
    fallbacks = 0
    relieves_junctions = False  # the split itself sets every junction's wrench

    def distributor(self, members: list[str], law: CoordinatorLaw) -> Distributor | None:
        return None


class SqueezeFreeSplit(WeightedSplit):
    """The Moore-Penrose G^+ f (beyond the memo): no Euclidean internal part."""

    def distributor(self, members, law):
        return lambda G, P, f, psi, F_Ic: squeeze_free_distribution(G, f)


class JointSpaceSplit(WeightedSplit):
    """(34)-(35): f split in joint-torque space, each joint weighted by 1/tau_max.
    G_P^+ until every member's joint state has come."""

    def __init__(self, scenario: Scenario):
        self.arm_states = ArmStates(scenario)

    def distributor(self, members, law):
        s = self.arm_states
        if not members or not s.known(members):
            return None
        Jsharp_m = block_diag([s.jsharp[a] for a in members])
        P_joint = np.concatenate([1.0 / s.models[a].torque_limits for a in members])
        return lambda G, P, f, psi, F_Ic: joint_space_distribution(G, Jsharp_m, P_joint, f)


class TorqueLimitedSplit(WeightedSplit):
    """min F^T P F within the joint torque limits (and friction cones), by quadprog.
    Each arm's own torque tau_im is predicted from psi with the arm law's own
    function. Infeasible: G_P^+ f, counted (the arms clip what exceeds their limits)."""

    def __init__(self, scenario: Scenario):
        self.arm_states = ArmStates(scenario)
        self.spec = scenario.distribution
        self.fallbacks = 0

    def distributor(self, members, law):
        if not members or not self.arm_states.known(members):
            return None
        return lambda G, P, f, psi, F_Ic: self._solve(members, law, G, P, f, psi, F_Ic)

    def _solve(self, members, law, G, P, f, psi, F_Ic):
        s = self.arm_states
        models = [s.models[a] for a in members]
        tau_m = [own_torque(m, psi[6 * i : 6 * i + 6], s.postures[a]) for i, (a, m) in enumerate(zip(members, models))]
        normals = None
        if self.spec.friction_mu is not None:  # each grasp's z points into the object
            normals = [X.rotation[:, 2] for X in law.model.grasp_poses()]
        try:
            return torque_limited_distribution(
                G,
                P,
                f,
                [m.J for m in models],
                tau_m,
                [QP_HEADROOM * m.torque_limits for m in models],
                F_Ic,
                normals=normals,
                mu=self.spec.friction_mu,
                min_normal=self.spec.min_normal_force,
            )
        except InfeasibleDistribution:
            self.fallbacks += 1
            return weighted_pinv(G, P) @ f


class JunctionSplit(WeightedSplit):
    """Beyond the memo: the split nearest G_P^+ f with which every junction carries only its
    commanded squeeze (CoordinatorLaw.relieve_junctions); G F = f holds, so the motion is the same."""

    relieves_junctions = True

    def distributor(self, members, law):
        return lambda G, P, f, psi, F_Ic: law.relieve_junctions(G, P, f, F_Ic)


def make_split(scenario: Scenario) -> WeightedSplit:
    """The scenario's `distribution.method`."""
    method = scenario.distribution.method
    if method == "weighted":
        return WeightedSplit()
    if method == "squeeze_free":
        return SqueezeFreeSplit()
    if method == "joint_space":
        return JointSpaceSplit(scenario)
    if method == "qp":
        return TorqueLimitedSplit(scenario)
    if method == "junction":
        return JunctionSplit()
    raise ValueError(f"distribution.method: unknown {method!r}")
