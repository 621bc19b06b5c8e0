"""Percentiles from counts are np.percentile's of the values counted (property tests)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from coord_common.counts import DurationCounts, percentile_of_counts


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(min_value=0, max_value=30), min_size=1, max_size=300), st.floats(0, 100))
def test_the_percentile_of_counted_integers_is_numpys(ages, q):
    values, counts = np.unique(np.array(ages), return_counts=True)
    got = percentile_of_counts(values.astype(float), counts, q)
    assert np.isclose(got, np.percentile(np.array(ages, dtype=float), q), rtol=0, atol=1e-9)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.integers(min_value=-3000, max_value=20000), min_size=1, max_size=200), st.floats(0, 100))
def test_durations_are_counted_to_the_microsecond(us, q):
    c = DurationCounts(min_s=-0.002, max_s=0.01)
    for x in us:
        c.add(x * 1e-6)
    clipped = np.clip(np.array(us, dtype=float), -2000, 10000)
    assert len(c) == len(us)
    assert np.isclose(c.percentile_us(q), np.percentile(clipped, q), rtol=0, atol=1e-6)


def test_nothing_counted_has_no_percentile():
    assert DurationCounts().percentile_us(50) is None
    assert percentile_of_counts(np.zeros(0), np.zeros(0, dtype=np.int64), 50) is None
