"""coord_common.linalg: np.linalg.solve and inv bit for bit, and the same errors."""

from __future__ import annotations

import numpy as np
import pytest

from coord_common.linalg import inv, solve


@pytest.mark.parametrize("n", [1, 6, 7, 12])
def test_solve_and_inv_are_numpys_bit_for_bit(n):
    rng = np.random.default_rng(n)
    for _ in range(20):
        a = rng.standard_normal((n, n)) + n * np.eye(n)
        b, B = rng.standard_normal(n), rng.standard_normal((n, 6))
        assert np.array_equal(solve(a, b), np.linalg.solve(a, b))
        assert np.array_equal(solve(a, B), np.linalg.solve(a, B))
        assert np.array_equal(solve(a, B[:, ::2]), np.linalg.solve(a, B[:, ::2]))  # a strided b
        assert np.array_equal(solve(a.T, B), np.linalg.solve(a.T, B))  # strided views
        assert np.array_equal(inv(a), np.linalg.inv(a))
        assert np.array_equal(inv(a.T), np.linalg.inv(a.T))


def test_singular_and_other_inputs_behave_as_numpy():
    with pytest.raises(np.linalg.LinAlgError):
        solve(np.zeros((3, 3)), np.ones(3))
    with pytest.raises(np.linalg.LinAlgError):
        inv(np.zeros((3, 3)))
    with pytest.raises(np.linalg.LinAlgError):
        solve(np.ones((2, 3)), np.ones(2))  # not square: numpy's own error
    assert np.array_equal(solve([[2.0, 0.0], [0.0, 4.0]], [1.0, 1.0]), [0.5, 0.25])  # lists: numpy's path
    assert np.array_equal(inv(np.eye(2, dtype=np.float32)), np.linalg.inv(np.eye(2, dtype=np.float32)))
