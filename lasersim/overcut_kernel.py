r"""The over-cut integral of a pulse compiled with numba: the healthy length of each cut column.

:meth:`lasersim.tissue.TissueState.predict_pulse` books, for every column of the window that a
pulse cut from :math:`h_0` down to :math:`h_1 < h_0`, the healthy length of :math:`[h_1, h_0]`:
:math:`\phi` sampled at :math:`z_s = h_1 + (h_0 - h_1) t_s` (``t`` the ``depth_samples + 1``
fractions of ``np.linspace(0, 1, k + 1)``), and on each sub-interval the healthy fraction of the
linear interpolant from :math:`a = \phi(z_s)` to :math:`b = \phi(z_{s+1})`,
:math:`\min(1, \max(0, -\min(a, b)) / |a - b|)`; the length is :math:`(h_0 - h_1)\sum_s f_s / k`.
:func:`overcut_depths` does it column by column over the window with
:mod:`lasersim.field_kernel`'s trilinear interpolant in the innermost loop (a column's x and y cells
found once): the numpy reference
(``tissue.TissueState._overcut_columns``) builds ``(k + 1)`` points per cut column and evaluates
the field on all of them, paying for a few window-sized temporaries per pulse. Most columns need no
samples: :func:`column_signs` tabulates once per state where each grid column's field is one sign,
and a cut lying there is wholly target (length 0) or wholly healthy (every fraction exactly 1; a cut
below the box too, where its lowest node is healthy). Both
give the same lengths bit for bit (tested; ``lasersim bench env`` times both in one run and reports
the largest difference).
"""

from __future__ import annotations

import numba
import numpy as np

from lasersim.errors import ParameterError
from lasersim.field_kernel import axis_cell, outside_distance, trilinear


SIGN_MARGIN = 1e-12
"""How far from 0 every node of a column's profile must be for :func:`column_signs` to call it one sign, m
(the interpolant's rounding is about 1e-19 m)."""


_SLACK = 1e-9
"""Fractional node index by which every sample must lie inside the field's box for the sign table, nodes."""


@numba.njit(cache=True)
def column_signs(
    xs: np.ndarray, ys: np.ndarray, values: np.ndarray, origin: np.ndarray, inv_spacing: np.ndarray,
    spacing: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    r"""Per grid column (rows = ys, cols = xs), where the field is one sign along the column: ``(k_pos, k_neg)``.

    At a fixed (x, y) the field is linear in z between its z nodes, from the column's profile
    :math:`P_m` (the bilinear interpolant of node layer m, less the horizontal distance to the box
    outside it): every point between nodes m and m + 1 is a convex combination of :math:`P_m` and
    :math:`P_{m+1}`. ``k_pos`` (rows, cols) is the lowest node index from which every node up is above
    :data:`SIGN_MARGIN` (nz when none), ``k_neg`` the highest up to which every node is below
    ``-SIGN_MARGIN`` (-1 when none); int16 (a pulse reads a quarter of the bytes int64 tables would take).

    Raises:
        ParameterError: a field of more than 32767 nodes along z (int16 indices; :class:`~lasersim.tissue.TissueState`
            takes such a field on the numpy over-cut, ``MAX_SIGN_NODES``).
    """
    nx, ny, nz = values.shape
    if nz > 32767:
        raise ParameterError("the over-cut's sign table takes a field of at most 32767 nodes along z")
    rows, cols = ys.size, xs.size
    k_pos = np.empty((rows, cols), dtype=np.int16)
    k_neg = np.empty((rows, cols), dtype=np.int16)
    for r in range(rows):
        iy, cy, j, ty = axis_cell(ys[r], origin[1], inv_spacing[1], ny)
        for c in range(cols):
            ix, cx, i, tx = axis_cell(xs[c], origin[0], inv_spacing[0], nx)
            off = outside_distance((ix - cx) * spacing[0], (iy - cy) * spacing[1], 0.0)
            k_pos[r, c] = nz
            for m in range(nz - 1, -1, -1):
                if trilinear(values, i, j, min(m, nz - 2), tx, ty, 1.0 if m == nz - 1 else 0.0) - off > SIGN_MARGIN:
                    k_pos[r, c] = m
                else:
                    break
            k_neg[r, c] = -1
            for m in range(nz):
                if trilinear(values, i, j, min(m, nz - 2), tx, ty, 1.0 if m == nz - 1 else 0.0) - off < -SIGN_MARGIN:
                    k_neg[r, c] = m
                else:
                    break
    return k_pos, k_neg


@numba.njit(cache=True)
def overcut_depths(
    xs: np.ndarray, ys: np.ndarray, old: np.ndarray, new: np.ndarray, t: np.ndarray, k_pos: np.ndarray,
    k_neg: np.ndarray, values: np.ndarray, origin: np.ndarray, inv_spacing: np.ndarray, spacing: np.ndarray,
) -> np.ndarray:
    """Healthy length of each column (rows, cols) of a window cut from ``old`` to ``new`` at (xs[col], ys[row]), m.

    The field is ``(values, origin, inv_spacing, spacing)`` (:func:`lasersim.field_kernel.field_arrays`);
    ``k_pos``, ``k_neg`` are :func:`column_signs` of the window's columns. A cut takes the integral's value
    without sampling where the field is one sign along it (:func:`_shortcuts`): the whole length where every node
    from 0 to its samples' highest cell's top (found as the samples find them) is below ``-SIGN_MARGIN`` (each
    fraction is then exactly 1), 0 where it lies (by :data:`_SLACK` of a node index each side) inside the box and every node from
    its samples' lowest cell up is above ``SIGN_MARGIN``. Otherwise its cell and fractions in x and y are found once
    for its samples.

    The shortcuts give the samples' own lengths: a sample in the box along z is the column's profile between its
    cell's two nodes, less the same distance to the box (x and y) as the table's nodes, so within the rounding
    (about 1e-19 m) of them: beyond the margin, of their sign. A sample below (above) the box takes the profile
    at node 0 (nz - 1), the table's value there, less a distance at least the table's (the same x and y offsets
    and a z offset added under the root): below it, so negative where that node is.
    """
    healthy = np.empty(old.shape)
    overcut_depths_into(xs, ys, old, new, t, k_pos, k_neg, values, origin, inv_spacing, spacing, healthy)
    return healthy


@numba.njit(cache=True)
def overcut_depths_into(
    xs: np.ndarray, ys: np.ndarray, old: np.ndarray, new: np.ndarray, t: np.ndarray, k_pos: np.ndarray,
    k_neg: np.ndarray, values: np.ndarray, origin: np.ndarray, inv_spacing: np.ndarray, spacing: np.ndarray,
    healthy: np.ndarray,
) -> None:
    """:func:`overcut_depths` written into ``healthy`` (rows, cols), every element.

    Window views (a grid's ``[rows, cols]``) are copied first (C-contiguous rows: :func:`overcut_window`'s first loop
    nest is vectorised only over them, the copies cost less than the loop without it).
    """
    overcut_window(xs, ys, np.ascontiguousarray(old), 0, 0, np.ascontiguousarray(new), t, np.ascontiguousarray(k_pos),
                   np.ascontiguousarray(k_neg), values, origin, inv_spacing, spacing, healthy)


@numba.njit(cache=True)
def overcut_window(
    xs: np.ndarray, ys: np.ndarray, old: np.ndarray, row0: int, col0: int, new: np.ndarray, t: np.ndarray,
    k_pos: np.ndarray, k_neg: np.ndarray, values: np.ndarray, origin: np.ndarray, inv_spacing: np.ndarray,
    spacing: np.ndarray, healthy: np.ndarray,
) -> None:
    """:func:`overcut_depths_into` of the window at (``row0``, ``col0``) of the grids ``old``, ``k_pos``, ``k_neg``.

    ``new`` and ``healthy`` are the window's (rows, cols). Row by row, a first loop without branches (vectorised:
    the grids' rows are read as 1-D views, contiguous for C-contiguous grids) writes every column its shortcut's
    length (:func:`_shortcuts`: 0, the whole cut, or 0 for now) and notes whether the row has a cut no shortcut
    decides; only such a row is visited again, column by column, to sample those cuts.
    """
    rows, cols = new.shape
    nx, ny, nz = values.shape
    k = t.size - 1
    z0, scale = origin[2], inv_spacing[2]
    roof = nz - 1.0 - _SLACK
    first, last = t[0], t[k]
    pending = np.empty(rows, np.bool_)
    for r in range(rows):  # apart from the sampling below: a loop nest LLVM vectorises
        tops, bottoms = old[row0 + r, col0:col0 + cols], new[r]
        pos, neg, out = k_pos[row0 + r, col0:col0 + cols], k_neg[row0 + r, col0:col0 + cols], healthy[r]
        undecided = False
        for c in range(cols):
            cut, target, whole = _shortcuts(tops[c], bottoms[c], pos[c], neg[c], z0, scale, roof, nz, first, last)
            healthy_cut = cut & whole
            length = (tops[c] - bottoms[c]) * float(k) / k
            out[c] = length if healthy_cut else 0.0  # (as one expression LLVM does not vectorise it)
            undecided |= cut & ~(target | whole)
        pending[r] = undecided
    phi = np.empty(k + 1)
    for r in range(rows):
        if not pending[r]:
            continue
        tops, bottoms = old[row0 + r, col0:col0 + cols], new[r]
        pos, neg, out = k_pos[row0 + r, col0:col0 + cols], k_neg[row0 + r, col0:col0 + cols], healthy[r]
        iy, cy, j, ty = axis_cell(ys[r], origin[1], inv_spacing[1], ny)
        for c in range(cols):
            top, bottom = tops[c], bottoms[c]
            cut, target, whole = _shortcuts(top, bottom, pos[c], neg[c], z0, scale, roof, nz, first, last)
            if not cut or target or whole:
                continue
            ix, cx, i, tx = axis_cell(xs[c], origin[0], inv_spacing[0], nx)
            for s in range(k + 1):
                iz, cz, cell, tz = axis_cell(bottom + (top - bottom) * t[s], z0, scale, nz)
                phi[s] = trilinear(values, i, j, cell, tx, ty, tz)
                if ix != cx or iy != cy or iz != cz:
                    phi[s] -= outside_distance((ix - cx) * spacing[0], (iy - cy) * spacing[1], (iz - cz) * spacing[2])
            total = 0.0
            for s in range(k):
                a, b = phi[s], phi[s + 1]
                total += min(1.0, max(0.0, -min(a, b)) / max(abs(a - b), 1e-300))
            out[c] = (top - bottom) * total / k


@numba.njit(cache=True, inline="always")
def _shortcuts(top: float, bottom: float, pos: int, neg: int, z0: float, scale: float, roof: float, nz: int,
               first: float, last: float) -> tuple[bool, bool, bool]:
    """Whether a column is cut (``top - bottom > 0``), wholly target, wholly healthy (:func:`overcut_depths`).

    From the cells of its first and last samples (fractions ``first``, ``last``), as they find them: a sample's cell
    does not fall as its z rises, so theirs bound every sample's. Wholly target: a cut inside the box (by
    :data:`_SLACK` of a node index each side) whose lowest cell's nodes and every node above are above
    :data:`SIGN_MARGIN`, ``k_pos``;
    wholly healthy: every node up to its highest cell's top below ``-SIGN_MARGIN``, ``k_neg`` (any cut: a sample
    below or above the box is less than the node it is clamped to).
    """
    length = top - bottom
    low, high = (bottom - z0) * scale, (top - z0) * scale
    inside = (low > _SLACK) & (high < roof)
    target = inside & (_cell(bottom + length * first, z0, scale, nz) >= pos)
    whole = ~target & (_cell(bottom + length * last, z0, scale, nz) + 1 <= neg)
    return length > 0.0, target, whole


@numba.njit(cache=True, inline="always")
def _cell(z: float, z0: float, scale: float, nz: int) -> int:
    """:func:`~lasersim.field_kernel.axis_cell`'s cell of ``z`` along z (0 for a NaN: a conversion defined for any
    float, without a branch)."""
    index = (z - z0) * scale
    index = index if index > 0.0 else 0.0
    return min(int(index if index < nz - 1.0 else nz - 1.0), nz - 2)
