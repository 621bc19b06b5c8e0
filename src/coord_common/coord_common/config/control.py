"""The coordinated controller: gains, weights of P, squeezes, and the load distribution."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from coord_common.config.errors import ConfigError
from coord_common.config.readers import (
    SPD,
    Bool,
    Context,
    Gain,
    Integer,
    ListOf,
    MappingOf,
    Nullable,
    Number,
    Reader,
    String,
    join,
)
from coord_common.config.schema import Section, key


class ArmPair(Reader):
    """Two different arm names of the scenario, as a tuple."""

    def read(self, v: Any, path: str, ctx: Context) -> tuple[str, str]:
        if not isinstance(v, (list, tuple)) or len(v) != 2 or not all(isinstance(a, str) for a in v) or v[0] == v[1]:
            raise ConfigError(path, "expected two different arm names")
        for a in v:
            if a not in ctx.scenario["arms"]:
                raise ConfigError(path, f"unknown arm {a!r}")
        return (v[0], v[1])

    def describe(self) -> str:
        return "`[a, b]`, two arm names"


class JointGains(Reader):
    """One gain per moving object joint, in joint order: a scalar (every joint) or a
    mapping of joint name to value (a joint left out takes `fill`)."""

    def __init__(self, fill: float):
        self.fill = fill

    def read(self, v: Any, path: str, ctx: Context) -> np.ndarray:
        names = ctx.scenario["object"].joint_names
        if isinstance(v, dict):
            gains = MappingOf(Number(nonneg=True), placeholder="j", keys=lambda c: names).read(v, path, ctx)
            return np.array([gains.get(j, self.fill) for j in names])
        return np.full(len(names), Number(nonneg=True).read(v, path, ctx))

    def describe(self) -> str:
        return "scalar or mapping of j → value, ≥ 0"


def _grasps_apart(v: dict[str, Any], path: str, ctx: Context) -> None:
    # distribution.squeeze_request needs a direction between the grasp origins.
    arms, obj = ctx.scenario["arms"], ctx.scenario["object"]
    a, b = v["between"]
    pa, pb = (obj.grasp_in_root(arms[x].grasp).translation for x in (a, b))
    if np.linalg.norm(pb - pa) < 1e-9:
        raise ConfigError(
            join(path, "between"), "the two grasp frames coincide: a squeeze between them has no direction"
        )


@dataclass(frozen=True)
class SqueezeSpec:
    between: tuple[str, str] = key(ArmPair(), doc="the two arms")
    force: float = key(
        Number("N"), doc="along the line between their grasps (36)–(39); positive squeezes, negative pulls"
    )


SQUEEZE = Section.of(SqueezeSpec, checks=(_grasps_apart,))


@dataclass(frozen=True)
class ControllerSpec:
    kp: np.ndarray = key(Gain(6), 400.0, "K_p of the object pose error (x y z rx ry rz), 1/s²")
    kv: np.ndarray = key(Gain(6), 40.0, "K_v, 1/s")
    joint_kp: np.ndarray = key(  # one per moving object joint
        JointGains(400.0), 400.0, "K_p of each object joint's coordinate error (parts-matching objects), 1/s²"
    )
    joint_kv: np.ndarray = key(JointGains(40.0), 40.0, "K_v of each object joint, 1/s")
    weights: dict[str, np.ndarray] = key(  # per arm 6x6 SPD block of P
        MappingOf(SPD(6), placeholder="a", keys=lambda ctx: ctx.scenario["arms"], fill=1.0),
        {},
        "each arm's 6×6 block of P (30)",
        default_doc="1 for every arm",
    )
    squeeze: tuple[SqueezeSpec, ...] = key(ListOf(SQUEEZE), [], "internal forces between pairs of grasps")
    object_mass_scale: float = key(
        Number(positive=True), 1.0, "the controller's object model: mass and inertia times this (model-error studies)"
    )
    squeeze_margin: float = key(  # x (peak inertial force of the path) added to every squeeze, memo 3.3 (3)
        Number(nonneg=True),
        0.0,
        "adds this × the path's peak inertial force max m‖ẍ_d‖ to every squeeze, so contacts stay in compression "
        "(memo 3.3, solution 3); check `grasp_normal_force_min_N`",
    )
    posture_kp: float = key(Number(nonneg=True), 25.0, "null-space posture gain of 7-joint arms")
    posture_kv: float = key(Number(nonneg=True), 10.0, "null-space posture damping of 7-joint arms")
    damping: float = key(Number(nonneg=True), 1e-6, "λ of the damped inverse near singularities")


CONTROLLER = Section.of(ControllerSpec)


def _diagonal_for_capacity(v: dict[str, Any], path: str, ctx: Context) -> None:
    if v["weights"] != "config":
        for arm, W in ctx.scenario["controller"].weights.items():
            if np.count_nonzero(W - np.diag(np.diag(W))):
                raise ConfigError(f"controller.weights.{arm}", "capacity weighting takes diagonal factors only")


def _weights_fit_method(v: dict[str, Any], path: str, ctx: Context) -> None:
    if v["method"] == "joint_space" and v["weights"] != "config":
        raise ConfigError(
            join(path, "weights"), "joint_space weights each joint by 1/tau_max; capacity weights are for weighted"
        )
    if v["method"] == "squeeze_free" and v["weights"] != "config":
        raise ConfigError(join(path, "weights"), "squeeze_free is the Moore-Penrose split: it takes no weights")


def _friction_needs_qp(mu: float | None, path: str, ctx: Context) -> None:
    if mu is not None and ctx.section["method"] != "qp":
        raise ConfigError(path, "friction cones are enforced by the qp method only")


@dataclass(frozen=True)
class DistributionSpec:
    method: str = key(  # weighted (30) | joint_space (34)-(35) | qp (torque limits enforced) | squeeze_free (G^+)
        String(("weighted", "joint_space", "qp", "squeeze_free")),
        "weighted",
        "`G_P⁺` of (30) on contact wrenches; or the joint-torque distributor of (34)–(35) with each joint weighted "
        "by 1/τ_max; or `qp`: min FᵀPF with G F = f and every joint within 95 % of its limit, solved by quadprog "
        "(falls back to `G_P⁺` if infeasible); or `squeeze_free`: the Moore–Penrose G⁺ f, which has no internal "
        "part and ignores P (docs/distribution.md). `joint_space` and `qp` make the coordinator follow each arm's "
        "joint states",
    )
    weights: str = key(
        String(("config", "capacity", "capacity_complement")),
        "config",
        "where P comes from: the `controller.weights` blocks; or each arm's capacities α (32), as diag(1/α) or "
        "q − α (33, remark 2), times the diagonal of `controller.weights.<a>` (structure and contact factors, "
        "section 3.2 iii–iv); not with `joint_space` or `squeeze_free`",
    )
    complement_q: float | None = key(
        Nullable(Number(positive=True)), None, "q of remark (2)", default_doc="null: 1.1 × max α"
    )
    capacity_period_s: float = key(Number("s", positive=True), 0.05, "how often each arm module sends α")
    friction_mu: float | None = key(  # qp: friction cones at the grasps (None: no cone)
        Nullable(Number(positive=True)),
        None,
        "`qp` only: each grasp force stays inside a friction cone of this μ about the grasp's z "
        "(an inscribed 8-facet pyramid)",
        check=_friction_needs_qp,
        init_default=True,
    )
    min_normal_force: float = key(  # qp with friction: N of compression at least
        Number("N", nonneg=True), 0.0, "`qp` with friction: the least compression at each grasp", init_default=True
    )


DISTRIBUTION = Section.of(DistributionSpec, checks=(_diagonal_for_capacity, _weights_fit_method))


def _tolerance_within_a_step(v: float, path: str, ctx: Context) -> None:
    if v > 1.0:
        raise ConfigError(path, "must be at most 1 step: two states a step apart are two steps")


@dataclass(frozen=True)
class CoordinatorSpec:
    period_steps: int = key(
        Integer(minimum=1),
        1,
        "the coordinator computes ψ and F_s every n-th step; the arm modules use the newest (multi-rate, memo 3.4)",
        init_default=True,
    )
    predict_delay_steps: int = key(
        Integer(minimum=0),
        0,
        "compute the law at the object state predicted this many steps ahead (the last commanded acceleration "
        "acting meanwhile), and at that time: the steps between a state and the command's taking effect, 1 in "
        "lockstep (docs/timing.md), 2 behind a driver in realtime; 0: no prediction",
        init_default=True,
    )
    sample_mid_step: bool = key(
        Bool(),
        False,
        "sample x_d(t) half a period after the command takes effect: where the torque, held over the period, "
        "acts on average",
        init_default=True,
    )
    sync_tolerance_steps: float = key(
        Number("steps", positive=True),
        0.5,
        "the arms' contact states of one step may differ in stamp by at most this (drivers are never in step)",
        check=_tolerance_within_a_step,
        init_default=True,
    )


COORDINATOR = Section.of(CoordinatorSpec)
