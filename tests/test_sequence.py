"""The sequencer's core: which of a scenario's events are due, once each and in
order, and the bookkeeping of their outcomes."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import scenario_path
from coord_bringup.sequence import Sequence
from coord_common.config import load_scenario
from coord_common.trajectory import SE3Trajectory


@pytest.fixture
def handover():
    return load_scenario(scenario_path("handover"))


def test_events_come_due_once_and_in_order(handover):
    seq = Sequence(handover)
    assert seq.due(0.05) == []
    first = seq.due(0.1)
    assert [(e.arm, e.action) for e in first] == [("left", "target"), ("right", "target")]
    assert seq.due(0.1) == []  # each event once
    later = seq.due(1.0)  # everything up to 1.0 s, in time order
    assert [e.time for e in later] == sorted(e.time for e in later) and later[-1].time == 1.0
    assert not seq.finished
    seq.due(100.0)
    assert seq.next == len(handover.schedule) and not seq.finished  # nothing recorded yet


def test_outcomes_are_judged_against_the_expectation(handover):
    seq = Sequence(handover)
    events = seq.due(100.0)
    outs = [seq.record(e.time, e) for e in events]
    refused = [o for o, e in zip(outs, events) if e.expect == "refused"]
    assert len(refused) == 2
    for o in outs:
        o.success = o.expect == "ok"
    assert seq.finished and all(o.as_expected for o in outs)
    refused[0].success = True  # a request that should have been refused went through
    assert not refused[0].as_expected
    entry = refused[0].report_entry()
    assert entry["success"] is True and entry["expect"] == "refused" and entry["value"] == "true"


def test_a_grasp_target_is_the_grasp_frame_on_the_object_at_its_desired_pose(handover):
    seq = Sequence(handover)
    ev = next(e for e in handover.schedule if e.action == "target" and e.value.standoff > 0)
    X = seq.target_of(ev)
    d = SE3Trajectory.from_waypoints(handover.waypoints).sample(ev.time)
    g = handover.object.grasps[ev.value.grasp].se3()
    X_grasp = d.rotation @ g.rotation, d.position + d.rotation @ g.translation
    np.testing.assert_allclose(X.rotation, X_grasp[0], atol=1e-12)
    # Backed off `standoff` along the grasp frame's -z.
    np.testing.assert_allclose(X.translation, X_grasp[1] - ev.value.standoff * X_grasp[0][:, 2], atol=1e-12)
