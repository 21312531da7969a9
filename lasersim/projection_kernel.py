r"""The beam model's projections compiled with numba: :math:`p_{ki} = (q_i - q_c) \cdot c_k` as fixed-order sums.

:func:`project` writes, for each column :math:`c_k` and point :math:`q_i = (x, y, z)`,
:math:`p_{ki} = ((x c_{0k} + c_{1k} y) + c_{2k} z) - ((c_{0k} x_c + c_{1k} y_c) + c_{2k} z_c)`: the
operations of :func:`lasersim.beam_profile._project`'s numpy fallback in their order (no ``fastmath``, so
no fused multiply-adds), the same floats bit for bit, in one pass over the points instead of a dozen
whole-array passes. Imported on the first projection (it loads numba), compiled once and cached on disk.
"""

from __future__ import annotations

import numba
import numpy as np


_BLOCK = 512
"""Points per block of :func:`project` (12 kB of coordinates)."""


@numba.njit(cache=True)
def project(q: np.ndarray, center: np.ndarray, columns: np.ndarray) -> np.ndarray:
    """The projections (K, N) of the points ``q`` (N, 3) relative to ``center`` (3,) onto the ``columns`` (3, K)."""
    count, width = q.shape[0], columns.shape[1]
    out = np.empty((width, count))
    offsets = np.empty(width)
    for k in range(width):
        offsets[k] = (columns[0, k] * center[0] + columns[1, k] * center[1]) + columns[2, k] * center[2]
    xs, ys, zs = np.empty(_BLOCK), np.empty(_BLOCK), np.empty(_BLOCK)
    for start in range(0, count, _BLOCK):  # blocks of points, transposed once, then each column's row filled
        size = min(_BLOCK, count - start)
        for i in range(size):
            xs[i], ys[i], zs[i] = q[start + i, 0], q[start + i, 1], q[start + i, 2]
        for k in range(width):
            c0, c1, c2, offset = columns[0, k], columns[1, k], columns[2, k], offsets[k]
            row = out[k, start:start + size]
            for i in range(size):
                row[i] = ((xs[i] * c0 + c1 * ys[i]) + c2 * zs[i]) - offset
    return out
