"""Comparing two runs' time series bit for bit (coord_eval.series), and the bad
messages of coord_bringup.bad_input: each is refused by the check it is meant for."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coord_bringup.bad_input import FUTURE_NS, ArmSeen, flood_plan, huge_psi_command, nan_command
from coord_eval.series import compare_series, message_values
from coord_ros.cdr import encode_float64_array
from coord_ros.ros_io import COMMAND, CONTACT_STATE, msg_to_command


def v(*x):
    return np.array(x, dtype=float)


def test_identical_series_do_not_differ():
    a = {"/t": [(0, v(1, 2)), (1, v(3, math.nan))]}
    b = {"/t": [(1, v(3, math.nan)), (0, v(1, 2))]}  # another order; NaN where NaN
    r = compare_series(a, b)
    assert r["differing"] == 0 and r["max_abs_diff"] == 0.0
    assert r["topics"]["/t"] == {"samples": [2, 2], "differing": 0, "unpaired": 0, "max_abs_diff": 0.0}


def test_a_last_bit_counts_and_the_difference_is_measured():
    x = 0.1
    a = {"/t": [(0, v(x, 1.0)), (1, v(2.0, 2.0))]}
    b = {"/t": [(0, v(np.nextafter(x, 1.0), 1.0)), (1, v(2.0, 2.5))]}
    r = compare_series(a, b)
    assert r["differing"] == 2
    assert r["max_abs_diff"] == pytest.approx(0.5)


def test_unpaired_samples_shapes_and_nans_differ():
    a = {"/t": [(0, v(1.0)), (1, v(1.0)), (2, v(1.0, 2.0))], "/u": [(0, v(math.nan))]}
    b = {"/t": [(0, v(1.0)), (2, v(1.0))], "/u": [(0, v(0.0))], "/w": [(5, v())]}
    r = compare_series(a, b)
    t = r["topics"]
    assert t["/t"]["unpaired"] == 1 and t["/t"]["differing"] == 2  # stamp 1 missing, stamp 2 another shape
    assert t["/u"]["differing"] == 1 and t["/u"]["max_abs_diff"] == math.inf
    assert t["/w"] == {"samples": [0, 1], "differing": 1, "unpaired": 1, "max_abs_diff": None}
    assert r["differing"] == 4


def test_several_samples_at_one_stamp_pair_in_a_fixed_order():
    a = {"/t": [(0, v(1.0)), (0, v(2.0))]}
    b = {"/t": [(0, v(2.0)), (0, v(1.0))]}
    assert compare_series(a, b)["differing"] == 0


def test_message_values_of_a_float_array():
    assert message_values("std_msgs/msg/Float64MultiArray", encode_float64_array([1.0, 2.0])).tolist() == [1.0, 2.0]


def test_bad_commands_use_the_command_layout():
    ns, psi, f_s, _ = msg_to_command(huge_psi_command(5))
    assert ns == 5 and psi.tolist() == [1e12] * 6 and f_s.tolist() == [0.0] * 6
    assert list(nan_command(5).name) == list(COMMAND)


def test_the_flood_plan_covers_each_arm_and_nothing_is_plausible_now():
    seen = {a: ArmSeen([f"{a}_j{i}" for i in range(7)], [0.0] * 7, 10**6) for a in ("left", "right")}
    plan = flood_plan(seen)
    names = [t.name for t in plan]
    assert len(names) == len(set(names)) == 18
    for a in ("left", "right"):
        for t in ("joint_states", "command", "effort_controller/commands", "contact_state", "capacity", "mode"):
            assert f"{a}/{t}" in names
    assert "coordinator/group" in names and "/clock" in names
    expected = {"joint_states": None, "contact_state": list(CONTACT_STATE), "command": list(COMMAND)}
    for t in plan:
        assert t.messages, t.name
        kind = t.name.split("/")[-1]
        if kind not in expected:
            continue
        for m in t.messages:
            ns = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
            layout = expected[kind] or seen[t.name.split("/")[0]].joint_names
            refused = (
                ns >= FUTURE_NS
                or not all(math.isfinite(x) for x in m.position)
                or any(abs(x) >= 1e12 for x in m.position)
                or list(m.name) != layout
            )
            assert refused, (t.name, m)
