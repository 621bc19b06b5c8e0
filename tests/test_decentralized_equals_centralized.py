"""The decentralized split (40)-(44) reproduces the centralized law (17) with
M_h, N_h of (15)-(16): for random states of 2 and 3 arms, 6 and 7 joints (objects
with joints between parts: tests/test_parts.py)."""

from __future__ import annotations

import os

import numpy as np
import pinocchio as pin
import pytest

from conftest import REPO
from coord_common.arm_law import PostureGains, arm_torque
from coord_common.arm_model import ArmModel
from coord_common.config import ArmSpec, ObjectSpec, PoseSpec, box_inertia, load_robots
from coord_common.object_model import ObjectModel, root_configuration
from coord_common.trajectory import SE3Trajectory
from coord_coordinator.centralized import centralized_torque
from coord_coordinator.coordinator_law import CoordinatorLaw

ROBOTS = load_robots(os.path.join(REPO, "config", "robots", "robots.yaml"))
GRAVITY = np.array([0.0, 0.0, -9.81])


def random_arms(rng, robot: str, k: int, damping: float = 1e-6):
    """k arms of one robot at random bases and states, with random posture targets."""
    arms, postures = [], []
    for i in range(k):
        spec = ArmSpec(
            f"arm{i}",
            ROBOTS[robot],
            PoseSpec(rng.uniform(-1, 1, 3), rng.uniform(-np.pi, np.pi, 3)),
            f"g{i}",
            np.zeros(len(ROBOTS[robot].torque_limits)),
        )
        arm = ArmModel(spec, GRAVITY)
        arm.update(pin.randomConfiguration(arm.model), rng.normal(size=arm.n))
        arms.append(arm)
        postures.append(PostureGains(rng.normal(size=arm.n), 25.0, 10.0, damping))
    return arms, postures


def random_setup(rng, robot: str, k: int, damping: float = 1e-6):
    arms, postures, grasps = [], [], {}
    for i in range(k):
        spec = ArmSpec(
            f"arm{i}",
            ROBOTS[robot],
            PoseSpec(rng.uniform(-1, 1, 3), rng.uniform(-np.pi, np.pi, 3)),
            f"g{i}",
            np.zeros(len(ROBOTS[robot].torque_limits)),
        )
        arm = ArmModel(spec, GRAVITY)
        q = pin.randomConfiguration(arm.model)
        arm.update(q, rng.normal(size=arm.n))
        arms.append(arm)
        postures.append(PostureGains(rng.normal(size=arm.n), 25.0, 10.0, damping))
        grasps[f"g{i}"] = PoseSpec(rng.uniform(-0.3, 0.3, 3), rng.uniform(-np.pi, np.pi, 3))
    mass, size = 4.0, np.array([0.4, 0.2, 0.2])
    obj = ObjectModel.from_spec(
        ObjectSpec(
            mass,
            size,
            np.array([0.01, -0.02, 0.03]),
            box_inertia(mass, size),
            PoseSpec(np.zeros(3), np.zeros(3)),
            grasps,
        ),
        GRAVITY,
    )
    A = rng.normal(size=(6 * k, 6 * k))
    P = A @ A.T + np.eye(6 * k)
    R_d = pin.exp3(rng.normal(size=3))
    traj = SE3Trajectory([0.0, 1.0], [np.zeros(3), rng.normal(size=3)], [np.eye(3), R_d])
    pairs = [(0, 1, 20.0)] + ([(1, 2, 7.0)] if k > 2 else [])
    law = CoordinatorLaw(obj, traj, np.full(6, 400.0), np.full(6, 40.0), P, pairs)
    return arms, postures, law


@pytest.mark.parametrize("robot", ["ur5e", "iiwa14"])
@pytest.mark.parametrize("k", [2, 3])
def test_stacked_arm_torques_equal_the_centralized_law(robot, k):
    rng = np.random.default_rng(100 * k + len(robot))
    for _ in range(10):
        arms, postures, law = random_setup(rng, robot, k)
        q_o = root_configuration(rng.normal(size=3), pin.exp3(rng.normal(size=3)))
        v_o = rng.normal(size=6)
        out = law.compute(float(rng.uniform(0.0, 1.0)), q_o, v_o)
        assert np.linalg.norm(out.f_internal) > 1.0  # the squeeze term is exercised
        tau_dec = np.concatenate(
            [
                arm_torque(a, out.psi[6 * i : 6 * i + 6], out.f_s[6 * i : 6 * i + 6], p)
                for i, (a, p) in enumerate(zip(arms, postures))
            ]
        )
        tau_cen = centralized_torque(arms, law.model, out.accel, law.P, out.f_internal, postures)
        scale = max(1.0, np.abs(tau_cen).max())
        np.testing.assert_allclose(tau_dec, tau_cen, rtol=0.0, atol=1e-9 * scale)


def closed_chain_accelerations(arms, obj, tau):
    """The constrained dynamics of arms, object and rigid grasps as one KKT system,
    solved for (thetadd, xdd, lambda), lambda the wrenches the arms apply to the object:

        M_i thetadd_i + N_i = tau_i - J_i^T lambda_i     (each arm, (6))
        M_o xdd + N_o = G lambda                          (the object, (3))
        J_i thetadd_i + Jd_i thetad_i = (G^T xdd + (d/dt G^T) xd)_i   (rigid grasps, (9)-(10))

    Nothing of the law is used: only the models' M, N, J, drift."""
    n = [a.n for a in arms]
    nt, k, nx = sum(n), len(arms), obj.nv
    G = obj.grasp_map()
    size = nt + nx + 6 * k
    A = np.zeros((size, size))
    b = np.zeros(size)
    r = 0
    for i, a in enumerate(arms):
        A[r : r + a.n, r : r + a.n] = a.M
        A[r : r + a.n, nt + nx + 6 * i : nt + nx + 6 * i + 6] = a.J.T
        b[r : r + a.n] = tau[r : r + a.n] - a.N
        r += a.n
    A[nt : nt + nx, nt : nt + nx] = obj.mass_matrix()
    A[nt : nt + nx, nt + nx :] = -G
    b[nt : nt + nx] = -obj.nonlinear_effects()
    r = 0
    for i, a in enumerate(arms):
        rows = slice(nt + nx + 6 * i, nt + nx + 6 * i + 6)
        A[rows, r : r + a.n] = a.J
        A[rows, nt : nt + nx] = -G[:, 6 * i : 6 * i + 6].T
        b[rows] = obj.grasp_drift()[6 * i : 6 * i + 6] - a.Jdot_qdot
        r += a.n
    sol = np.linalg.solve(A, b)
    return sol[:nt], sol[nt : nt + nx], sol[nt + nx :]


@pytest.mark.parametrize("robot", ["ur5e", "iiwa14"])
@pytest.mark.parametrize("k", [2, 3])
def test_decentralized_torques_drive_the_closed_chain_as_commanded(robot, k):
    """Physics, not algebra: under the stacked torques of (44) the closed chain's own
    constrained dynamics give the object the commanded acceleration a, the grasps
    transmit F_s, and each redundant arm's joint acceleration is the one nearest
    (in the M metric) to its posture acceleration among those giving psi."""
    rng = np.random.default_rng(7 * k + len(robot))
    for _ in range(10):
        # Undamped inverses: the damping that guards singularities bends psi slightly.
        arms, postures, law = random_setup(rng, robot, k, damping=0.0)
        q_o = root_configuration(rng.normal(size=3), pin.exp3(rng.normal(size=3)))
        out = law.compute(float(rng.uniform(0.0, 1.0)), q_o, rng.normal(size=6))
        tau = np.concatenate(
            [
                arm_torque(a, out.psi[6 * i : 6 * i + 6], out.f_s[6 * i : 6 * i + 6], p)
                for i, (a, p) in enumerate(zip(arms, postures))
            ]
        )
        qdd, xdd, lam = closed_chain_accelerations(arms, law.model, tau)
        np.testing.assert_allclose(xdd, out.accel, rtol=0.0, atol=1e-7 * max(1.0, np.abs(out.accel).max()))
        np.testing.assert_allclose(lam, out.f_s, rtol=0.0, atol=1e-7 * max(1.0, np.abs(out.f_s).max()))
        r = 0
        for i, (a, p) in enumerate(zip(arms, postures)):
            qdd_i = qdd[r : r + a.n]
            r += a.n
            rhs = out.psi[6 * i : 6 * i + 6] - a.Jdot_qdot
            np.testing.assert_allclose(a.J @ qdd_i, rhs, rtol=0.0, atol=1e-7 * max(1.0, np.abs(rhs).max()))
            if a.n > 6:  # min (qdd - qdd0)^T M (qdd - qdd0) s.t. J qdd = rhs, as its own KKT system
                qdd0 = -p.kp * (a.q - p.rest) - p.kv * a.v
                K = np.block([[a.M, a.J.T], [a.J, np.zeros((6, 6))]])
                nearest = np.linalg.solve(K, np.concatenate([a.M @ qdd0, rhs]))[: a.n]
                np.testing.assert_allclose(qdd_i, nearest, rtol=0.0, atol=1e-6 * max(1.0, np.abs(nearest).max()))
