"""numpy's ``minimum`` and ``maximum`` of two floats, for the compiled kernels that must give numpy's floats; and
numba's ``ndarray.min`` of a C-ordered array, faster (:func:`first_least`).

numpy returns the second of two equal values (so a tie of -0.0 and 0.0 takes the second's sign) and a
NaN of either; Python's (and numba's) two-argument ``min`` and ``max`` keep the first of equal values and drop a NaN
in the second place. ``tests/test_numpy_minmax.py`` checks both rules against numpy's own ufuncs, and
:func:`first_least` against numba's ``ndarray.min``.
"""

from __future__ import annotations

import numba


@numba.njit(cache=True, inline="always")
def minimum(a: float, b: float) -> float:
    """``np.minimum(a, b)``: ``a`` if it is less or NaN, else ``b``."""
    return a if (a < b or a != a) else b


@numba.njit(cache=True, inline="always")
def maximum(a: float, b: float) -> float:
    """``np.maximum(a, b)``: ``a`` if it is greater or NaN, else ``b``."""
    return a if (a > b or a != a) else b


@numba.njit(cache=True)
def first_least(values: np.ndarray) -> float:
    """``values.min()`` of a C-ordered 2-D array by numba's rule (the first NaN in row order, else the first least
    value; numba's of an F-ordered array goes in column order), with four running minima.

    One running minimum waits on each comparison in turn; four over the columns j mod 4 do not, and their least
    is the array's least value. Only equal values of different bits, signed zeros, make "the first" matter, so a
    least value of zero, or a NaN, takes the values in order again.

    Raises:
        ValueError: an empty array (as numba's ``min``).
    """
    m, n = values.shape
    if m * n == 0:
        raise ValueError("zero-size array to reduction operation minimum which has no identity")
    low0 = low1 = low2 = low3 = values[0, 0]
    nan = False
    whole = n - n % 4
    for i in range(m):
        row = values[i]
        for j in range(0, whole, 4):
            v0, v1, v2, v3 = row[j], row[j + 1], row[j + 2], row[j + 3]
            nan |= (v0 != v0) | (v1 != v1) | (v2 != v2) | (v3 != v3)
            low0 = v0 if v0 < low0 else low0
            low1 = v1 if v1 < low1 else low1
            low2 = v2 if v2 < low2 else low2
            low3 = v3 if v3 < low3 else low3
        for j in range(whole, n):
            value = row[j]
            nan |= value != value
            low0 = value if value < low0 else low0
    low0 = low1 if low1 < low0 else low0
    low2 = low3 if low3 < low2 else low2
    lowest = low2 if low2 < low0 else low0
    if not (nan or lowest == 0.0):
        return lowest
    lowest = values[0, 0]
    for i in range(m):
        for j in range(n):
            value = values[i, j]
            if value != value:
                return value
            lowest = value if value < lowest else lowest
    return lowest


__all__ = ["first_least", "maximum", "minimum"]
