r"""The carving geometry compiled with numba: lit-floor test and sweep, kinematic update and winding re-sampling.

The same three steps as :mod:`lasersim.tissue`'s numpy reference, written as loops over the
pulse's window and compiled (``numba.njit``, no ``fastmath``, single-threaded), with the same
floating-point operations in the same order, so that both give the same heights bit for bit:

- :func:`all_facing`: whether every mesh triangle of the rays' neighbourhood faces the beam
  (``tissue._all_facing``): row by row, a row of cells whose neighbours' height differences lie
  under a bound facing at once, any other triangle by triangle, stopping at the first one that does not;
- :func:`sweep_crossings`: the lit floor :math:`Z_L = \max_k (1 - w_k) h_{1k} + w_k h_{2k} + v_z\tau_k`
  over the rays' edge crossings sorted by :math:`\tau` (``tissue._sweep_crossings``). A row's
  sweep stops once :math:`\max h + v_z\tau_k` (plus a rounding slack) is below the row's lowest
  lit height: no later crossing can raise it, so the maximum, an exact operation, is unchanged;
- :func:`image_heights`: the kinematic update :math:`Q = q + v\,d` of the window's lit-floor nodes
  and the winding-weighted re-sampling of the moved mesh, each sheet clamped to the old height
  (``tissue._image_heights``): triangle by triangle, lower ones then upper ones, candidate nodes
  row by row, the sums accumulated in the order of the reference's ``np.bincount``; or, when every node
  moves less than a cell (every pulse of an episode), node by node over its four cells' triangles in that
  order (half the time: no candidate ranges, no scattered sums).

The depths :math:`d(s^2)` are not computed here: the profile (any
:class:`~lasersim.beam_profile.BeamProfile`) evaluates them with its vectorised numpy method
over the window and they are passed in, so a user's profile needs no compiled code.

numba earns its place here: the numpy reference pays for K whole-window temporaries per ray
crossing and for (triangle, candidate node) index arrays, while the loops touch each node's
few crossings and each triangle's few nodes (``lasersim bench tissue`` times both in one run).
Importing this module imports numba (0.3-1 s); :mod:`lasersim.tissue` imports it on a state's
first tilted carve, never on ``import lasersim``. The functions compile on their first call
(about 9 s on the shared 2-core machine; ``lasersim bench tissue`` reports the first call as
``kernel_first_call_s``) and are cached on disk (``cache=True``, numba's ``__pycache__``), so
later processes only load them (about 1 s with numba's import). Single-threaded on purpose: the
environments parallelise across processes.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from lasersim.numpy_minmax import first_least, minimum

_EPS = float(np.finfo(np.float64).eps)
_TINY = float(np.finfo(np.float64).tiny)


@numba.njit(cache=True)
def all_facing(heights: np.ndarray, v: np.ndarray, dx: float, dy: float) -> bool:
    r"""Whether every triangle of the mesh faces the beam, :math:`v_z - \nabla h\cdot v_{xy} < 0`.

    The reference's test of a triangle is :math:`\Delta_x v_x/\Delta x + \Delta_y v_y/\Delta y > v_z` on
    its two edge differences (the lower triangle's :math:`h_{01} - h_{00}`, :math:`h_{11} - h_{01}`, the
    upper's :math:`h_{11} - h_{10}`, :math:`h_{10} - h_{00}`). A gentle row of cells passes it without a
    division: if every difference :math:`|\Delta|` of neighbours along x and along y in it is below
    :math:`T = -v_z (1 - 10^{-6}) / r`, :math:`r = |v_x|/\Delta x + |v_y|/\Delta y`, each triangle's left
    side as the reference rounds it lies within :math:`(1 - 10^{-6})|v_z|(1 + 8\epsilon) + 10^{-169} < -v_z`
    of 0 (a NaN or infinite difference fails the bound). The bound is used for a beam with
    :math:`|v_x|, |v_y| \le 1`, :math:`-v_z \in [10^{-150}, 1]`, spacings in :math:`[10^{-150}, 10^{150}]` and a
    normal :math:`r` (or a vertical beam, :math:`T = \infty`): then :math:`T` is normal and a product's underflow
    adds at most :math:`10^{-173}` to a term. Other rows, and any other input, are tested triangle by triangle
    with the reference's operations; the answer (is any triangle not facing?) is the same.
    """
    m, n = heights.shape
    return _facing(heights, 0, m, 0, n, v, dx, dy)


@numba.njit(cache=True, inline="always")
def _facing(heights: np.ndarray, r0: int, r1: int, c0: int, c1: int, v: np.ndarray, dx: float, dy: float) -> bool:
    """:func:`all_facing` of ``heights[r0:r1, c0:c1]`` (its rows read in place: contiguous for a C-contiguous grid)."""
    v0, v1, v2 = v[0], v[1], v[2]
    limit = 0.0  # no bound: every triangle tested
    if (1e-150 <= dx <= 1e150 and 1e-150 <= dy <= 1e150 and 1e-150 <= -v2 <= 1.0 and abs(v0) <= 1.0
            and abs(v1) <= 1.0):
        rate = abs(v0) / dx + abs(v1) / dy
        if rate >= _TINY:
            limit = -v2 * (1.0 - 1e-6) / rate
        elif v0 == 0.0 and v1 == 0.0:
            limit = np.inf
    n = c1 - c0
    for i in range(r0, r1 - 1):
        above, below = heights[i, c0:c1], heights[i + 1, c0:c1]
        gentle = True  # the row's bound, without a branch (vectorised)
        for j in range(n - 1):
            gentle &= abs(above[j + 1] - above[j]) < limit
            gentle &= abs(below[j + 1] - below[j]) < limit
        for j in range(n):
            gentle &= abs(below[j] - above[j]) < limit
        if gentle:
            continue
        for j in range(n - 1):
            h00, h01, h10, h11 = above[j], above[j + 1], below[j], below[j + 1]
            if not (h01 - h00) * v0 / dx + (h11 - h01) * v1 / dy > v2:
                return False
            if not (h11 - h10) * v0 / dx + (h10 - h00) * v1 / dy > v2:
                return False
    return True


_PAD_LIMIT = 1e6
"""The largest ray reach, in cells, that :func:`facing_floor` takes (beyond, or NaN: the caller's own path)."""


@numba.njit(cache=True)
def facing_floor(heights: np.ndarray, r0: int, r1: int, c0: int, c1: int, v: np.ndarray, dx: float, dy: float,
                 highest: float) -> tuple[int, np.ndarray]:
    r"""The first steps of ``tissue._lit_heights`` for the window ``[r0:r1, c0:c1]`` of the grid: ``(state, lit)``.

    The rays' length :math:`(\max h - \min_{window} h)/(-v_z)` (``highest`` the grid's highest node), their
    reach in cells each way, the window padded by it (clamped to the grid) and :func:`all_facing` there, with
    that function's operations (the grid's rows read in place, not copied). ``state`` 0: nothing is in shadow,
    ``lit`` is a copy of the window's heights; 1: some triangle does not face the beam (the sweep is needed,
    ``lit`` empty); 2: a reach beyond :data:`_PAD_LIMIT` cells or NaN, left to the caller.
    """
    m, n = heights.shape
    lit = heights[r0:r1, c0:c1].copy()  # state 0's lit floor (a copy also of a contiguous window)
    # the window's lowest node, numba's min of it (first_least of the contiguous copy: the min of the view is slower)
    length = (highest - first_least(lit)) / -v[2]
    reach_x, reach_y = length * abs(-v[0] / dx), length * abs(-v[1] / dy)
    if not (abs(reach_x) <= _PAD_LIMIT and abs(reach_y) <= _PAD_LIMIT):  # (the reference's pads would not fit)
        return 2, np.empty((0, 0))
    if length > 0.0:  # rays of some length: the padded neighbourhood must face the beam
        pad_x, pad_y = int(math.ceil(reach_x)) + 2, int(math.ceil(reach_y)) + 2
        if not _facing(heights, max(r0 - pad_y, 0), min(r1 + pad_y, m), max(c0 - pad_x, 0), min(c1 + pad_x, n), v,
                       dx, dy):
            return 1, np.empty((0, 0))
    return 0, lit


@numba.njit(cache=True)
def sweep_crossings(
    local: np.ndarray, lit: np.ndarray, drops: np.ndarray, first: np.ndarray, second: np.ndarray, weight: np.ndarray
) -> None:
    r"""Raise ``lit`` (rows, cols) in place to the highest point its rays cross, metres.

    ``local`` is the padded neighbourhood, crossing k of node (i, j) lies between
    ``local[first[k] + (i, j)]`` and ``local[second[k] + (i, j)]`` at weight ``weight[k]`` of
    the second, ``drops[k]`` = :math:`v_z\tau_k` below it, sorted by decreasing drop (increasing
    :math:`\tau`). Row by row, crossing by crossing, the row's nodes in the innermost loop
    (contiguous, vectorised); a row stops at the first crossing where :math:`\max h + v_z\tau_k`
    is below the row's lowest lit height.
    """
    rows, cols = lit.shape
    if drops.size == 0:
        return
    top, low = local.max(), local.min()
    # bound of the rounding of (1 - w) h1 + w h2 + drop above max(h) + drop: a few ulps of its terms
    slack = 8.0 * _EPS * (2.0 * max(abs(top), abs(low)) + abs(drops[-1]))
    for i in range(rows):
        row = lit[i]
        floor = row.min()
        for k in range(drops.size):
            drop = drops[k]
            if top + drop + slack < floor:
                break
            w = weight[k]
            near = local[first[k, 0] + i, first[k, 1] : first[k, 1] + cols]
            far = local[second[k, 0] + i, second[k, 1] : second[k, 1] + cols]
            for j in range(cols):
                seen = near[j] * (1.0 - w)
                seen = seen + w * far[j]
                seen = seen + drop
                if seen > row[j]:
                    row[j] = seen


@numba.njit(cache=True, inline="always")
def _sheet(xa: float, ya: float, za: float, xb: float, yb: float, zb: float, xc: float, yc: float, zc: float,
           area: float, qx: float, qy: float, old: float) -> tuple[bool, float]:
    """Whether the query point (qx, qy) lies in the moved triangle (a, b, c) of twice the signed area ``area`` (its three
    barycentric weights >= 0, the reference's division by the area, the next weight tested only if the last
    passed), and the sheet's height there clamped to ``old`` (0 outside)."""
    weight_a = ((xb - qx) * (yc - qy) - (yb - qy) * (xc - qx)) / area
    if not weight_a >= 0.0:  # outside: weight_b and weight_c not needed
        return False, 0.0
    weight_b = ((xc - qx) * (ya - qy) - (yc - qy) * (xa - qx)) / area
    if not weight_b >= 0.0:
        return False, 0.0
    weight_c = 1.0 - weight_a - weight_b
    if not weight_c >= 0.0:
        return False, 0.0
    return True, minimum(weight_a * za + weight_b * zb + weight_c * zc, old)


_LX, _GX, _LY, _GY = 1, 2, 4, 8
"""The bits of a moved node's flags (:func:`image_heights`): fx <= col, fx >= col, fy <= row, fy >= row."""


@numba.njit(cache=True)
def image_heights(
    xs: np.ndarray,
    ys: np.ndarray,
    lit: np.ndarray,
    depth: np.ndarray,
    v: np.ndarray,
    old: np.ndarray,
    dx: float,
    dy: float,
    query_offset: tuple[float, float],
) -> np.ndarray:
    r"""New heights (m, n) of a window after its lit-floor nodes move by :math:`v\,d`, metres.

    Node (i, j) at ``(xs[j], ys[i], lit[i, j])`` moves to :math:`Q = q + v\,d_{ij}`; the moved
    mesh's height at each node (queried ``query_offset`` grid steps off it) is the winding-weighted
    sum of its sheets, each clamped to ``old``; nodes it does not cover keep ``old``, and no node
    rises above ``old``. A triangle's candidate nodes are those of its box on the query grid: the least
    ceil and the largest floor of its moved nodes' positions :math:`f_x = (X - q_{x0})/\Delta x`,
    :math:`f_y` in query-grid units, clamped to the window (the reference's numbers).

    Near nodes (every pulse of an episode: a node moves a few hundredths of a cell): when every moved node
    lies less than a cell from its own node, :math:`j - 1 < f_x < j + 1` and :math:`i - 1 < f_y < i + 1`
    (tested on the computed floats), the nodes are visited instead (:func:`_near_heights`), each testing only
    the eight triangles of its four cells, in the reference's order. The same floats: a triangle of cell
    (i, j) has its nodes' :math:`f_x` in :math:`(j - 1, j + 2)`, so the integers of its box lie in
    :math:`\{j, j + 1\}` (and :math:`\{i, i + 1\}`), inside the window (the clamp changes nothing); a node's
    triangles with it in their box are therefore among those eight, and for an integer c,
    :math:`\lceil \min f_x\rceil \le c \le \lfloor \max f_x\rfloor` iff some node has :math:`f_x \le c`
    and some :math:`f_x \ge c`, which :func:`_near_heights` reads off each node's flags (the node's
    :math:`f_x \le j`, :math:`f_x \ge j`, :math:`f_y \le i`, :math:`f_y \ge i`; a node of another column is
    on one side of c). Each node then adds the same sheets (:func:`_sheet`, the same arguments) in the
    reference's order (lower triangles by rows of cells, then upper ones), from the same zeros. Otherwise
    (or a NaN) triangle by triangle (:func:`_triangle_heights`), a box of one node (nearly every triangle of
    a pulse) tested without a loop.
    """
    m, n = lit.shape
    v0, v1, v2 = v[0], v[1], v[2]
    qx0, qy0 = xs[0] + query_offset[0] * dx, ys[0] + query_offset[1] * dy
    X = np.empty((m, n))
    Y = np.empty((m, n))
    Z = np.empty((m, n))
    flags = np.empty((m, n), np.uint8)  # for a finite fx and an integer j, fx <= j iff ceil(fx) <= j (floor: >=)
    near = True
    for i in range(m):
        for j in range(n):
            d = depth[i, j]
            x, y = xs[j] + v0 * d, ys[i] + v1 * d
            X[i, j], Y[i, j], Z[i, j] = x, y, lit[i, j] + v2 * d
            fx, fy = (x - qx0) / dx, (y - qy0) / dy
            near &= (j - 1.0 < fx) & (fx < j + 1.0) & (i - 1.0 < fy) & (fy < i + 1.0)
            flags[i, j] = (fx <= j) * _LX + (fx >= j) * _GX + (fy <= i) * _LY + (fy >= i) * _GY
    if not near:
        return _triangle_heights(X, Y, Z, *_candidate_ranges(X, Y, qx0, qy0, dx, dy), old, qx0, qy0, dx, dy)
    return _near_heights(X, Y, Z, flags, old, qx0, qy0, dx, dy)


@numba.njit(cache=True)
def _candidate_ranges(X: np.ndarray, Y: np.ndarray, qx0: float, qy0: float, dx: float, dy: float
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    r"""Each moved node's candidate range along x and y (:func:`image_heights`): ``(lo_x, hi_x, lo_y, hi_y)``, the
    ceil and floor of its position in query-grid units (a triangle's: the least ceil and the largest floor of its
    nodes', both monotonic), the position :math:`f_x = (X - q_{x0})/\Delta x` as :func:`image_heights` computes it
    for its flags (the reference's numbers)."""
    m, n = X.shape
    lo_x = np.empty((m, n), np.int64)
    hi_x = np.empty((m, n), np.int64)
    lo_y = np.empty((m, n), np.int64)
    hi_y = np.empty((m, n), np.int64)
    for i in range(m):
        for j in range(n):
            fx, fy = (X[i, j] - qx0) / dx, (Y[i, j] - qy0) / dy
            lo_x[i, j], hi_x[i, j] = int(math.ceil(fx)), int(math.floor(fx))
            lo_y[i, j], hi_y[i, j] = int(math.ceil(fy)), int(math.floor(fy))
    return lo_x, hi_x, lo_y, hi_y


@numba.njit(cache=True, inline="always")
def _add_sheet(X: np.ndarray, Y: np.ndarray, Z: np.ndarray, ia: int, ja: int, ib: int, jb: int, ic: int, jc: int,
               qx: float, qy: float, old: float, total: float, winding: float) -> tuple[float, float]:
    """``(total, winding)`` with the moved triangle (a, b, c)'s signed sheet at (qx, qy) added, if it covers it."""
    xa, ya, za = X[ia, ja], Y[ia, ja], Z[ia, ja]
    xb, yb, zb = X[ib, jb], Y[ib, jb], Z[ib, jb]
    xc, yc, zc = X[ic, jc], Y[ic, jc], Z[ic, jc]
    area = (xb - xa) * (yc - ya) - (yb - ya) * (xc - xa)  # twice the signed area
    if area == 0.0:
        return total, winding
    sign = 1.0 if area > 0.0 else -1.0
    inside, z = _sheet(xa, ya, za, xb, yb, zb, xc, yc, zc, area, qx, qy, old)
    if inside:
        return total + sign * z, winding + sign
    return total, winding


@numba.njit(cache=True)
def _near_heights(X: np.ndarray, Y: np.ndarray, Z: np.ndarray, flags: np.ndarray, old: np.ndarray, qx0: float,
                  qy0: float, dx: float, dy: float) -> np.ndarray:
    """:func:`image_heights` of moved nodes each less than a cell from its own, node by node (its docstring).

    Node (r, c)'s candidates: the lower triangles (i, j), (i, j + 1), (i + 1, j + 1) of cells (r - 1, c - 1),
    (r - 1, c), (r, c - 1), (r, c), then their upper ones (i, j), (i + 1, j + 1), (i + 1, j); each in its box
    when one of its nodes of column c (or row r) has the flag, and the others lie on the needed side.
    """
    m, n = old.shape
    new = np.empty((m, n))
    for r in range(m):
        qy = qy0 + r * dy
        up, down = r >= 1, r < m - 1
        for c in range(n):
            qx = qx0 + c * dx
            h, f = old[r, c], flags[r, c]
            left, right = c >= 1, c < n - 1
            total, winding = 0.0, 0.0
            if up and left and (flags[r - 1, c] | f) & _GX and f & _GY:
                total, winding = _add_sheet(X, Y, Z, r - 1, c - 1, r - 1, c, r, c, qx, qy, h, total, winding)
            if up and right and flags[r - 1, c] & _LX and flags[r, c + 1] & _GY:
                total, winding = _add_sheet(X, Y, Z, r - 1, c, r - 1, c + 1, r, c + 1, qx, qy, h, total, winding)
            if down and left and (f | flags[r + 1, c]) & _GX and (flags[r, c - 1] | f) & _LY:
                total, winding = _add_sheet(X, Y, Z, r, c - 1, r, c, r + 1, c, qx, qy, h, total, winding)
            if down and right and f & _LX and (f | flags[r, c + 1]) & _LY:
                total, winding = _add_sheet(X, Y, Z, r, c, r, c + 1, r + 1, c + 1, qx, qy, h, total, winding)
            if up and left and f & _GX and (f | flags[r, c - 1]) & _GY:
                total, winding = _add_sheet(X, Y, Z, r - 1, c - 1, r, c, r, c - 1, qx, qy, h, total, winding)
            if up and right and (flags[r - 1, c] | f) & _LX and (flags[r, c + 1] | f) & _GY:
                total, winding = _add_sheet(X, Y, Z, r - 1, c, r, c + 1, r, c, qx, qy, h, total, winding)
            if down and left and flags[r + 1, c] & _GX and flags[r, c - 1] & _LY:
                total, winding = _add_sheet(X, Y, Z, r, c - 1, r + 1, c, r + 1, c - 1, qx, qy, h, total, winding)
            if down and right and (f | flags[r + 1, c]) & _LX and f & _LY:
                total, winding = _add_sheet(X, Y, Z, r, c, r + 1, c + 1, r + 1, c, qx, qy, h, total, winding)
            new[r, c] = minimum(h, total / winding) if winding > 0.5 else h
    return new


@numba.njit(cache=True)
def _triangle_heights(X: np.ndarray, Y: np.ndarray, Z: np.ndarray, lo_x: np.ndarray, hi_x: np.ndarray,
                      lo_y: np.ndarray, hi_y: np.ndarray, old: np.ndarray, qx0: float, qy0: float, dx: float,
                      dy: float) -> np.ndarray:
    """:func:`image_heights` of any moved nodes (X, Y, Z) (m, n) with their candidate ranges, triangle by triangle."""
    m, n = old.shape
    total = np.zeros((m, n))
    winding = np.zeros((m, n))
    for upper in range(2):  # the reference lists every lower triangle, then every upper one
        for i in range(m - 1):
            for j in range(n - 1):
                # lower: (i, j), (i, j + 1), (i + 1, j + 1); upper: (i, j), (i + 1, j + 1), (i + 1, j)
                ib, jb, ic, jc = i + upper, j + 1, i + 1, j + 1 - upper
                j0 = max(min(min(lo_x[i, j], lo_x[ib, jb]), lo_x[ic, jc]), 0)
                j1 = min(max(max(hi_x[i, j], hi_x[ib, jb]), hi_x[ic, jc]), n - 1)
                if j0 > j1:
                    continue
                i0 = max(min(min(lo_y[i, j], lo_y[ib, jb]), lo_y[ic, jc]), 0)
                i1 = min(max(max(hi_y[i, j], hi_y[ib, jb]), hi_y[ic, jc]), m - 1)
                if i0 > i1:
                    continue
                xa, ya, za = X[i, j], Y[i, j], Z[i, j]
                xb, yb, zb = X[ib, jb], Y[ib, jb], Z[ib, jb]
                xc, yc, zc = X[ic, jc], Y[ic, jc], Z[ic, jc]
                area = (xb - xa) * (yc - ya) - (yb - ya) * (xc - xa)  # twice the signed area
                if area == 0.0:
                    continue
                sign = 1.0 if area > 0.0 else -1.0
                if i0 == i1 and j0 == j1:  # one candidate node (most triangles): no loop
                    inside, z = _sheet(xa, ya, za, xb, yb, zb, xc, yc, zc, area, qx0 + j0 * dx, qy0 + i0 * dy,
                                       old[i0, j0])
                    if inside:
                        total[i0, j0] += sign * z
                        winding[i0, j0] += sign
                    continue
                for row in range(i0, i1 + 1):
                    qy = qy0 + row * dy
                    for col in range(j0, j1 + 1):
                        inside, z = _sheet(xa, ya, za, xb, yb, zb, xc, yc, zc, area, qx0 + col * dx, qy, old[row, col])
                        if inside:
                            total[row, col] += sign * z
                            winding[row, col] += sign
    new = old.copy()
    for i in range(m):
        for j in range(n):
            if winding[i, j] > 0.5:
                new[i, j] = minimum(old[i, j], total[i, j] / winding[i, j])
    return new
