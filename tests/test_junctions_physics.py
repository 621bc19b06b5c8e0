"""Junctions in closed loop on PyBullet (memo 3.3, Figures 6-7): plate_and_bolt in every
squeeze mode and with every load-sharing option, checked against the numbers the issue
asks for; the model mode through the multi-process graph, from its report; and the graph
against the direct runner in measured mode, where the sensed junction wrench is on the
control path."""

from __future__ import annotations

import json
import os
import subprocess

import numpy as np
import pytest

from conftest import REPO, scenario_path
from coord_bringup.direct_run import run
from coord_common.config import load_scenario

pytestmark = pytest.mark.slow

PLATE = scenario_path("plate_and_bolt")
F_I = 5.0


def squeeze(mode: str) -> str:
    return f"controller.squeeze=[{{junction: seat, force: {F_I}, axis: [1.0, 0.0, 0.0], mode: {mode}}}]"


RUNS = {
    "constant": [squeeze("constant")],
    "margin": [squeeze("margin")],
    "model": [squeeze("model")],
    "measured": [squeeze("measured")],
    "part_mass": [squeeze("constant"), "distribution.weights=part_mass"],
    "junction": [squeeze("constant"), "distribution.method=junction"],
}


@pytest.fixture(scope="module")
def runs():
    """Each configuration once, through 4 s (both moves along the junction and their holds)."""
    out = {}
    for name, overrides in RUNS.items():
        log, report = run(load_scenario(PLATE, overrides), duration=4.0)
        out[name] = (log, report)
    return out


def _seat(r: dict, key: str):
    return r[key]["seat"]


def _tracks(r: dict) -> None:
    assert r["missed_steps"] == 0 and r["torque_saturation_fraction"] == 0.0
    assert r["rms_position_error_m"] <= 1e-4 and r["rms_orientation_error_rad"] <= 1e-3


def test_constant_mode_lets_the_junction_go_into_tension_where_the_memo_says(runs):
    """(36)-(39) as written: exact at rest, and under acceleration towards the light plate its arm
    pulls the plate off the bolt: tension while a_x > f_I / (m/2 - m_plate) = 5 / 1.75 m/s²."""
    log, r = runs["constant"]
    _tracks(r)
    assert _seat(r, "junction_force_min_N") < 0.0 < _seat(r, "junction_tension_fraction")
    A = log.arrays()
    t = A["t"]
    compression = A["junction_meas"][:, 0, 0]
    start = (t > 0.1) & (t < 0.5)  # at rest before the lift: exact
    assert np.abs(compression[start] - F_I).max() < 1e-3
    at_rest = A["quasi_static"].astype(bool) & (t > 0.1)  # the path at rest (the object still settles)
    assert np.sqrt(np.mean((compression[at_rest] - F_I) ** 2)) < 0.01 * F_I
    tension = t[compression < 0.0]
    # The accelerating half of the move towards the plate, and the braking half of the way back.
    assert np.all(((tension > 2.0) & (tension < 2.25)) | ((tension > 3.25) & (tension < 3.5))), tension
    assert ((tension > 2.0) & (tension < 2.25)).any() and ((tension > 3.25) & (tension < 3.5)).any()


def test_margin_mode_never_lets_go(runs):
    _, r = runs["margin"]
    _tracks(r)
    assert _seat(r, "junction_tension_fraction") == 0.0
    assert _seat(r, "junction_force_min_N") > F_I  # the peak inertial force is a bound: it over-squeezes


def test_model_mode_holds_the_squeeze_whatever_the_acceleration(runs):
    _, r = runs["model"]
    _tracks(r)
    assert _seat(r, "junction_force_rms_error_N") <= 0.02 * F_I
    assert _seat(r, "junction_tension_fraction") == 0.0
    # The coordinator's prediction against PyBullet's sensor, aligned with its command: within 1 %.
    assert _seat(r, "junction_prediction_rms_error_N") <= 0.01 * F_I


def test_measured_mode_corrects_from_the_sensor(runs):
    _, r = runs["measured"]
    _tracks(r)
    assert _seat(r, "junction_force_rms_error_N") <= 0.05 * F_I
    assert _seat(r, "junction_tension_fraction") == 0.0


def test_every_option_leaves_the_motion_as_it_is(runs):
    """G F_s = f in every case: the tracking is the same to the micrometre."""
    errors = [runs[n][1]["rms_position_error_m"] for n in RUNS]
    assert max(errors) - min(errors) < 1e-6, errors


def test_load_sharing_for_the_joint(runs):
    """Memo 3.2, example (1): shares in the ratio of the part masses spare the junction the shear
    that an even split sends through it; the junction split (beyond the memo) leaves it only the
    squeeze, at rest and in motion, at least as low as both."""
    even, masses, relief = (runs[n][1] for n in ("constant", "part_mass", "junction"))
    for r in (masses, relief):
        _tracks(r)
    for phase in ("at_rest", "in_motion"):
        shear = {n: _seat(r, f"junction_shear_rms_{phase}_N") for n, r in (("even", even), ("masses", masses),
                                                                           ("relief", relief))}
        moment = {n: _seat(r, f"junction_moment_rms_{phase}_Nm") for n, r in (("even", even), ("masses", masses),
                                                                              ("relief", relief))}
        assert shear["masses"] < 0.1 * shear["even"], (phase, shear)
        assert shear["relief"] <= min(shear["even"], shear["masses"]), (phase, shear)
        assert moment["relief"] <= min(moment["even"], moment["masses"]), (phase, moment)
    assert _seat(relief, "junction_force_rms_error_N") <= 0.02 * F_I


def test_plate_and_bolt_in_model_mode_through_the_multi_process_graph(tmp_path):
    """scripts/launch_graph.sh: one process per node over DDS, lockstep; checked from its report."""
    out = tmp_path / "plate_and_bolt"
    res = subprocess.run(
        ["bash", os.path.join(REPO, "scripts", "launch_graph.sh"), PLATE, "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    r = json.loads((out / "report.json").read_text())
    assert r["runner"] == "graph" and r["steps"] == 5500 and r["recording"]["complete"]
    _tracks(r)
    assert _seat(r, "junction_squeeze_mode") == "model" and _seat(r, "junction_force_commanded_N") == F_I
    assert _seat(r, "junction_force_rms_error_N") <= 0.02 * F_I
    assert _seat(r, "junction_tension_fraction") == 0.0 and _seat(r, "junction_force_min_N") > 0.0
    assert _seat(r, "junction_prediction_rms_error_N") <= 0.01 * F_I
    for f in ("junction.png", "junctions.csv", "timeseries.csv"):
        assert (out / f).stat().st_size > 0
    header = (out / "junctions.csv").read_text().splitlines()[0].split(",")
    assert header[:2] == ["t", "seat_meas_fx"] and header[-1] == "squeeze0_seat_command"


@pytest.mark.parametrize("mode", ["measured", "margin"])
def test_graph_equals_direct_with_the_junction_sensor_on_the_control_path(mode, tmp_path):
    """Measured mode: the bridge publishes the junction's wrench with the joint states and the
    coordinator's step waits for it; the direct runner hands it over synchronously. Margin mode:
    the path's peak is sampled once, before the run (a group's law made mid-run for the leave
    check had sampled it again, and the arms held while they waited). 2 s of plate_and_bolt:
    never a hold, and the same time series and junction series, to the last bit."""
    from coord_bringup.direct_run import main as direct_main
    from coord_bringup.graph import run_in_process
    from coord_ros.bag import bag_topics

    overrides = ["duration=2.0", squeeze(mode)]
    graph = tmp_path / "graph"
    seen: dict = {}
    report = run_in_process(PLATE, overrides, str(graph), timeout_s=300, inspect=seen.update)
    assert report["missed_steps"] == 0
    holds = {k: n.core.hold_steps for k, n in seen.items() if k.startswith("arm_module_")}
    assert len(holds) == 2 and all(h == {} for h in holds.values()), holds
    topics = bag_topics(graph / "bag")
    assert topics["/object/seat/wrench"].count == report["steps"] + 1
    assert topics["/coordinator/junction_wrenches"].count >= report["steps"]
    direct = tmp_path / "direct"
    assert direct_main([PLATE, "--out", str(direct), *sum((["--set", o] for o in overrides), [])]) == 0
    for name in ("timeseries.csv", "junctions.csv"):
        a = np.loadtxt(graph / name, delimiter=",", skiprows=1)
        b = np.loadtxt(direct / name, delimiter=",", skiprows=1)
        assert a.shape == b.shape
        np.testing.assert_array_equal(a, b)
