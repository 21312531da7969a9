r"""The signed field at many points, compiled with numba: the contour cost's field lookup.

:func:`field_values` is :meth:`lasersim.sdf.SignedDistanceField.value` over (N, 3) points with
:func:`lasersim.field_kernel.sdf_value` per point (the reference's operations in their order, the same
values bit for bit): the numpy reference builds a dozen (8, N) and (3, N) temporaries per call, which
for the few hundred points of a pulse's contour (:meth:`lasersim.tissue.TissueState.field_value`)
cost more than the arithmetic. No ``fastmath``; compiled on first call and cached on disk.
"""

from __future__ import annotations

import numba
import numpy as np

from lasersim.field_kernel import sdf_value


@numba.njit(cache=True)
def field_values(
    points: np.ndarray, values: np.ndarray, origin: np.ndarray, inv_spacing: np.ndarray, spacing: np.ndarray
) -> np.ndarray:
    r"""Signed distance :math:`\phi` (N,) at ``points`` (N, 3) of the field ``(values, origin, inv_spacing, spacing)``, m."""
    count = points.shape[0]
    phi = np.empty(count)
    for k in range(count):
        phi[k] = sdf_value(values, origin, inv_spacing, spacing, points[k, 0], points[k, 1], points[k, 2])
    return phi
