"""The carried object: a rigid body, or a tree of parts joined by joints (memo 2.1,
the parts-matching system), with its initial pose and grasp frames.

A single body is given by `mass`, `size`, `com` and `inertia`; a parts-matching
system by `parts` instead. Either way `ObjectSpec.tree` is the tree of parts (a
single body is one part named `object`), and x is the root part's pose plus one
coordinate per moving joint, in declaration order.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
import pinocchio as pin

from coord_common.config.errors import ConfigError
from coord_common.config.pose import POSE, PoseSpec
from coord_common.config.readers import (
    SPD,
    Context,
    MappingOf,
    Nullable,
    Number,
    Ref,
    String,
    Vector,
    fmt_number,
    join,
)
from coord_common.config.schema import ABSENT, Computed, Section, key

SINGLE_BODY = "object"  # the part name of a single-body object
JOINT_TYPES = ("revolute", "prismatic", "fixed", "helical")


def box_inertia(mass: float, size: np.ndarray) -> np.ndarray:
    """Solid cuboid about its centre."""
    a, b, c = size
    return mass / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


def _finite_box(mass: float, size: np.ndarray, path: str) -> np.ndarray:
    with np.errstate(over="ignore"):
        inertia = box_inertia(mass, size)
    if not np.all(np.isfinite(inertia)):
        raise ConfigError(path, "the solid box of this mass and size has no finite inertia: give inertia")
    return inertia


def _solid_box(v: Mapping[str, Any], ctx: Context) -> np.ndarray | None:
    if "mass" not in v or "size" not in v:  # a parts-matching system: each part has its own
        return None
    return _finite_box(v["mass"], v["size"], "object.inertia")


def _part_box(v: Mapping[str, Any], ctx: Context) -> np.ndarray:
    return _finite_box(v["mass"], v["size"], f"object.parts.{ctx.name}.inertia")


# ---------------------------------------------------------------------- joints
def _axis_nonzero(axis: np.ndarray, path: str, ctx: Context) -> None:
    if not np.linalg.norm(axis) > 1e-9:
        raise ConfigError(path, "the axis must not be zero")


def _limits_ordered(limits: np.ndarray | None, path: str, ctx: Context) -> None:
    if limits is not None and not limits[0] < limits[1]:
        raise ConfigError(path, f"expected [lower, upper] with lower < upper, got {limits.tolist()}")


def _joint_fits_type(v: dict[str, Any], path: str, ctx: Context) -> None:
    kind = v["type"]
    if kind == "helical" and v["pitch"] == 0.0:
        raise ConfigError(join(path, "pitch"), "a helical joint needs a pitch other than 0 (else it is revolute)")
    if kind != "helical" and "pitch" in ctx.given:
        raise ConfigError(join(path, "pitch"), "only a helical joint has a pitch")
    if kind == "fixed":
        for k in ("axis", "limits", "initial", "damping", "friction"):
            if k in ctx.given:
                raise ConfigError(join(path, k), "a fixed joint does not move: it takes only parent and origin")
    lim = v["limits"]
    if lim is not None and not lim[0] <= v["initial"] <= lim[1]:
        raise ConfigError(
            join(path, "initial"), f"{v['initial']:g} is outside the joint's limits [{lim[0]:g}, {lim[1]:g}]"
        )


@dataclass(frozen=True)
class JointSpec:
    """How a part hangs from its parent. The part's frame is the joint frame: `origin`
    in the parent's frame at coordinate 0, then moved by the joint along or about
    `axis` (joint-frame axes), as URDF and PyBullet place a child link."""

    name: str = key(
        String(pattern=r"[A-Za-z_][A-Za-z0-9_]*", rule="a joint name is letters, digits and _", what="name"),
        Computed(lambda v, ctx: ctx.name, "the part's name"),
        "names the joint's coordinate in x, the waypoints, the gains and the report",
    )
    parent: str = key(
        Ref(lambda ctx: ctx.earlier, "part", "parts declared before it"), doc="a part declared before this one"
    )
    type: str = key(
        String(JOINT_TYPES),
        doc="`revolute` (rad), `prismatic` (m), `fixed`, or `helical` (rad of turn; "
        "the ROS-free core only: PyBullet has no helical joint)",
    )
    origin: PoseSpec = key(POSE, {}, "the joint (and part) frame in the parent part's frame at coordinate 0")
    axis: np.ndarray = key(
        Vector(3), [0.0, 0.0, 1.0], "along or about which it moves, joint-frame axes; normalized", check=_axis_nonzero
    )
    pitch: float = key(Number("m/rad"), 0.0, "helical only: translation along the axis per radian of turn")
    limits: np.ndarray | None = key(
        Nullable(Vector(2, "rad or m")),
        None,
        "`[lower, upper]`; the waypoints and `initial` must lie inside; the simulator stops the joint there",
        check=_limits_ordered,
    )
    initial: float = key(Number("rad or m"), 0.0, "the coordinate at start")
    damping: float = key(
        Number(nonneg=True), 0.0, "viscous, N·m·s/rad or N·s/m; in the simulator and the controller's model"
    )
    friction: float = key(
        Number(nonneg=True),
        0.0,
        "Coulomb, N·m or N; in the simulator only (the controller's model has none: a model error to study)",
    )

    @property
    def moves(self) -> bool:
        return self.type != "fixed"

    @property
    def unit_axis(self) -> np.ndarray:
        return np.asarray(self.axis, dtype=float) / np.linalg.norm(self.axis)

    @property
    def unit(self) -> str:
        return "m" if self.type == "prismatic" else "rad"

    def motion(self, q: float) -> pin.SE3:
        """The child frame in the joint's origin frame at coordinate q."""
        a = self.unit_axis
        if self.type == "prismatic":
            return pin.SE3(np.eye(3), q * a)
        if self.type == "revolute":
            return pin.SE3(pin.exp3(q * a), np.zeros(3))
        if self.type == "helical":
            return pin.SE3(pin.exp3(q * a), self.pitch * q * a)
        return pin.SE3.Identity()


JOINT = Section.of(JointSpec, checks=(_joint_fits_type,))


# ---------------------------------------------------------------------- parts
def _joint_unless_root(joint: JointSpec | None, path: str, ctx: Context) -> None:
    if not ctx.earlier and joint is not None:
        raise ConfigError(path, "the first part is the root (its pose is initial_pose): it has no joint")
    if ctx.earlier and joint is None:
        raise ConfigError(path, "every part after the first hangs from an earlier part by a joint")


@dataclass(frozen=True)
class PartSpec:
    name: str
    mass: float = key(Number("kg", positive=True), doc="the part's mass")
    size: np.ndarray = key(Vector(3, "m", positive=True), doc="box extents (the simulator's shape)")
    center: np.ndarray = key(Vector(3, "m"), [0.0, 0.0, 0.0], "the box's centre in the part frame")
    com: np.ndarray = key(Vector(3, "m"), Computed(lambda v, ctx: v["center"].copy(), "`center`"), "CoM, part frame")
    inertia: np.ndarray = key(SPD(3), Computed(_part_box, "solid box"), "about the CoM, part axes")
    joint: JointSpec | None = key(
        Nullable(JOINT),
        None,
        "how it hangs from its parent; none for the first part (the root)",
        check=_joint_unless_root,
    )


PART = Section.of(PartSpec, named=True)


def _part_name(name: str) -> str | None:
    if not (name.isidentifier() and name.isascii()):
        return "a part name is letters, digits and _"
    return None


# ---------------------------------------------------------------------- grasps
@dataclass(frozen=True)
class GraspSpec(PoseSpec):
    """A grasp frame in its part's frame."""

    part: str | None = key(
        Nullable(String(what="part name")), None, "the part it is on", default_doc="the root part", init_default=True
    )


GRASP = Section.of(GraspSpec, doc_type="`{position, rpy, part}`")


# ---------------------------------------------------------------------- the tree
class ObjectTree:
    """The parts, root first, and the moving joints in declaration order (the order of
    the joint coordinates in x)."""

    def __init__(self, parts: dict[str, PartSpec]):
        self.parts = parts
        self.root = next(iter(parts))
        self.joints = [p.joint for p in parts.values() if p.joint is not None and p.joint.moves]
        self.joint_names = [j.name for j in self.joints]
        self.joint_part = {p.joint.name: n for n, p in parts.items() if p.joint is not None and p.joint.moves}
        # Every joint, fixed ones too, is a junction between its parent and child part (docs/junctions.md).
        self.junction_part = {p.joint.name: n for n, p in parts.items() if p.joint is not None}
        self.children: dict[str, list[str]] = {n: [] for n in parts}
        for n, p in parts.items():
            if p.joint is not None:
                self.children[p.joint.parent].append(n)

    @property
    def junction_names(self) -> list[str]:
        """Every joint's name, fixed ones included, in declaration order."""
        return list(self.junction_part)

    def below(self, part: str) -> list[str]:
        """The part and every part below it."""
        out, todo = [], [part]
        while todo:
            p = todo.pop(0)
            out.append(p)
            todo += self.children[p]
        return out

    def rigid_cluster(self, part: str, exclude: frozenset[str] | set[str] = frozenset()) -> list[str]:
        """The parts joined to `part` by fixed joints alone, up and down the tree, `part` first,
        never entering `exclude`."""
        out, todo = [], [part]
        while todo:
            p = todo.pop(0)
            if p in out or p in exclude:
                continue
            out.append(p)
            j = self.parts[p].joint
            if j is not None and not j.moves:
                todo.append(j.parent)
            todo += [c for c in self.children[p] if not self.parts[c].joint.moves]
        return out

    def junction_sides(self, junction: str) -> tuple[list[str], list[str]]:
        """The parts rigidly on each side of a junction: the child's rigid cluster below it,
        and the parent's rigid cluster outside it (where (37)-(38) apply a squeeze)."""
        child = self.junction_part[junction]
        below = set(self.below(child))
        return (
            self.rigid_cluster(child, exclude=set(self.parts) - below),
            self.rigid_cluster(self.parts[child].joint.parent, exclude=below),
        )

    @property
    def total_mass(self) -> float:
        if len(self.parts) == 1:
            return self.parts[self.root].mass
        return float(sum(p.mass for p in self.parts.values()))

    def body_of(self, part: str) -> str:
        """The part that carries `part` rigidly: itself unless it is fixed to its parent."""
        while (j := self.parts[part].joint) is not None and not j.moves:
            part = j.parent
        return part

    @property
    def bodies(self) -> list[str]:
        """The parts that move on their own: the root and each part on a moving joint."""
        return [n for n in self.parts if self.body_of(n) == n]

    def initial_joint_positions(self) -> np.ndarray:
        return np.array([j.initial for j in self.joints])

    def placement(self, part: str, q: np.ndarray | None = None) -> pin.SE3:
        """The part's frame in the root part's frame, at joint coordinates q (default: initial)."""
        values = dict(zip(self.joint_names, self.initial_joint_positions() if q is None else q))
        X = pin.SE3.Identity()
        while (j := self.parts[part].joint) is not None:
            X = j.origin.se3() * j.motion(values.get(j.name, 0.0)) * X
            part = j.parent
        return X


@dataclass(frozen=True)
class ObjectSpec:
    mass: float | None = key(
        Number("kg", positive=True), ABSENT, "a single body: its mass", default_doc="— (unless `parts`)"
    )
    size: np.ndarray | None = key(
        Vector(3, "m", positive=True),
        ABSENT,
        "a single body: box extents (the simulator's shape; the default inertia)",
        default_doc="— (unless `parts`)",
    )
    com: np.ndarray | None = key(Vector(3, "m"), [0.0, 0.0, 0.0], "a single body: CoM in the object frame")
    inertia: np.ndarray | None = key(  # 3x3 about the CoM, object axes
        SPD(3), Computed(_solid_box, "solid box"), "a single body: about the CoM, object axes"
    )
    initial_pose: PoseSpec = key(POSE, doc="world pose of the object frame (the root part's frame) at start")
    grasps: dict[str, GraspSpec] = key(
        MappingOf(GRASP, placeholder="g", non_empty=True),
        doc="grasp frames in their part's frame; an arm's tool frame is made to coincide with its grasp frame",
    )
    parts: dict[str, PartSpec] | None = key(  # None: a single body
        Nullable(MappingOf(PART, placeholder="p", non_empty=True, name_rule=_part_name)),
        None,
        "a parts-matching system instead of a single body (memo 2.1): the first part is the root, each "
        "other hangs from an earlier one by a joint; every part needs a grasping arm (docs/parts.md)",
        default_doc="null: a single body",
        init_default=True,
    )

    @cached_property
    def tree(self) -> ObjectTree:
        if self.parts is not None:
            return ObjectTree(self.parts)
        body = PartSpec(SINGLE_BODY, self.mass, self.size, np.zeros(3), self.com, self.inertia, None)
        return ObjectTree({SINGLE_BODY: body})

    @property
    def total_mass(self) -> float:
        return self.tree.total_mass

    @property
    def joint_names(self) -> list[str]:
        return self.tree.joint_names

    def grasp_part(self, grasp: str) -> str:
        part = getattr(self.grasps[grasp], "part", None)
        return self.tree.root if part is None else part

    def grasp_in_root(self, grasp: str, q: np.ndarray | None = None) -> pin.SE3:
        """A grasp frame in the root part's frame, at joint coordinates q (default: initial)."""
        part = self.grasp_part(grasp)
        if part == self.tree.root:
            return self.grasps[grasp].se3()
        return self.tree.placement(part, q) * self.grasps[grasp].se3()


def _body_or_parts(v: dict[str, Any], path: str, ctx: Context) -> None:
    if v["parts"] is None:
        for k in ("mass", "size"):
            if k not in v:
                raise ConfigError(join(path, k), "missing required key (or give `parts`)")
        return
    for k in ("mass", "size", "com", "inertia"):
        if k in ctx.given:
            raise ConfigError(join(path, k), "not with `parts`: each part has its own")
    names: dict[str, str] = {}
    for p, part in v["parts"].items():
        j = part.joint
        if j is not None:  # fixed ones too: each junction's topic is named after its joint
            if j.name in names:
                raise ConfigError(f"{path}.parts.{p}.joint.name", f"joint {j.name!r} is named twice")
            names[j.name] = p
    for g, grasp in v["grasps"].items():
        if grasp.part is not None and grasp.part not in v["parts"]:
            raise ConfigError(
                f"{path}.grasps.{g}.part", f"unknown part {grasp.part!r} (parts: {', '.join(v['parts'])})"
            )


def _grasps_on_the_body(v: dict[str, Any], path: str, ctx: Context) -> None:
    if v["parts"] is None:
        for g, grasp in v["grasps"].items():
            if grasp.part not in (None, SINGLE_BODY):
                raise ConfigError(f"{path}.grasps.{g}.part", "a single body has no parts (give `parts`)")


def _build_object(v: dict[str, Any], ctx: Context) -> ObjectSpec:
    single = v["parts"] is None
    return ObjectSpec(
        v.get("mass"),
        v.get("size"),
        v["com"] if single else None,
        v["inertia"] if single else None,
        v["initial_pose"],
        v["grasps"],
        v["parts"],
    )


OBJECT = Section.of(ObjectSpec, checks=(_body_or_parts, _grasps_on_the_body), build=_build_object)


def every_part_grasped(values: dict[str, Any], path: str, ctx: Context) -> None:
    """The memo's rank condition (2.1, assumption (3)): G has full rank only if every
    part that moves on its own carries a grasping arm (a part fixed to another shares
    its arms). The arms starting cooperative must then hold every such part too."""
    obj, arms = values["object"], values["arms"]
    tree = obj.tree
    on = {b: [] for b in tree.bodies}
    for a, spec in arms.items():
        on[tree.body_of(obj.grasp_part(spec.grasp))].append(a)
    starting = {a for a, spec in arms.items() if spec.start_mode == "cooperative"}
    for body, held_by in on.items():
        where = "object" if obj.parts is None else f"object.parts.{body}"
        if not held_by:
            raise ConfigError(
                where,
                f"no arm grasps part {body!r}: every part that moves needs at least one arm, else G loses rank "
                "(memo 2.1)",
            )
        if starting and not starting & set(held_by):
            raise ConfigError(
                where,
                f"no arm starting cooperative grasps part {body!r}: the starting group must hold every part "
                f"(its arms: {', '.join(held_by)})",
            )


def waypoint_joint_check(obj: ObjectSpec, joints: dict[str, float], path: str) -> None:
    """Each waypoint's joint coordinate inside the joint's limits (min-jerk segments stay between
    their ends, so the whole path does)."""
    for j in obj.tree.joints:
        lim = j.limits
        x = joints[j.name]
        if lim is not None and not lim[0] <= x <= lim[1]:
            raise ConfigError(
                f"{path}.{j.name}",
                f"{fmt_number(x)} {j.unit} is outside the joint's limits [{fmt_number(lim[0])}, {fmt_number(lim[1])}]",
            )
