"""The path's own time (coord_common.path_clock): a hold stops x_d, a resume starts it
again from rest, with tau, r = dtau/dt and rdot consistent and continuous."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coord_common.path_clock import PathClock


def test_running_is_the_run_time():
    c = PathClock()
    assert c.at(3.25) == (3.25, 1.0, 0.0) and c.running


@settings(max_examples=50, deadline=None)
@given(
    t_hold=st.floats(0.0, 5.0),
    pause=st.floats(0.0, 3.0),
    ramp=st.floats(0.05, 2.0),
)
def test_hold_and_resume_are_smooth(t_hold, pause, ramp):
    c = PathClock()
    assert c.hold(t_hold) == pytest.approx(t_hold)
    assert c.at(t_hold + pause) == (pytest.approx(t_hold), 0.0, 0.0)
    t1 = t_hold + pause
    c.resume(t1, ramp)
    ts = np.linspace(t1, t1 + 1.5 * ramp, 3001)
    out = np.array([c.at(t) for t in ts])
    tau, r, rdot = out.T
    h = ts[1] - ts[0]
    np.testing.assert_allclose(np.gradient(tau, h)[1:-1], r[1:-1], atol=2e-3)
    np.testing.assert_allclose(np.gradient(r, h)[1:-1], rdot[1:-1], atol=5e-3 / ramp)
    assert r[0] == 0.0 and rdot[0] == 0.0 and r[-1] == 1.0 and c.running is False
    assert np.all(np.diff(tau) >= 0.0)
    # After the ramp the path runs at full rate, behind the run by the time it stood still.
    assert tau[-1] == pytest.approx(ts[-1] - pause - 0.5 * ramp)


def test_a_resume_needs_a_ramp():
    c = PathClock()
    c.hold(1.0)
    with pytest.raises(ValueError, match="ramp_s"):
        c.resume(2.0, 0.0)


def test_a_held_path_moved_stands_at_its_new_time_and_resumes_from_there():
    c = PathClock()
    with pytest.raises(ValueError, match="not held"):
        c.move_hold(1.0)
    c.hold(1.0)
    c.move_hold(1.25)  # the object went on to X(1.25) before the hold was decided
    assert c.at(3.0) == (1.25, 0.0, 0.0) and c.changes == [(1.0, "hold", 1.25)]
    c.resume(3.0, 0.5)
    assert c.at(3.0)[0] == pytest.approx(1.25) and c.at(4.0)[0] == pytest.approx(1.25 + 1.0 - 0.25)


@settings(max_examples=50, deadline=None)
@given(
    t_stop=st.floats(0.0, 5.0),
    stop=st.floats(0.02, 0.5),
    back_after=st.floats(0.0, 1.0),
    ramp=st.floats(0.05, 1.0),
)
def test_a_stop_comes_to_rest_smoothly_and_a_resume_rises_from_the_rate_it_has(t_stop, stop, back_after, ramp):
    c = PathClock()
    c.stop(t_stop, stop)
    c.stop(t_stop + 0.01, 1.0)  # stopping already: no change
    t1 = t_stop + back_after  # back within the stop (from the rate it has) or after it (from rest)
    ts = np.linspace(t_stop, t1, 2001)
    out = [c.at(t) for t in ts]
    c.resume(t1, ramp)
    ts2 = np.linspace(t1, t1 + 1.5 * ramp, 2001)
    out2 = [c.at(t) for t in ts2]
    for t, (tau, r, rdot) in ((ts, np.array(out).T), (ts2, np.array(out2).T)):
        h = t[1] - t[0]
        if h > 1e-6:
            np.testing.assert_allclose(np.gradient(tau, h)[1:-1], r[1:-1], atol=3e-3)
            np.testing.assert_allclose(np.gradient(r, h)[2:-2], rdot[2:-2], atol=0.02 / min(stop, ramp))
        assert np.all(np.diff(tau) >= -1e-12) and np.all((r >= -1e-12) & (r <= 1.0 + 1e-12))
    assert out[0][:2] == (pytest.approx(t_stop), pytest.approx(1.0))
    assert out2[0][1] == pytest.approx(out[-1][1]) and out2[-1][1] == 1.0
    if back_after > 1.01 * stop:  # at rest, half the stop's time on
        assert out[-1] == (pytest.approx(t_stop + 0.5 * stop), 0.0, 0.0)
        rest = (pytest.approx(t_stop + stop), "hold", pytest.approx(t_stop + 0.5 * stop))
        assert c.changes[:2] == [(t_stop, "stop", t_stop), rest]


def test_a_stop_needs_a_ramp_and_a_held_path_is_not_stopped_again():
    c = PathClock()
    with pytest.raises(ValueError, match="ramp_s"):
        c.stop(1.0, 0.0)
    c.hold(1.0)
    c.stop(2.0, 0.1)
    assert c.mode == "hold" and c.at(3.0) == (1.0, 0.0, 0.0)
