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
    Vector,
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


SQUEEZE_MODES = ("constant", "margin", "model", "measured")


def _grasps_apart(v: dict[str, Any], path: str, ctx: Context) -> None:
    # distribution.squeeze_request needs a direction between the grasp origins.
    if v["between"] is None:
        return
    arms, obj = ctx.scenario["arms"], ctx.scenario["object"]
    a, b = v["between"]
    pa, pb = (obj.grasp_in_root(arms[x].grasp).translation for x in (a, b))
    if np.linalg.norm(pb - pa) < 1e-9:
        raise ConfigError(
            join(path, "between"), "the two grasp frames coincide: a squeeze between them has no direction"
        )


def _pair_or_junction(v: dict[str, Any], path: str, ctx: Context) -> None:
    if v["between"] is not None and v["junction"] is not None:
        raise ConfigError(join(path, "junction"), "give `between` (two arms) or `junction` (an object joint), not both")
    if v["between"] is None and v["junction"] is None:
        raise ConfigError(join(path, "between"), "missing required key (or give `junction`: an object joint)")
    if v["between"] is not None:
        for k in ("mode", "axis", "gain"):
            if k in ctx.given:
                raise ConfigError(join(path, k), "only a squeeze at a junction has this key")


def _junction_squeezable(v: dict[str, Any], path: str, ctx: Context) -> None:
    """The junction exists, its axis is one the joint transmits force along, and each side has an arm
    ((37)-(38) map the squeeze to grasps on both sides)."""
    name = v["junction"]
    if name is None:
        return
    obj, arms = ctx.scenario["object"], ctx.scenario["arms"]
    tree = obj.tree
    if name not in tree.junction_part:
        known = ", ".join(tree.junction_names) or "none: the object is a single body"
        raise ConfigError(join(path, "junction"), f"unknown junction {name!r} (object joints: {known})")
    joint = tree.parts[tree.junction_part[name]].joint
    axis = v["axis"] if v["axis"] is not None else joint.unit_axis
    if not np.linalg.norm(axis) > 1e-9:
        raise ConfigError(join(path, "axis"), "the axis must not be zero")
    u = axis / np.linalg.norm(axis)
    if joint.type == "prismatic" and abs(float(u @ joint.unit_axis)) > 1e-6:
        raise ConfigError(
            join(path, "axis"),
            f"{name} is a prismatic joint: along its axis the passive slide transmits no force, so a squeeze "
            "there would move the joint; give an axis across it",
        )
    on = {obj.grasp_part(arms[a].grasp): a for a in arms}
    for side, what in zip(tree.junction_sides(name), ("child", "parent")):
        if not any(p in on for p in side):
            raise ConfigError(
                join(path, "junction"),
                f"no arm grasps the {what} side of {name} (parts {', '.join(side)}): (37)-(38) need an arm "
                "on each side of the junction",
            )
    if v["mode"] == "measured" and v["gain"] * ctx.scenario["dt"] >= 0.5:
        raise ConfigError(
            join(path, "gain"),
            f"gain × dt = {v['gain'] * ctx.scenario['dt']:g}: must be below 0.5 (the correction acts two steps late)",
        )


@dataclass(frozen=True)
class SqueezeSpec:
    between: tuple[str, str] | None = key(
        Nullable(ArmPair()), None, "the two arms (a squeeze between their grasps); or give `junction`"
    )
    junction: str | None = key(
        Nullable(String(what="joint name")),
        None,
        "an object joint (fixed, revolute or prismatic): the squeeze is felt at that junction between two parts "
        "(memo 3.3, Figures 5–7; docs/junctions.md); not with `between`",
    )
    force: float = key(
        Number("N"),
        doc="`between`: along the line between their grasps (36)–(39); `junction`: the compression along `axis`; "
        "positive squeezes, negative pulls",
    )
    mode: str = key(
        String(SQUEEZE_MODES),
        "constant",
        "junction only: `constant` F_Ic of (36)–(39), exact at rest; `margin` plus the path's peak inertial force "
        "(solution 3); `model` F_Ic ∈ null(G) chosen every step so that the predicted junction force is `force` "
        "(solution 2); `measured` F_Ic corrected from the sensed junction wrench (solution 1)",
    )
    axis: np.ndarray | None = key(
        Nullable(Vector(3)),
        None,
        "junction only: the squeeze direction, junction axes, from the parent part into the child; normalized",
        default_doc="the joint's `axis` (z for a fixed joint)",
    )
    gain: float = key(
        Number("1/s", positive=True),
        200.0,
        "`measured` only: the rate at which F_Ic integrates the sensed squeeze error; gain × dt < 0.5",
    )


SQUEEZE = Section.of(SqueezeSpec, checks=(_pair_or_junction, _grasps_apart, _junction_squeezable))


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
    squeeze: tuple[SqueezeSpec, ...] = key(
        ListOf(SQUEEZE), [], "internal forces: between pairs of grasps, or felt at a junction between two parts"
    )
    object_mass_scale: float = key(
        Number(positive=True), 1.0, "the controller's object model: mass and inertia times this (model-error studies)"
    )
    squeeze_margin: float = key(  # x (peak inertial force of the path) added to every squeeze, memo 3.3 (3)
        Number(nonneg=True),
        0.0,
        "adds this × the path's peak inertial force max m‖ẍ_d‖ to every squeeze between grasps, so contacts stay "
        "in compression (memo 3.3, solution 3); check `grasp_normal_force_min_N` (a junction's is its `mode: margin`)",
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
    if v["weights"] == "part_mass" and v["method"] not in ("weighted", "qp", "junction"):
        raise ConfigError(
            join(path, "weights"), f"part_mass weights are for weighted, qp or junction, not {v['method']}"
        )
    if v["method"] == "joint_space" and v["weights"] != "config":
        raise ConfigError(
            join(path, "weights"), "joint_space weights each joint by 1/tau_max; capacity weights are for weighted"
        )
    if v["method"] == "squeeze_free" and v["weights"] != "config":
        raise ConfigError(join(path, "weights"), "squeeze_free is the Moore-Penrose split: it takes no weights")
    if v["method"] == "junction" and not ctx.scenario["object"].tree.junction_names:
        raise ConfigError(join(path, "method"), "junction needs an object with junctions (object.parts)")


def _friction_needs_qp(mu: float | None, path: str, ctx: Context) -> None:
    if mu is not None and ctx.section["method"] != "qp":
        raise ConfigError(path, "friction cones are enforced by the qp method only")


@dataclass(frozen=True)
class DistributionSpec:
    method: str = key(  # weighted (30) | joint_space (34)-(35) | qp (torque limits enforced) | squeeze_free (G^+)
        String(("weighted", "joint_space", "qp", "squeeze_free", "junction")),
        "weighted",
        "`G_P⁺` of (30) on contact wrenches; or the joint-torque distributor of (34)–(35) with each joint weighted "
        "by 1/τ_max; or `qp`: min FᵀPF with G F = f and every joint within 95 % of its limit, solved by quadprog "
        "(falls back to `G_P⁺` if infeasible); or `squeeze_free`: the Moore–Penrose G⁺ f, which has no internal "
        "part and ignores P; or `junction` (beyond the memo): the split nearest `G_P⁺ f` whose every junction "
        "carries only its commanded squeeze, no shear or moment (docs/junctions.md). `joint_space` and `qp` make "
        "the coordinator follow each arm's joint states",
    )
    weights: str = key(
        String(("config", "capacity", "capacity_complement", "part_mass")),
        "config",
        "where P comes from: the `controller.weights` blocks; or each arm's capacities α (32), as diag(1/α) or "
        "q − α (33, remark 2), times the diagonal of `controller.weights.<a>` (structure and contact factors, "
        "section 3.2 iii–iv); or `part_mass`: 1/m_i, m_i the mass of the part arm i holds shared among its arms "
        "(section 3.2, example (1): load shares in the ratio of the parts' masses), times the same diagonal; "
        "not with `joint_space` or `squeeze_free`",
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
