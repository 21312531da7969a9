r"""A sampled field along vertical columns, compiled with numba: the resection metrics' column table.

:func:`field_columns` is :meth:`lasersim.sdf.SignedDistanceField.value` at the points
:math:`(x_i, y_i, t_i - \ell_i f_k) - o` of every column i and fraction k, the nodes
:class:`~lasersim.resection_metrics.ResectionGrid` samples its columns at (top :math:`t_i` down
length :math:`\ell_i`, the lesion's frame at offset :math:`o`), with :func:`lasersim.field_kernel.sdf_value`
per point (a column's x and y cells found once): numpy's operations in their order, the same floats bit
for bit, without the (N K, 3) point array, its copies and the reference's (8, N K) temporaries. No
``fastmath``; cached on disk.
"""

from __future__ import annotations

import numba
import numpy as np

from lasersim.field_kernel import axis_cell, outside_distance, trilinear


@numba.njit(cache=True)
def field_columns(xy: np.ndarray, top: np.ndarray, length: np.ndarray, fractions: np.ndarray, offset: np.ndarray,
                  values: np.ndarray, origin: np.ndarray, inv_spacing: np.ndarray, spacing: np.ndarray) -> np.ndarray:
    r"""The field at :math:`(x_i - o_x, y_i - o_y, (t_i - \ell_i f_k) - o_z)`, (N, K) for ``xy`` (N, 2), ``top`` and
    ``length`` (N,), ``fractions`` (K,) and ``offset`` (3,), m."""
    nx, ny, nz = values.shape
    count = fractions.size
    out = np.empty((xy.shape[0], count))
    for i in range(xy.shape[0]):  # sdf_value's steps, the column's x and y cells once
        ix, cx, cell_x, tx = axis_cell(xy[i, 0] - offset[0], origin[0], inv_spacing[0], nx)
        iy, cy, cell_y, ty = axis_cell(xy[i, 1] - offset[1], origin[1], inv_spacing[1], ny)
        for k in range(count):
            iz, cz, cell_z, tz = axis_cell((top[i] - length[i] * fractions[k]) - offset[2], origin[2], inv_spacing[2],
                                           nz)
            value = trilinear(values, cell_x, cell_y, cell_z, tx, ty, tz)
            if ix != cx or iy != cy or iz != cz:
                value -= outside_distance((ix - cx) * spacing[0], (iy - cy) * spacing[1], (iz - cz) * spacing[2])
            out[i, k] = value
    return out
