"""numpy's ``minimum`` and ``maximum`` of two floats, for the compiled kernels that must give numpy's floats.

numpy returns the second of two equal values (so a tie of -0.0 and 0.0 takes the second's sign) and a
NaN of either; Python's (and numba's) ``min`` and ``max`` keep the first of equal values and drop a NaN
in the second place. ``tests/test_numpy_minmax.py`` checks both rules against numpy's own ufuncs.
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


__all__ = ["maximum", "minimum"]
