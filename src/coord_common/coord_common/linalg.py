"""np.linalg.solve and np.linalg.inv for the per-step laws, without their argument
handling: the same LAPACK gufuncs, called with the same signature and the same
floating-point error state, so the very same numbers (and the same LinAlgError for a
singular matrix). np.linalg.solve costs about 10 us per call on a 7x7 matrix here,
of which the LAPACK call is 3 us; these cost about 5 us.

Only for real float64 arrays, `a` square (n x n) and `b` of shape (n,) or (n, m);
anything else goes to numpy's own function.
"""

from __future__ import annotations

import numpy as np
from numpy.linalg import _umath_linalg
from numpy.linalg._linalg import _raise_linalgerror_singular

_F8 = np.dtype(np.float64)
_solve, _solve1, _inv = _umath_linalg.solve, _umath_linalg.solve1, _umath_linalg.inv


def _errstate() -> np.errstate:
    # numpy's own, as np.linalg sets it: a singular matrix raises LinAlgError
    return np.errstate(call=_raise_linalgerror_singular, invalid="call", over="ignore", divide="ignore", under="ignore")


def solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """np.linalg.solve(a, b), bit for bit."""
    if type(a) is not np.ndarray or type(b) is not np.ndarray or a.dtype != _F8 or b.dtype != _F8 or a.ndim != 2:
        return np.linalg.solve(a, b)
    n = a.shape[0]
    if a.shape[1] != n or b.ndim not in (1, 2) or b.shape[0] != n:
        return np.linalg.solve(a, b)
    with _errstate():
        return (_solve1 if b.ndim == 1 else _solve)(a, b, signature="dd->d")


def inv(a: np.ndarray) -> np.ndarray:
    """np.linalg.inv(a), bit for bit."""
    if type(a) is not np.ndarray or a.dtype != _F8 or a.ndim != 2 or a.shape[0] != a.shape[1]:
        return np.linalg.inv(a)
    with _errstate():
        return _inv(a, signature="d->d")
