"""Junctions: the wrench each object joint transmits from its parent part to its child
(memo 3.2 example (1); 3.3, eqs. (36)-(39), Figures 5-7).

Every joint between two parts (fixed, revolute, prismatic, helical) is a junction,
named as the joint. Its frame is the child part's frame, which is the joint frame and
moves with the child (docs/parts.md). A junction's wrench [f; m] is the one the parent
part applies to the child part and everything hanging from it, at the junction frame's
origin, in its axes (N, N*m). Along a squeeze axis u (junction axes, from the parent
into the child) the compression is u . f: positive presses the parts together, negative
pulls them apart (tension).

The prediction is the child side's Newton-Euler with the grasp wrenches as external
forces. For a moving joint it is Pinocchio's transmitted force `data.f[j]` after RNEA
with those external forces. A fixed part is merged into its parent's body in
ObjectModel, so a fixed junction's wrench is the child's rigid cluster's own
Newton-Euler: its inertia times the body's acceleration (gravity included), the grasps
on it, and the forces of the moving joints that hang from it (docs/junctions.md).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from coord_common.config import ObjectTree
from coord_common.linalg import solve
from coord_common.object_model import (
    ObjectModel,
    root_acceleration_from_world,
    root_configuration,
    root_velocity_from_world,
)
from coord_common.trajectory import JointTrajectory, SE3Trajectory


@dataclass(frozen=True)
class Junction:
    """One object joint seen as a junction between its parent and child parts."""

    name: str  # the joint's name
    child: str
    parent: str
    type: str  # fixed | revolute | prismatic | helical
    axis: np.ndarray  # the joint's unit axis, junction axes (z for a fixed joint)
    body: int  # the Pinocchio joint that carries the child part
    placement: pin.SE3  # the junction (child part) frame in that body's frame
    below: frozenset[str]  # the child and every part below it
    child_side: tuple[str, ...]  # the child's rigid cluster below the junction
    parent_side: tuple[str, ...]  # the parent's rigid cluster, outside `below`
    cluster_inertia: pin.Inertia  # fixed only: the child's rigid cluster, in the body's frame
    hanging: tuple[int, ...]  # fixed only: moving Pinocchio joints whose parent part is in the cluster

    @property
    def moves(self) -> bool:
        return self.type != "fixed"


def junctions_of(obj: ObjectModel, tree: ObjectTree) -> list[Junction]:
    """Every joint of the object's tree, in declaration order, located in the model `obj`
    (built by ObjectModel.from_spec from that tree)."""
    out = []
    for name, part in tree.parts.items():
        j = part.joint
        if j is None:
            continue
        below = frozenset(tree.below(name))
        cluster, parent_side = tree.junction_sides(j.name)
        body, placement = obj.part_placements[name]
        inertia = pin.Inertia.Zero()
        hanging: list[int] = []
        if not j.moves:
            for p in cluster:
                _, X = obj.part_placements[p]
                inertia += X.act(obj.part_inertias[p])  # X: part frame in the body's frame
            for p in tree.joint_part.values():  # moving joints that hang from the cluster
                if tree.parts[p].joint.parent in cluster:
                    hanging.append(obj.part_placements[p][0])
        out.append(
            Junction(
                name=j.name,
                child=name,
                parent=j.parent,
                type=j.type,
                axis=j.unit_axis,
                body=body,
                placement=placement,
                below=below,
                child_side=tuple(cluster),
                parent_side=tuple(parent_side),
                cluster_inertia=inertia,
                hanging=tuple(hanging),
            )
        )
    return out


class JunctionModel:
    """Predicts each junction's wrench from the object's state, its acceleration and the
    grasp wrenches (6k: on the object, at the grasp origins, world axes), with its own
    Pinocchio data (the object model's cached quantities stay as they are)."""

    def __init__(self, obj: ObjectModel, tree: ObjectTree):
        self.obj = obj
        self.junctions = junctions_of(obj, tree)
        self.names = [j.name for j in self.junctions]
        self.index = {j.name: i for i, j in enumerate(self.junctions)}
        self.data = obj.model.createData()
        self._fext = [pin.Force.Zero() for _ in range(obj.model.njoints)]
        self._grasp_world: list[np.ndarray] = []

    def __len__(self) -> int:
        return len(self.junctions)

    def grasps_on(self, parts: Iterable[str]) -> list[int]:
        """Indices of the model's grasps that lie on any of `parts`."""
        parts = set(parts)
        return [i for i, p in enumerate(self.obj.grasp_parts) if p in parts]

    def acceleration(self, q: np.ndarray, v: np.ndarray, F: np.ndarray) -> np.ndarray:
        """The object's acceleration under the grasp wrenches F alone: M_o^-1 (G F - N_o) (3).
        Uses the object model's cached M_o, N_o and G: call obj.update(q, v) first."""
        o = self.obj
        return solve(o.mass_matrix(), o.grasp_map() @ F - o.nonlinear_effects())

    def locate(self, q: np.ndarray) -> None:
        """Place the junction frames and the grasps at configuration q (for `frames`,
        `squeeze_request` and `external_map`; `wrenches` does it too)."""
        m, d, o = self.obj.model, self.data, self.obj
        pin.forwardKinematics(m, d, q)
        self._grasp_world = [
            d.oMi[b].act(m.frames[f].placement.translation) for b, f in zip(o.grasp_bodies, o.grasp_ids)
        ]

    def wrenches(self, q: np.ndarray, v: np.ndarray, a: np.ndarray, F: np.ndarray) -> np.ndarray:
        """Each junction's wrench (rows, in junction order; [f; m] in the junction frame) when
        the object at (q, v) accelerates by a under the grasp wrenches F."""
        m, d, o = self.obj.model, self.data, self.obj
        self.locate(q)
        fext = self._fext
        for f in fext:
            f.setZero()
        local = []
        for i, b in enumerate(o.grasp_bodies):
            p = self._grasp_world[i]
            w = F[6 * i : 6 * i + 6]
            fb = d.oMi[b].actInv(pin.Force(w[:3], w[3:] + np.cross(p, w[:3])))  # at the world origin, then body
            local.append(fb)
            fext[b] = fext[b] + fb
        pin.rnea(m, d, q, v, a, fext)
        out = np.empty((len(self.junctions), 6))
        for r, J in enumerate(self.junctions):
            if J.moves:
                W = d.f[J.body]
            else:  # the child's rigid cluster: its own Newton-Euler in the body's frame
                vb = d.v[J.body]
                W = J.cluster_inertia * d.a_gf[J.body] + vb.cross(J.cluster_inertia * vb)
                for i in self.grasps_on(J.child_side):
                    W = W - local[i]
                for k in J.hanging:
                    W = W + d.liMi[k].act(d.f[k])
            out[r] = J.placement.actInv(W).vector
        return out

    def frames(self) -> list[pin.SE3]:
        """World poses of the junction frames (after `locate` or `wrenches`)."""
        d = self.data
        return [d.oMi[J.body] * J.placement for J in self.junctions]

    def external_map(self) -> np.ndarray:
        """D (6m x 6k) with W(F + dF) = W(F) + D dF at a fixed acceleration (after `wrenches`):
        minus each grasp wrench below a junction, moved to the junction frame."""
        k = self.obj.k
        D = np.zeros((6 * len(self.junctions), 6 * k))
        for r, (J, X) in enumerate(zip(self.junctions, self.frames())):
            for i in self.grasps_on(J.below):
                T = (X.inverse() * pin.SE3(np.eye(3), self._grasp_world[i])).toDualActionMatrix()
                D[6 * r : 6 * r + 6, 6 * i : 6 * i + 6] = -T
        return D

    def squeeze_request(self, junction: int, axis: np.ndarray) -> np.ndarray:
        """(36)-(39) at a junction (after `locate`): the grasp wrenches (6k) of a 1 N squeeze
        along `axis` (junction axes), at rest. The child side's grasps push the child towards
        the parent with f_u = -u, the parent side's push the parent towards the child with
        f_d = +u; each side's share is F_i = W_i^-1 f, W the transport from the grasps to the
        junction (the minimum-norm split when a side has several grasps). A side without a
        grasp of this model (the group's) gives no request (zeros)."""
        J, X = self.junctions[junction], self.frames()[junction]
        F = np.zeros(6 * self.obj.k)
        u = np.concatenate([X.rotation @ (axis / np.linalg.norm(axis)), np.zeros(3)])  # world axes, at the junction
        sides = [(self.grasps_on(J.child_side), -1.0), (self.grasps_on(J.parent_side), 1.0)]
        if any(not g for g, _ in sides):
            return F
        p_J = X.translation
        for g, sign in sides:
            # W_i: a wrench at grasp i (world axes) moved to the junction, as [f; m + (p_i - p_J) x f].
            W = np.hstack([pin.SE3(np.eye(3), self._grasp_world[i] - p_J).toDualActionMatrix() for i in g])
            Fi = np.linalg.pinv(W) @ (sign * u)
            for n, i in enumerate(g):
                F[6 * i : 6 * i + 6] = Fi[6 * n : 6 * n + 6]
        return F


def compression(wrench: np.ndarray, axis: np.ndarray) -> float:
    """u . f of a junction wrench [f; m] (junction axes): the squeeze it carries along the unit axis u."""
    return float(np.dot(axis, wrench[:3]))


def shear_and_moment(wrench: np.ndarray, axis: np.ndarray) -> tuple[float, float]:
    """The junction wrench's other components: the force across the axis and the moment's norm."""
    f = wrench[:3]
    return float(np.linalg.norm(f - np.dot(axis, f) * axis)), float(np.linalg.norm(wrench[3:]))


def junction_relief_split(
    G: np.ndarray, F0: np.ndarray, D: np.ndarray, target: np.ndarray, W0: np.ndarray
) -> np.ndarray:
    """Beyond the memo: the split F with G F = f that makes every junction carry only its
    target wrench, W0 + D (F - F0) = target, as nearly as the grasps allow, and of those
    the nearest to F0 (a split with G F0 = f, e.g. G_P^+ f). W0 is the junction wrench at F0.
    F = F0 + N z with N an orthonormal basis of null(G): the motion is untouched."""
    _, s, Vt = np.linalg.svd(G)
    rank = int(np.sum(s > 1e-10 * s[0]))
    N = Vt[rank:].T
    z = np.linalg.lstsq(D @ N, target - W0, rcond=1e-10)[0]
    return F0 + N @ z


def point_acceleration(v: pin.Motion, a: pin.Motion, r: np.ndarray) -> np.ndarray:
    """Classical acceleration of the body point r (body axes) from the body's spatial v and a."""
    w = v.angular
    return a.linear + np.cross(a.angular, r) + np.cross(w, v.linear + np.cross(w, r))


def peak_part_inertial_force(obj: ObjectModel, samples: Iterable[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> float:
    """max over the path of sum_p m_p |a_p|, a_p the classical acceleration of part p's CoM:
    the largest inertial force any load share in [0, 1] can send through a junction (memo 3.3,
    solution (3)). `samples` yields (q, v, vdot) along the desired path."""
    m, d = obj.model, obj.model.createData()
    peak = 0.0
    for q, v, a in samples:
        pin.forwardKinematics(m, d, q, v, a)
        total = 0.0
        for p, (b, X) in obj.part_placements.items():
            inertia = obj.part_inertias[p]
            r = X.act(inertia.lever)
            total += inertia.mass * float(np.linalg.norm(point_acceleration(d.v[b], d.a[b], r)))
        peak = max(peak, total)
    return peak


def part_mass_shares(tree: ObjectTree, grasp_parts: list[str]) -> np.ndarray:
    """Memo 3.2, example (1): the mass each grasp carries when the load shares follow the
    parts' masses. A part's mass is shared among the grasps on it; a part no grasp holds
    gives its mass to the nearest part up the tree that has one; an unheld root gives its
    own to the first held part below it (else to every grasp)."""
    held: dict[str, list[int]] = {}
    for i, p in enumerate(grasp_parts):
        held.setdefault(p, []).append(i)
    root_carrier = next((p for p in tree.below(tree.root) if p in held), None)
    out = np.zeros(len(grasp_parts))
    for name, part in tree.parts.items():
        carrier = name
        while carrier not in held and tree.parts[carrier].joint is not None:
            carrier = tree.parts[carrier].joint.parent
        if carrier not in held:
            carrier = root_carrier
        grasps = held[carrier] if carrier is not None else list(range(len(grasp_parts)))
        out[grasps] += part.mass / len(grasps)
    return out


def path_samples(
    trajectory: SE3Trajectory, joint_trajectory: JointTrajectory | None, dt: float
) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(q, v, vdot) of the desired path x_d(t), every dt from 0 to its end."""
    n = int(np.ceil(trajectory.end_time / dt)) + 1
    for k in range(n):
        t = k * dt
        d = trajectory.sample(t)
        q = root_configuration(d.position, d.rotation)
        v = root_velocity_from_world(d.rotation, d.velocity, d.angular_velocity)
        a = root_acceleration_from_world(d.rotation, v, d.acceleration, d.angular_acceleration)
        if joint_trajectory is not None:
            j = joint_trajectory.sample(t)
            q, v = np.concatenate([q, j.position]), np.concatenate([v, j.velocity])
            a = np.concatenate([a, j.acceleration])
        yield q, v, a
