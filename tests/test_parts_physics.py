"""Parts-matching objects in closed loop: the joint coordinates' error obeys
edd + K_v ed + K_p e = 0 (22) in PyBullet; the shipped scenarios track as the issue
asks, measured against PyBullet's state; and the memo's own example, a nut turning
on a bolt (a helical joint PyBullet lacks), in the ROS-free core: the coordinator's
law and estimator driving the object's own Pinocchio forward dynamics under the
commanded contact wrenches."""

from __future__ import annotations

import json
import os
import subprocess

import numpy as np
import pinocchio as pin
import pytest

from conftest import REPO, scenario_path
from coord_bringup.direct_run import run
from coord_common.config import load_scenario
from coord_common.config.objects import OBJECT
from coord_common.config.readers import Context
from coord_common.object_model import ObjectModel, estimate_parts_state, root_configuration, root_pose
from coord_common.trajectory import JointTrajectory, SE3Trajectory
from coord_coordinator.coordinator_law import CoordinatorLaw

GRAVITY = np.array([0.0, 0.0, -9.81])
TURN = 2.0 * np.pi
PITCH = 0.0015 / TURN  # an M10 thread: 1.5 mm per turn


def predicted_error(e0: float, t: np.ndarray, kp: float, kv: float) -> np.ndarray:
    """edd + kv ed + kp e = 0 from e(0) = e0, ed(0) = 0, critically damped."""
    assert abs(kv * kv - 4 * kp) < 1e-9
    w = kv / 2
    return e0 * (1 + w * t) * np.exp(-w * t)


# ---------------------------------------------------------------------- in PyBullet
@pytest.mark.slow
@pytest.mark.parametrize(
    "name, joint, start, target",
    [("hinged_fold", "hinge", 0.0, 0.02), ("telescoping_slide", "extension", 0.01, 0.015)],
)
def test_joint_error_decays_as_the_closed_loop_equation_predicts(name, joint, start, target):
    scn0 = load_scenario(scenario_path(name))
    w0 = scn0.waypoints[0]
    part = scn0.object.tree.joint_part[joint]
    hold = (
        f"trajectory.waypoints=[{{time: 0.0, position: {w0.position.tolist()}, rpy: {w0.rpy.tolist()}, "
        f"joints: {{{joint}: {target}}}}}]"
    )
    scn = load_scenario(scenario_path(name), [hold, f"object.parts.{part}.joint.initial={start}"])
    # No transport delay: (22) is the law's own closed loop.
    log, report = run(scn, duration=0.6, command_delay_steps=0)
    A = log.arrays()
    t, e = A["t"], A["joint_pos"][:, 0] - A["joint_des"][:, 0]
    e0 = start - target
    pred = predicted_error(e0, t, scn.controller.joint_kp[0], scn.controller.joint_kv[0])
    # Seen: 0.6 % of e0 for the hinge and for the slide (the time step, as for the rigid object's rotation).
    assert np.abs(e - pred).max() < 0.01 * abs(e0), np.abs(e - pred).max() / abs(e0)
    assert abs(e[-1]) < 0.02 * abs(e0)
    # The root is not disturbed by the joint's transient (decoupled by M_o in (41)).
    assert report["max_position_error_m"] < 1e-4 and report["max_orientation_error_rad"] < 1e-3


def _within_bounds(r: dict, scn) -> None:
    assert r["missed_steps"] == 0 and r["torque_saturation_fraction"] == 0.0
    assert r["rms_position_error_m"] <= 1e-4 and r["rms_orientation_error_rad"] <= 1e-3
    for j, unit in zip(scn.object.joint_names, (jt.unit for jt in scn.object.tree.joints)):
        bound = 1e-3 if unit == "rad" else 1e-4
        assert r["joint_error_rms"][j] <= bound, (j, r["joint_error_rms"][j])
        assert r["estimate_joint_error_rms"][j] <= bound / 10
    assert r["estimate_rms_position_error_m"] <= 1e-5 and r["estimate_rms_orientation_error_rad"] <= 1e-4
    if r["internal_force_commanded_N"] > 0.0:
        assert abs(r["internal_force_measured_N"] / r["internal_force_commanded_N"] - 1.0) <= 0.01


@pytest.mark.slow
@pytest.mark.parametrize("name", ["telescoping_slide", "three_arm_hinge"])
def test_parts_scenarios_track_in_physics(name):
    scn = load_scenario(scenario_path(name))
    _, r = run(scn)
    _within_bounds(r, scn)
    assert r["estimate_samples"] == r["steps"]


@pytest.mark.slow
def test_hinged_fold_through_the_multi_process_graph(tmp_path):
    """scripts/launch_graph.sh: one process per node over DDS, lockstep; checked from its report."""
    out = tmp_path / "hinged_fold"
    res = subprocess.run(
        ["bash", os.path.join(REPO, "scripts", "launch_graph.sh"), scenario_path("hinged_fold"), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    r = json.loads((out / "report.json").read_text())
    scn = load_scenario(scenario_path("hinged_fold"))
    assert r["runner"] == "graph" and r["steps"] == 8000 and r["n_arms"] == 2
    _within_bounds(r, scn)
    assert r["joint_units"] == {"hinge": "rad"} and r["estimate_samples"] >= 7990
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header[-2:] == ["hinge_q", "hinge_q_des"]
    hinge = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1)[:, -2]
    assert hinge[-1] == pytest.approx(np.pi / 3, abs=1e-3)  # folded 60 degrees
    assert (out / "tracking.png").stat().st_size > 0


# ---------------------------------------------------------------------- the helical case, ROS-free
def nut_on_bolt() -> ObjectModel:
    """The memo's Figure 1: a bolt (the root), a nut on its thread (helical), and a plate
    sliding on its shank (prismatic), each held by one arm (grasp frames only here)."""
    spec = OBJECT.read(
        {
            "initial_pose": {},
            "parts": {
                "bolt": {"mass": 0.2, "size": [0.016, 0.016, 0.12], "center": [0.0, 0.0, -0.05]},
                "nut": {
                    "mass": 0.05,
                    "size": [0.03, 0.03, 0.012],
                    "joint": {  # a right-hand thread down the shank: it turns and advances along -z
                        "name": "thread",
                        "parent": "bolt",
                        "type": "helical",
                        "axis": [0.0, 0.0, -1.0],
                        "pitch": PITCH,
                    },
                },
                "plate": {
                    "mass": 0.5,
                    "size": [0.12, 0.12, 0.006],
                    "joint": {
                        "name": "slide",
                        "parent": "bolt",
                        "type": "prismatic",
                        "origin": {"position": [0.0, 0.0, -0.02]},
                        "axis": [0.0, 0.0, -1.0],
                    },
                },
            },
            "grasps": {
                "bolt_head": {"part": "bolt", "position": [0.0, 0.0, 0.01], "rpy": [np.pi, 0.0, 0.0]},
                "nut_side": {"part": "nut", "position": [0.015, 0.0, 0.0], "rpy": [0.0, -np.pi / 2, 0.0]},
                "plate_edge": {"part": "plate", "position": [0.0, -0.06, 0.0], "rpy": [-np.pi / 2, 0.0, 0.0]},
            },
        },
        "object",
        Context(),
    )
    return ObjectModel.from_spec(spec, GRAVITY)


def test_a_nut_turning_on_a_bolt_in_the_core():
    """x = bolt pose, the nut's turn angle on the thread, the plate's slide (nv = 8). The
    bolt is lifted and turned while the nut screws 3 turns on and the plate slides 1 cm.
    Each step: the contact states (grasp poses and twists) of the true state go through
    the coordinator's estimator, its law gives F_s, and the object's forward dynamics
    M_o xdd + N_o = G F_s (3) are integrated. Tracking, and the helix, hold."""
    obj = nut_on_bolt()
    assert obj.nv == 8 and obj.joint_names == ["thread", "slide"]
    truth = nut_on_bolt()
    R0 = np.eye(3)
    lift = SE3Trajectory(
        [0.0, 0.5, 3.0],
        [np.zeros(3), np.zeros(3), np.array([0.0, 0.0, 0.1])],
        [R0, R0, pin.exp3(np.array([0.0, 0.0, 0.5]))],
    )
    joints = JointTrajectory([0.0, 0.5, 3.0], np.array([[0.0, 0.0], [0.0, 0.0], [3 * TURN, 0.01]]))
    law = CoordinatorLaw(
        obj, lift, np.full(6, 400.0), np.full(6, 40.0), np.eye(18), None, joints, [400.0, 400.0], [40.0, 40.0]
    )
    dt = 1e-3
    offset = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.05, 0.0])  # the nut starts 0.05 rad off
    q = pin.integrate(truth.model, np.concatenate([root_configuration(np.zeros(3), R0), [0.0, 0.0]]), offset)
    v = np.zeros(8)
    worst_root, worst_joint, last_q, errors = 0.0, np.zeros(2), None, []
    for k in range(3500):
        t = k * dt
        truth.update(q, v)
        tools = [X.copy() for X in truth.grasp_poses()]
        twists = [truth.grasp_map()[:, 6 * i : 6 * i + 6].T @ v for i in range(3)]
        q_est, v_est = estimate_parts_state(obj, tools, twists, last_q)
        last_q = q_est
        np.testing.assert_allclose(q_est[7:], q[7:], atol=1e-9)
        out = law.compute(t, q_est, v_est)
        # The nut's pose is the helix: rotation angle and axial travel in step, by construction.
        M = (truth.data.oMi[1] * truth.model.jointPlacements[2]).inverse() * truth.data.oMi[2]
        assert M.translation[2] == pytest.approx(-PITCH * q[7], abs=1e-12)
        xdd = np.linalg.solve(truth.mass_matrix(), truth.grasp_map() @ out.f_s - truth.nonlinear_effects())
        errors.append(out.error[6])
        if t > 0.5:
            worst_root = max(worst_root, np.abs(out.error[:6]).max())
            worst_joint = np.maximum(worst_joint, np.abs(out.error[6:]))
        q = pin.integrate(truth.model, q, dt * v + 0.5 * dt * dt * xdd)  # xdd held over the step
        v = v + dt * xdd
    p_end, R_end = root_pose(q)
    np.testing.assert_allclose(p_end, [0.0, 0.0, 0.1], atol=1e-6)
    assert q[7] == pytest.approx(3 * TURN, abs=1e-5) and q[8] == pytest.approx(0.01, abs=1e-7)
    assert worst_root < 1e-5 and np.all(worst_joint < 1e-4), (worst_root, worst_joint)
    # The nut's start offset decays as (22) predicts (semi-implicit Euler at 1 ms: within 2 %).
    tt = np.arange(200) * dt
    np.testing.assert_allclose(errors[:200], predicted_error(0.05, tt, 400.0, 40.0), atol=0.02 * 0.05)
