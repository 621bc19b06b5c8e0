"""The coordinator's per-step logic, without middleware.

It collects each arm's contact odometry for a stamp; once every grasping arm
has reported, it estimates the object state (or takes an external one) and
computes psi_i and F_s,i for that stamp.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from coord_arm_module.arm_law import generalized_inverse
from coord_common.arm_model import ArmModel
from coord_common.config import Scenario
from coord_common.distribution import (
    InfeasibleDistribution,
    block_diag,
    capacity_weights,
    torque_limited_distribution,
    weighted_pinv,
)
from coord_common.object_model import estimate_root_state, root_configuration, root_velocity_from_world
from coord_coordinator.coordinator_law import CoordinatorOutput, coordinator_from_scenario

# The QP keeps this fraction of each limit: its tau_im prediction leaves out the
# 7-joint posture term, and a torque on the limit itself is clipped by rounding
# (seen on three_arm_load_sharing: 2.3 % of arm-steps counted saturated at 1.0, none at 0.95).
QP_HEADROOM = 0.95


class CoordinatorCore:
    def __init__(self, scenario: Scenario, state_source: str = "contact_odom"):
        if state_source not in ("contact_odom", "object_odom"):
            raise ValueError(f"state_source must be contact_odom or object_odom, got {state_source!r}")
        self.scenario = scenario
        self.arms = scenario.arm_names
        self.law = coordinator_from_scenario(scenario, self.arms)
        self.placements = self.law.model.grasp_placements()
        self.state_source = state_source
        self._contacts: dict[int, dict[str, tuple[pin.SE3, np.ndarray]]] = {}
        self._object: dict[int, tuple[pin.SE3, np.ndarray]] = {}
        self.last_stamp: int | None = None
        dist = scenario.distribution
        self.weights_mode = dist.weights
        self.complement_q = dist.complement_q
        # Per-arm, per-direction structure and contact factors (section 3.2, iii-iv).
        self.factors = np.concatenate([np.diag(scenario.controller.weights[a]) for a in self.arms])
        self.alphas: dict[str, np.ndarray] = {}
        # Joint-space distribution (34)-(35) needs each arm's Jacobian: the coordinator
        # keeps its own arm models, fed from joint states (not timing-critical, memo 3.4).
        self.method = dist.method
        self.arm_models: dict[str, ArmModel] = {}
        self._jsharp: dict[str, np.ndarray] = {}
        if self.method in ("joint_space", "qp"):
            self.arm_models = {a: ArmModel(scenario.arms[a], scenario.gravity) for a in self.arms}
            self.P_joint = np.concatenate([1.0 / self.arm_models[a].torque_limits for a in self.arms])
            self._damping = scenario.controller.damping
        self.qp_fallbacks = 0

    def _ready(self, ns: int) -> bool:
        got = self._contacts.get(ns, {})
        if self.state_source == "object_odom":
            return ns in self._object and len(got) == len(self.arms)
        return len(got) == len(self.arms)

    def on_contact(self, arm: str, ns: int, X: pin.SE3, twist: np.ndarray) -> CoordinatorOutput | None:
        if arm not in self.arms:
            raise ValueError(f"unknown arm {arm!r}")
        if self.last_stamp is not None and ns <= self.last_stamp:
            raise ValueError(f"{arm}: contact odometry stamped {ns} ns is not newer than the last step computed")
        self._contacts.setdefault(ns, {})[arm] = (X, twist)
        return self._maybe_compute(ns)

    def on_capacity(self, arm: str, alpha: np.ndarray) -> bool:
        """An arm's capacities alpha (32); once every arm has sent them, P of (33)
        becomes diag(1/alpha) (or q - alpha) times the configured factors.
        Returns whether P changed. Ignored when weights come from the config."""
        if self.weights_mode == "config":
            return False
        if arm not in self.arms:
            raise ValueError(f"unknown arm {arm!r}")
        if alpha.shape != (6,) or not np.all(np.isfinite(alpha)) or np.any(alpha < 0.0):
            raise ValueError("capacity: 6 finite, non-negative values expected")
        self.alphas[arm] = alpha
        if len(self.alphas) < len(self.arms):
            return False
        form = "complement" if self.weights_mode == "capacity_complement" else "inverse"
        alphas = [np.maximum(self.alphas[a], 1e-6) for a in self.arms]  # an exhausted direction: huge weight
        self.law.set_weights(capacity_weights(alphas, form, self.complement_q) * self.factors)
        return True

    def on_joint_state(self, arm: str, q: np.ndarray, v: np.ndarray) -> None:
        """Joint-space and torque-limited distributions only: refresh that arm's
        model (J, J^#, M, N; not timing-critical, memo 3.4)."""
        if self.method not in ("joint_space", "qp"):
            return
        model = self.arm_models[arm]
        model.update(q, v)
        self._jsharp[arm] = generalized_inverse(model, self._damping)
        if len(self._jsharp) < len(self.arms):
            return
        if self.method == "joint_space":
            self.law.set_joint_space(block_diag([self._jsharp[a] for a in self.arms]), self.P_joint)
        elif self.law.distributor is None:
            self.law.distributor = self._torque_limited

    def _torque_limited(self, G, f, psi, F_Ic):
        """min F^T P F within the joint torque limits; tau_im = M J^#(psi - Jd qd) + N
        is each arm's own part, predicted from psi (the posture term left out)."""
        models = [self.arm_models[a] for a in self.arms]
        tau_m = [
            m.M @ (self._jsharp[a] @ (psi[6 * i : 6 * i + 6] - m.Jdot_qdot)) + m.N
            for i, (a, m) in enumerate(zip(self.arms, models))
        ]
        try:
            return torque_limited_distribution(
                G, self.law.P, f, [m.J for m in models], tau_m, [QP_HEADROOM * m.torque_limits for m in models], F_Ic
            )
        except InfeasibleDistribution:
            self.qp_fallbacks += 1  # no admissible split: the memo's, clipped by the arms
            return weighted_pinv(G, self.law.P) @ f

    def on_object_odom(self, ns: int, X: pin.SE3, twist: np.ndarray) -> CoordinatorOutput | None:
        self._object[ns] = (X, twist)
        return self._maybe_compute(ns)

    def _maybe_compute(self, ns: int) -> CoordinatorOutput | None:
        if not self._ready(ns):
            return None
        contacts = self._contacts.pop(ns)
        for old in [k for k in self._contacts if k < ns]:
            del self._contacts[old]  # a step that never completed
        if self.state_source == "object_odom":
            X, tw = self._object.pop(ns)
            for old in [k for k in self._object if k < ns]:
                del self._object[old]
            q, v = root_configuration(X.translation, X.rotation), root_velocity_from_world(X.rotation, tw[:3], tw[3:])
        else:
            q, v = estimate_root_state(
                [contacts[a][0] for a in self.arms], [contacts[a][1] for a in self.arms], self.placements
            )
        self.last_stamp = ns
        t = ns * 1e-9  # scenario time is sim time: the bridge's clock starts at 0
        return self.law.compute(t, q, v)
