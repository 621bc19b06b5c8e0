"""The decentralized split (40)-(44) reproduces the centralized law (17) with
M_h, N_h of (15)-(16): for random states of 2 and 3 arms, 6 and 7 joints."""

from __future__ import annotations

import os

import numpy as np
import pinocchio as pin
import pytest

from conftest import REPO
from coord_arm_module.arm_law import PostureGains, arm_torque
from coord_common.arm_model import ArmModel
from coord_common.config import ArmSpec, ObjectSpec, PoseSpec, box_inertia, load_robots
from coord_common.object_model import ObjectModel, root_configuration
from coord_common.trajectory import SE3Trajectory
from coord_coordinator.centralized import centralized_torque
from coord_coordinator.coordinator_law import CoordinatorLaw

ROBOTS = load_robots(os.path.join(REPO, "config", "robots", "robots.yaml"))
GRAVITY = np.array([0.0, 0.0, -9.81])


def random_setup(rng, robot: str, k: int):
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
        postures.append(PostureGains(rng.normal(size=arm.n), 25.0, 10.0, 1e-6))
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
