r"""Point queries of a tissue state compiled with numba: bilinear heights and trilinear signed distance.

- :func:`bilinear`: the surface height :math:`h(x, y)` of a regular grid at one point, clamped to
  the grid's edge, with :meth:`lasersim.tissue.TissueState.height_at`'s floating-point operations in
  their order (the same value bit for bit);
- :func:`sdf_value`: :math:`\phi(p)` of a :class:`~lasersim.sdf.SignedDistanceField` at one point,
  its trilinear interpolant inside the box and :math:`\phi(p_c) - \lVert p - p_c\rVert` outside,
  with :meth:`SignedDistanceField.value`'s operations in their order (the same value bit for bit);
- :func:`patch_values`: both over a lattice of offsets around a centre, the ablation task's
  observation patches, in one call.

A field enters as :func:`field_arrays`' tuple ``(values (nx, ny, nz), origin (3,), inverse
spacing (3,), spacing (3,))``. No ``fastmath`` (the order of operations is the reference's);
compiled on first call and cached on disk (``cache=True``), like :mod:`lasersim.carving_kernel`.
The point queries are inlined into their callers (``inline="always"``): a call passing arrays costs numba's
reference counting of each (atomic increments, a few tens of ns), as much as the query; and :func:`sdf_value`
reads the spacing before its outside branch, since an array last used inside a branch keeps its counting
even inlined (numba's pruning does not remove it). A caller's kernels are recompiled when this file changes only
if their own file changes too (numba's cache does not follow calls): clear ``__pycache__`` after editing it.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from lasersim.sdf import SignedDistanceField


def field_arrays(field: SignedDistanceField) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The arrays :func:`sdf_value` reads of a :class:`~lasersim.sdf.SignedDistanceField` (fresh copies)."""
    spacing = field.spacing
    return field.values, field.origin, 1.0 / spacing, spacing


@numba.njit(cache=True, inline="always")
def bilinear(heights: np.ndarray, x0: float, y0: float, dx: float, dy: float, px: float, py: float) -> float:
    """Height of the grid ``heights`` (rows = y, columns = x, origin (x0, y0), steps (dx, dy)) at (px, py), m."""
    nrow, ncol = heights.shape
    fx = min(max((px - x0) / dx, 0.0), ncol - 1.0)
    fy = min(max((py - y0) / dy, 0.0), nrow - 1.0)
    ix = min(int(fx), ncol - 2)
    iy = min(int(fy), nrow - 2)
    tx = fx - ix
    ty = fy - iy
    h00, h01 = heights[iy, ix], heights[iy, ix + 1]
    h10, h11 = heights[iy + 1, ix], heights[iy + 1, ix + 1]
    low = h00 + tx * (h01 - h00)
    high = h10 + tx * (h11 - h10)
    return low + ty * (high - low)


@numba.njit(cache=True, inline="always")
def axis_cell(p: float, origin: float, inv_spacing: float, nodes: int) -> tuple[float, float, int, float]:
    """Along one axis of a field of ``nodes`` nodes: the fractional index of ``p``, it clamped to the box, the cell and
    the fraction in it."""
    index = (p - origin) * inv_spacing
    clamped = min(max(index, 0.0), nodes - 1.0)
    cell = min(int(clamped), nodes - 2)
    return index, clamped, cell, clamped - cell


@numba.njit(cache=True, inline="always")
def trilinear(values: np.ndarray, i: int, j: int, k: int, tx: float, ty: float, tz: float) -> float:
    """The trilinear interpolant of ``values`` in cell (i, j, k) at fractions (tx, ty, tz): along z, then y, then x."""
    z00 = values[i, j, k] + tz * (values[i, j, k + 1] - values[i, j, k])
    z01 = values[i, j + 1, k] + tz * (values[i, j + 1, k + 1] - values[i, j + 1, k])
    z10 = values[i + 1, j, k] + tz * (values[i + 1, j, k + 1] - values[i + 1, j, k])
    z11 = values[i + 1, j + 1, k] + tz * (values[i + 1, j + 1, k + 1] - values[i + 1, j + 1, k])
    y0 = z00 + ty * (z01 - z00)
    y1 = z10 + ty * (z11 - z10)
    return y0 + tx * (y1 - y0)


@numba.njit(cache=True, inline="always")
def outside_distance(offset_x: float, offset_y: float, offset_z: float) -> float:
    """Distance from a point to the box, from its offsets from the clamped point in index units times the spacing, m.

    The squares are summed as ``np.einsum("ij,ij->i")`` sums the reference's (N, 3) rows: x and z, then y.
    """
    return math.sqrt((offset_x * offset_x + offset_z * offset_z) + offset_y * offset_y)


@numba.njit(cache=True, inline="always")
def sdf_value(
    values: np.ndarray, origin: np.ndarray, inv_spacing: np.ndarray, spacing: np.ndarray, x: float, y: float, z: float
) -> float:
    r"""Signed distance :math:`\phi` at (x, y, z) of the field ``(values, origin, inv_spacing, spacing)``, m."""
    nx, ny, nz = values.shape
    sx, sy, sz = spacing[0], spacing[1], spacing[2]  # read before the branch (module docstring)
    ix, cx, i, tx = axis_cell(x, origin[0], inv_spacing[0], nx)
    iy, cy, j, ty = axis_cell(y, origin[1], inv_spacing[1], ny)
    iz, cz, k, tz = axis_cell(z, origin[2], inv_spacing[2], nz)
    value = trilinear(values, i, j, k, tx, ty, tz)
    if ix != cx or iy != cy or iz != cz:
        value -= outside_distance((ix - cx) * sx, (iy - cy) * sy, (iz - cz) * sz)
    return value


@numba.njit(cache=True)
def patch_values(
    heights: np.ndarray, x0: float, y0: float, dx: float, dy: float, offsets: np.ndarray, cx: float, cy: float,
    below: float, values: np.ndarray, origin: np.ndarray, inv_spacing: np.ndarray, spacing: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    r"""Heights :math:`h(c + \delta_k)` (K,) at the offsets ``offsets`` (K, 2) from (cx, cy), and :math:`\phi` (2K,)
    at those surface points followed by the same points ``below`` metres lower."""
    count = offsets.shape[0]
    z = np.empty(count)
    phi = np.empty(2 * count)
    for k in range(count):
        px, py = cx + offsets[k, 0], cy + offsets[k, 1]
        z[k] = bilinear(heights, x0, y0, dx, dy, px, py)
        phi[k] = sdf_value(values, origin, inv_spacing, spacing, px, py, z[k])
        phi[count + k] = sdf_value(values, origin, inv_spacing, spacing, px, py, z[k] - below)
    return z, phi


@numba.njit(cache=True)
def lattice_points(
    heights: np.ndarray, x0: float, y0: float, dx: float, dy: float, x_last: float, y_last: float,
    offsets: np.ndarray, cx: float, cy: float, bound: float,
) -> np.ndarray:
    r"""Surface points (N, 3) of the square lattice ``(cx + offsets[j], cy + offsets[i])`` within the disc
    :math:`(p_x - c_x)^2 + (p_y - c_y)^2 \le` ``bound`` and on the grid ``[x0, x_last] x [y0, y_last]``, row by row,
    heights bilinear (:func:`bilinear`)."""
    n = offsets.size
    points = np.empty((n * n, 3))
    count = 0
    for i in range(n):
        py = cy + offsets[i]
        for j in range(n):
            px = cx + offsets[j]
            ox, oy = px - cx, py - cy
            if ox * ox + oy * oy <= bound and x0 <= px <= x_last and y0 <= py <= y_last:
                points[count, 0], points[count, 1] = px, py
                points[count, 2] = bilinear(heights, x0, y0, dx, dy, px, py)
                count += 1
    return points[:count]
