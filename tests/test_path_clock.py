"""The path's own time (coord_common.path_clock): a hold stops x_d, a resume starts it
again from rest, with tau, r = dtau/dt and rdot consistent and continuous."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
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


def _continuous(c: PathClock, t0: float, t1: float, n: int = 2001, scale: float = 1.0) -> np.ndarray:
    """(τ, r, ṙ) sampled over [t0, t1], checked consistent: τ' = r and r' = ṙ everywhere
    (so no jump in r or ṙ, which would step ẋ_d or ẍ_d), 0 <= r <= 1 and τ never back."""
    ts = np.linspace(t0, t1, n)
    out = np.array([c.at(t) for t in ts])
    tau, r, rdot = out.T
    h = ts[1] - ts[0]
    np.testing.assert_allclose(np.gradient(tau, h)[1:-1], r[1:-1], atol=3e-3)
    np.testing.assert_allclose(np.gradient(r, h)[2:-2], rdot[2:-2], atol=0.03 * scale)
    assert np.all(np.diff(tau) >= -1e-12) and np.all((r >= -1e-12) & (r <= 1.0 + 1e-12))
    return out


@settings(max_examples=50, deadline=None)
@given(
    t_stop=st.floats(0.0, 5.0),
    stop=st.floats(0.05, 0.5),
    back_after=st.floats(0.0, 1.0),
    ramp=st.floats(0.1, 1.0),
)
def test_a_stop_comes_to_rest_smoothly_and_a_resume_during_it_waits_for_rest(t_stop, stop, back_after, ramp):
    c = PathClock()
    c.stop(t_stop, stop)
    c.stop(t_stop + 0.01, 1.0)  # stopping already: no change
    t1 = t_stop + back_after
    assert c.at(t_stop)[:2] == (pytest.approx(t_stop), pytest.approx(1.0))
    if back_after > 1e-3:
        _continuous(c, t_stop, t1, n=max(5, int(back_after * 2000)), scale=1.0 / stop)
    c.resume(t1, ramp)
    rest_at = t_stop + stop  # a resume asked for during the stop begins once at rest
    begins = max(t1, rest_at)
    out = _continuous(c, t1, begins + 1.5 * ramp, scale=1.0 / min(stop, ramp))
    assert out[-1][1] == 1.0
    assert c.changes[:2] == [
        (t_stop, "stop", t_stop),
        (pytest.approx(rest_at), "hold", pytest.approx(t_stop + 0.5 * stop)),
    ]
    assert c.changes[2] == (pytest.approx(begins), "ramp", pytest.approx(t_stop + 0.5 * stop))


@settings(max_examples=50, deadline=None)
@given(into=st.floats(0.0, 1.0), stop_share=st.floats(0.05, 0.4), ramp=st.floats(0.1, 1.0))
@example(into=1.0, stop_share=0.25, ramp=0.13627472133655713)  # the rate rounded past 1 at the ramp's end
def test_a_stop_during_a_resume_carries_its_rising_rate_on(into, stop_share, ramp):
    stop = stop_share * ramp  # the coordinator's: a 0.1 s stop, 0.25 s or 1 s resumes
    c = PathClock()
    c.hold(1.0)
    c.resume(2.0, ramp)
    t = 2.0 + into * ramp
    before = c.at(t)
    c.stop(t, stop)
    assert c.at(t) == (pytest.approx(before[0]), pytest.approx(before[1]), pytest.approx(before[2]))  # no jump
    _continuous(c, t, t + 1.5 * stop, scale=1.0 / min(stop, ramp))
    assert c.mode == "hold"


def test_a_stop_needs_a_ramp_and_a_held_path_is_not_stopped_again():
    c = PathClock()
    with pytest.raises(ValueError, match="ramp_s"):
        c.stop(1.0, 0.0)
    c.hold(1.0)
    c.stop(2.0, 0.1)
    assert c.mode == "hold" and c.at(3.0) == (1.0, 0.0, 0.0)
