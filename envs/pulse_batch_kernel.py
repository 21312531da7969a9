r"""The Gaussian pulse of an env step compiled with numba, split around one numpy ``exp`` (:mod:`~lasersim.envs.pulse_batch`).

Every function repeats, in its order, the floating-point operations of the numpy path it replaces,
so that the same pulse gives the same floats bit for bit (``tests/test_pulse_batch.py``):

- :func:`beam_of`: the planned beam :math:`v(\theta) = R_x R_y R_z (0, 0, -1)`
  (:func:`lasersim.rotation.incident_vector`'s scalar expressions) and the planned centre's height;
- :func:`pulse_arguments` (the contour's lattice points, :func:`lasersim.field_kernel.lattice_points`, and
  :func:`point_arguments`, :func:`node_arguments`): the exponent :math:`-s^2 / (2\sigma^2)` of each point, with
  :math:`s^2 = p_0^2 + p_1^2` from :func:`lasersim.beam_profile._project`'s three-term sums over
  :func:`lasersim.beam_profile._plane_basis`; the caller takes the exponential of every env's
  arguments in one numpy call (numba's ``exp`` and numpy's SIMD ``exp`` differ in the last bit for a
  few per cent of arguments; numpy's gives each element the same float whatever the array's length
  or offset, a test checks it);
- :func:`contour_cost`: the ablated contour :math:`Q = q + v\,d`, the field there and the paper's
  obstacle cost summed as ``np.sum`` sums (:func:`pairwise_total`);
- :func:`vertical_heights`, :func:`tilted_heights`: the new heights of the window
  (vertical: :math:`h + v_z d`; tilted: the winding re-sampling of
  :func:`lasersim.carving_kernel.image_heights`); :func:`window_volumes`: the over-cut columns and the
  removed and healthy sums (:meth:`lasersim.tissue.TissueState.predict_pulse`) into the caller's scratch
  arrays; :func:`carve_pulse`: a pulse's in one call, stopping at its lowest node when it cuts too deep;
- :func:`commit_window`: the heightfield's range check (:func:`window_holds`: the lowest new node and the rows'
  highest old ones, every new height only where those lie above the range), then
  :func:`store_window`: MuJoCo's heightfield write-back and the commit into the tissue's arrays in one pass (the
  resection task's compiled pulse, :mod:`~lasersim.envs.resection_pulse`, calls it alone);
  :func:`commit_and_observe`: :func:`store_window` (its caller checked the range), then the next observation's
  float32 patches, cast and clipped as :meth:`~lasersim.envs.ablation_task.AblationTask.clip_observation` does.

No ``fastmath`` (no contraction into fused multiply-adds), single-threaded, cached on disk.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from lasersim.carving_kernel import image_heights
from lasersim.envs.heightfield_kernel import holds, in_range, normalised, show_window
from lasersim.field_kernel import bilinear, lattice_points, patch_values, sdf_value
from lasersim.numpy_minmax import first_least
from lasersim.overcut_kernel import overcut_window
from lasersim.pairwise_sum import BLOCK, UNROLL, block_sum
from lasersim.units import MM3_PER_M3, MM_PER_M



@numba.njit(cache=True)
def pairwise_sum(values: np.ndarray, start: int, count: int) -> float:
    """numpy's pairwise sum of ``values[start:start + count]`` (contiguous): blocks of 128, halves at multiples of 8.

    The recursion ``sum(a) = sum(a[:h]) + sum(a[h:])`` (h = n/2 rounded down to a multiple of 8), walked with
    an explicit stack (numba's disk cache does not keep recursive functions). A frame's state: 0 not yet
    split, 1 waiting for its left half, 2 for its right half (its left half's sum kept).
    """
    starts = np.empty(64, np.int64)
    counts = np.empty(64, np.int64)
    halves = np.empty(64, np.int64)
    states = np.zeros(64, np.int64)
    lefts = np.empty(64)
    top = 0
    starts[0], counts[0] = start, count
    while True:
        if counts[top] > BLOCK:
            half = counts[top] // 2
            half -= half % UNROLL
            halves[top], states[top] = half, 1
            top += 1
            starts[top], counts[top], states[top] = starts[top - 1], half, 0
            continue
        result = block_sum(values, starts[top], counts[top])
        top -= 1
        while top >= 0 and states[top] == 2:  # right halves done: add to their left halves
            result = lefts[top] + result
            top -= 1
        if top < 0:
            return result
        lefts[top], states[top] = result, 2  # a left half done: its right half next
        top += 1
        starts[top] = starts[top - 1] + halves[top - 1]
        counts[top], states[top] = counts[top - 1] - halves[top - 1], 0


@numba.njit(cache=True)
def pairwise_total(values: np.ndarray) -> float:
    """``float(values.sum())`` of a C-contiguous array (its values in memory order, from 0)."""
    flat = values.ravel()
    return 0.0 + pairwise_sum(flat, 0, flat.size)


@numba.njit(cache=True)
def beam_of(heights: np.ndarray, x0: float, y0: float, dx: float, dy: float, px: float, py: float,
            tx: float, ty: float, tz: float, out: np.ndarray) -> None:
    """Write the planned centre (px, py, h(px, py)) into ``out[:3]`` and the unit beam v(theta) into ``out[3:]``."""
    out[0], out[1] = px, py
    out[2] = bilinear(heights, x0, y0, dx, dy, px, py)
    cx, sx, cy, sy, cz, sz = math.cos(tx), math.sin(tx), math.cos(ty), math.sin(ty), math.cos(tz), math.sin(tz)
    ux, uy, uz = 0.0, 0.0, -1.0
    w0, w1, w2 = cz * ux - sz * uy, sz * ux + cz * uy, uz
    p0, p1, p2 = cy * w0 + sy * w2, w1, -sy * w0 + cy * w2
    out[3], out[4], out[5] = p0, cx * p1 - sx * p2, sx * p1 + cx * p2


@numba.njit(cache=True)
def _basis(v: np.ndarray) -> tuple[float, float, float, float, float, float]:
    """The two columns of ``beam_profile._plane_basis(v)``: (a0, a1, a2), (b0, b1, b2)."""
    x, y, z = v[0], v[1], v[2]
    sign = math.copysign(1.0, z)
    a = -1.0 / (sign + z)
    b = x * y * a
    return 1.0 + sign * x * x * a, sign * b, -sign * x, b, sign + y * y * a, -y


@numba.njit(cache=True, inline="always")
def _projection(center: np.ndarray, v: np.ndarray) -> tuple[float, float, float, float, float, float, float, float]:
    """The plane basis columns of ``v`` (:func:`_basis`) and the centre's coordinates along them."""
    a0, a1, a2, b0, b1, b2 = _basis(v)
    cx, cy, cz = center[0], center[1], center[2]
    return a0, a1, a2, b0, b1, b2, (a0 * cx + a1 * cy) + a2 * cz, (b0 * cx + b1 * cy) + b2 * cz


@numba.njit(cache=True)
def point_arguments(points: np.ndarray, center: np.ndarray, v: np.ndarray, scale: float, out: np.ndarray,
                    start: int) -> int:
    r"""Write :math:`s^2` ``scale`` (``scale`` :math:`= -1/(2\sigma^2)`) of each row of ``points`` (N, 3) into
    ``out[start:]``; return the end."""
    a0, a1, a2, b0, b1, b2, off_a, off_b = _projection(center, v)
    k = start
    for i in range(points.shape[0]):
        x, y, z = points[i, 0], points[i, 1], points[i, 2]
        p = ((x * a0 + a1 * y) + a2 * z) - off_a
        q = ((x * b0 + b1 * y) + b2 * z) - off_b
        out[k] = (p * p + q * q) * scale
        k += 1
    return k


@numba.njit(cache=True)
def node_arguments(xs: np.ndarray, ys: np.ndarray, zs: np.ndarray, row0: int, col0: int, center: np.ndarray,
                   v: np.ndarray, scale: float, out: np.ndarray, start: int) -> int:
    """:func:`point_arguments` of the nodes ``(xs[j], ys[i], zs[row0 + i, col0 + j])``, row by row.

    Each row of ``zs`` is read as a 1-D view, contiguous for a C-contiguous ``zs`` (a whole grid with the
    window's offset, or a lit floor): numba then vectorises the loop, a few times faster than over a window view
    of strided rows. The row's term :math:`a_1 y` is computed once (the same float).
    """
    a0, a1, a2, b0, b1, b2, off_a, off_b = _projection(center, v)
    m, n = ys.size, xs.size
    for i in range(m):
        ya, yb = a1 * ys[i], b1 * ys[i]
        row, line = zs[row0 + i, col0:col0 + n], out[start + i * n:start + (i + 1) * n]
        for j in range(n):
            x, z = xs[j], row[j]
            p = ((x * a0 + ya) + a2 * z) - off_a
            q = ((x * b0 + yb) + b2 * z) - off_b
            line[j] = (p * p + q * q) * scale
    return start + m * n


@numba.njit(cache=True)
def pulse_arguments(
    heights: np.ndarray, x: np.ndarray, y: np.ndarray, dx: float, dy: float, offsets: np.ndarray, bound: float,
    planned: np.ndarray, unit: np.ndarray, contour_scale: float, r0: int, r1: int, c0: int, c1: int, lit: np.ndarray,
    center: np.ndarray, v: np.ndarray, scale: float, out: np.ndarray, start: int,
) -> tuple[np.ndarray, int, int]:
    """Pass 1 of a pulse: the contour's lattice points around ``planned`` (``offsets`` empty: none) and the exponents.

    Writes the contour points' exponents (nominal beam ``unit`` at ``planned``, ``contour_scale``) from
    ``start`` on, then the window ``[r0:r1, c0:c1]``'s lit-floor nodes' (``lit`` (r1 - r0, c1 - c0), carving
    beam ``v`` at ``center``, ``scale``). Returns the points (:func:`lasersim.field_kernel.lattice_points`,
    (N, 3)), where the window's exponents start and where they end.
    """
    return _pulse_arguments(heights, x, y, dx, dy, offsets, bound, planned, unit, contour_scale, r0, r1, c0, c1, lit,
                            0, 0, center, v, scale, out, start)


@numba.njit(cache=True, inline="always")
def _pulse_arguments(
    heights: np.ndarray, x: np.ndarray, y: np.ndarray, dx: float, dy: float, offsets: np.ndarray, bound: float,
    planned: np.ndarray, unit: np.ndarray, contour_scale: float, r0: int, r1: int, c0: int, c1: int, lit: np.ndarray,
    lit_row: int, lit_col: int, center: np.ndarray, v: np.ndarray, scale: float, out: np.ndarray, start: int,
) -> tuple[np.ndarray, int, int]:
    """:func:`pulse_arguments` with the lit floor's nodes at ``lit[lit_row:, lit_col:]`` (a whole grid: its window)."""
    points = lattice_points(heights, x[0], y[0], dx, dy, x[-1], y[-1], offsets, planned[0], planned[1], bound)
    middle = point_arguments(points, planned, unit, contour_scale, out, start)
    end = node_arguments(x[c0:c1], y[r0:r1], lit, lit_row, lit_col, center, v, scale, out, middle)
    return points, middle, end


@numba.njit(cache=True)
def contour_cost(points: np.ndarray, exps: np.ndarray, start: int, amplitude: float, v: np.ndarray, eps: float,
                 values: np.ndarray, origin: np.ndarray, inv_spacing: np.ndarray, spacing: np.ndarray) -> float:
    r"""The paper's contour cost :math:`\sum_i C(\phi(q_i + v\,d_i))` with :math:`d_i` = ``amplitude`` ``exps[start + i]``, m.

    :math:`C(\phi) = (\epsilon - \mathrm{clip}(\phi, 0, \epsilon))^2 / (2\epsilon) - \min(\phi, 0)`
    (:class:`lasersim.obstacle_cost.ObstacleCost`), summed as ``np.sum`` sums.
    """
    count = points.shape[0]
    cost = np.empty(count)
    half_inv = 0.5 / eps
    for i in range(count):
        d = exps[start + i] * amplitude
        phi = sdf_value(values, origin, inv_spacing, spacing, points[i, 0] + d * v[0], points[i, 1] + d * v[1],
                        points[i, 2] + d * v[2])
        margin = eps - min(max(phi, 0.0), eps)
        cost[i] = margin * margin * half_inv - min(phi, 0.0)
    return pairwise_total(cost)


@numba.njit(cache=True)
def vertical_heights(heights: np.ndarray, r0: int, r1: int, c0: int, c1: int, exps: np.ndarray, start: int,
                     amplitude: float, vz: float, new: np.ndarray) -> None:
    """The new heights :math:`h + v_z d` of a vertical carve of the window ``[r0:r1, c0:c1]`` into ``new`` (m, n).

    :math:`d` = ``amplitude * exps[start:]`` row by row; ``new`` may be those exponents themselves (each is read
    before its node is written).
    """
    n = c1 - c0
    for i in range(r1 - r0):
        row, depth, out = heights[r0 + i, c0:c1], exps[start + i * n:start + (i + 1) * n], new[i]
        for j in range(n):
            out[j] = row[j] + vz * (depth[j] * amplitude)


@numba.njit(cache=True)
def tilted_heights(heights: np.ndarray, r0: int, r1: int, c0: int, c1: int, xs: np.ndarray, ys: np.ndarray,
                   lit: np.ndarray, exps: np.ndarray, start: int, amplitude: float, v: np.ndarray, dx: float,
                   dy: float, query_offset: tuple[float, float]) -> np.ndarray:
    """The new heights of a tilted carve of the window: :func:`lasersim.carving_kernel.image_heights` of the lit floor
    ``lit`` moved by :math:`v d`, :math:`d` = ``amplitude * exps[start:]`` row by row."""
    m, n = r1 - r0, c1 - c0
    depth = np.empty((m, n))
    for i in range(m):
        for j in range(n):
            depth[i, j] = exps[start + i * n + j] * amplitude
    # the grid's window as a view: image_heights returns a new array, never the grid's
    return image_heights(xs, ys, lit, depth, v, heights[r0:r1, c0:c1], dx, dy, query_offset)


@numba.njit(cache=True)
def window_volumes(heights: np.ndarray, r0: int, c0: int, new: np.ndarray, xs: np.ndarray, ys: np.ndarray,
                   fractions: np.ndarray, k_pos: np.ndarray, k_neg: np.ndarray, values: np.ndarray,
                   origin: np.ndarray, inv_spacing: np.ndarray, spacing: np.ndarray, healthy: np.ndarray,
                   cut: np.ndarray) -> tuple[float, float]:
    """The removed and healthy sums (m) of the window at (``r0``, ``c0``) carved to ``new`` (m, n), as ``np.sum`` sums.

    Writes each column's over-cut depth into ``healthy`` (m, n) (:func:`lasersim.overcut_kernel.overcut_window`) and
    its cut :math:`h - h_{new}` into ``cut`` (>= m n, row by row): scratch arrays the caller reuses.
    """
    m, n = new.shape
    for i in range(m):
        row, carved, out = heights[r0 + i, c0:c0 + n], new[i], cut[i * n:(i + 1) * n]
        for j in range(n):
            out[j] = row[j] - carved[j]
    overcut_window(xs, ys, heights, r0, c0, new, fractions, k_pos, k_neg, values, origin, inv_spacing, spacing, healthy)
    return 0.0 + pairwise_sum(cut, 0, m * n), pairwise_total(healthy) if _any_nonzero(healthy) else 0.0


@numba.njit(cache=True)
def _any_nonzero(values: np.ndarray) -> bool:
    """Whether a C-contiguous array holds a value other than 0 (a NaN counts); without a branch (vectorised).

    The over-cut lengths are +0 or positive (never -0), so without one their ``np.sum`` is 0.0.
    """
    flat = values.ravel()
    found = False
    for k in range(flat.size):
        found |= flat[k] != 0.0
    return found


@numba.njit(cache=True)
def carve_pulse(
    points: np.ndarray, exps: np.ndarray, contour_start: int, contour_amplitude: float, unit: np.ndarray, eps: float,
    heights: np.ndarray, r0: int, r1: int, c0: int, c1: int, xs: np.ndarray, ys: np.ndarray, lit: np.ndarray,
    start: int, amplitude: float, v: np.ndarray, dx: float, dy: float, query_offset: tuple[float, float],
    fractions: np.ndarray, k_pos: np.ndarray, k_neg: np.ndarray, values: np.ndarray, origin: np.ndarray,
    inv_spacing: np.ndarray, spacing: np.ndarray, floor: float,
) -> tuple[float, np.ndarray, np.ndarray, float, float, float]:
    """Pass 3 of a pulse in one call: the new heights and lowest node (:func:`~lasersim.numpy_minmax.first_least`),
    then :func:`contour_cost` (0 without points) and :func:`window_volumes`: ``(cost, new, healthy, cut, overcut,
    lowest)``.

    The depths are ``amplitude * exps[start:]`` over the lit floor ``lit`` (the window's nodes row by
    row); a vertical beam moves each node straight down, a tilted one re-samples the moved mesh. A pulse
    whose lowest node lies below ``floor`` (refused by the caller) returns its lowest node alone: the
    rest NaN and empty arrays.
    """
    m, n = r1 - r0, c1 - c0
    if v[0] == 0.0 and v[1] == 0.0:
        new = np.empty((m, n))
        vertical_heights(heights, r0, r1, c0, c1, exps, start, amplitude, v[2], new)
    else:
        new = tilted_heights(heights, r0, r1, c0, c1, xs, ys, lit, exps, start, amplitude, v, dx, dy, query_offset)
    lowest = first_least(new)
    if lowest < floor:
        return np.nan, new[:0], new[:0], np.nan, np.nan, lowest
    cost = contour_cost(points, exps, contour_start, contour_amplitude, unit, eps, values, origin, inv_spacing,
                        spacing)
    healthy = np.empty((m, n))
    cut, overcut = window_volumes(heights, r0, c0, new, xs, ys, fractions, k_pos, k_neg, values, origin, inv_spacing,
                                  spacing, healthy, np.empty(m * n))
    return cost, new, healthy, cut, overcut, lowest


@numba.njit(cache=True, inline="always")
def window_holds(new: np.ndarray, lowest: float, tops: np.ndarray, z_frame: float, hfield_scale: float,
                 tolerance: float) -> bool:
    """Whether the heightfield holds every height of a carved window ``new`` (m, n), its lowest node ``lowest``
    (:func:`~lasersim.numpy_minmax.first_least`'s: NaN if one is) and ``tops`` the highest old node of each of its
    rows (``row_top``): heights only fall in a pulse, so they bound every new height and decide
    (:func:`~lasersim.envs.heightfield_kernel.holds`); only if a row's lies above the range is every new height
    checked (:func:`~lasersim.envs.heightfield_kernel.in_range`), the answer ``in_range(new)`` gives."""
    if not holds(lowest, z_frame, hfield_scale, tolerance):
        return False
    return holds(tops.max(), z_frame, hfield_scale, tolerance) or in_range(new, z_frame, hfield_scale, tolerance)


@numba.njit(cache=True)
def commit_window(
    heights: np.ndarray, overcut: np.ndarray, row_top: np.ndarray, r0: int, c0: int, new: np.ndarray,
    healthy: np.ndarray, lowest: float, block: np.ndarray, z_frame: float, hfield_scale: float, tolerance: float,
    twin: np.ndarray, row_stride: int, col_stride: int, patch: np.ndarray, patch_row: int, patch_col: int,
) -> bool:
    """Write the carved window ``new`` (m, n, at most the old heights there; ``lowest`` its lowest node) at (``r0``,
    ``c0``) into MuJoCo's ``block`` and the tissue's arrays.

    :meth:`lasersim.envs.heightfield.HeightfieldWriter.write`'s range check first (:func:`window_holds`: nothing
    changed if a height lies outside it), then :func:`store_window`. Returns False, having changed nothing, if the
    heightfield rejects a height.
    """
    m, n = new.shape
    if m * n and not window_holds(new, lowest, row_top[r0:r0 + m], z_frame, hfield_scale, tolerance):
        return False
    store_window(heights, overcut, row_top, r0, c0, new, healthy, block, z_frame, hfield_scale, twin, row_stride,
                 col_stride, patch, patch_row, patch_col)
    return True


@numba.njit(cache=True, inline="always")  # inlined into commit_window and commit_and_observe: no call per env
def store_window(
    heights: np.ndarray, overcut: np.ndarray, row_top: np.ndarray, r0: int, c0: int, new: np.ndarray,
    healthy: np.ndarray, block: np.ndarray, z_frame: float, hfield_scale: float, twin: np.ndarray, row_stride: int,
    col_stride: int, patch: np.ndarray, patch_row: int, patch_col: int,
) -> None:
    """The write-back and commit of a window whose heights the heightfield holds (checked by the caller).

    Row by row, in a loop without a branch (vectorised), MuJoCo's ``block`` value
    (:func:`~lasersim.envs.heightfield_kernel.normalised`, as :func:`~lasersim.envs.heightfield_kernel.write_window`
    stores it) and :meth:`lasersim.tissue.TissueState.commit`'s heights; ``overcut`` gains ``healthy`` only in the
    rows where that is not all zero (adding a zero changes no over-cut depth: they are sums of non-negative lengths
    from +0, never -0, so most of the window's over-cut rows stay out of cache); then ``row_top`` (each row's
    highest node) is :func:`_row_top`'s for a row whose highest node lay in the window (else it stays the highest:
    heights only fall in a pulse, ``new`` <= the old window); then the twin and patch
    (:func:`~lasersim.envs.heightfield_kernel.show_window`).
    """
    m, n = new.shape
    for i in range(m):
        top = row_top[r0 + i]
        reached = gained = False  # whether the row's highest node may lie in the window, whether it gains over-cut
        line, gain, out, stored = new[i], healthy[i], heights[r0 + i, c0:c0 + n], block[r0 + i, c0:c0 + n]
        for j in range(n):  # without a branch: vectorised
            value = line[j]
            stored[j] = normalised(value, z_frame, hfield_scale)
            reached |= out[j] >= top
            out[j] = value
            gained |= gain[j] != 0.0
        if gained:  # (adding a zero changes no depth: vectorised)
            depth = overcut[r0 + i, c0:c0 + n]
            for j in range(n):
                depth[j] += gain[j]
        if reached:
            row_top[r0 + i] = _row_top(heights[r0 + i], c0, c0 + n, top)
    show_window(block, r0, c0, m, n, twin, row_stride, col_stride, patch, patch_row, patch_col)


@numba.njit(cache=True)
def commit_and_observe(
    heights: np.ndarray, overcut: np.ndarray, row_top: np.ndarray, r0: int, c0: int, new: np.ndarray,
    healthy: np.ndarray, block: np.ndarray, z_frame: float, hfield_scale: float, twin: np.ndarray, row_stride: int,
    col_stride: int, patch: np.ndarray, patch_row: int, patch_col: int, x0: float, y0: float, dx: float, dy: float,
    aim_x: float, aim_y: float, offsets: np.ndarray, below: float,
    values: np.ndarray, origin: np.ndarray, inv_spacing: np.ndarray, spacing: np.ndarray, centroid: np.ndarray,
    axis: np.ndarray, progress: float, limits: np.ndarray, index: int, out_height: np.ndarray, out_phi: np.ndarray,
    out_beam: np.ndarray, out_center: np.ndarray, out_progress: np.ndarray,
) -> None:
    """Commit a carved window, write it back into MuJoCo's heightfield and write row ``index`` of the observation.

    The commit and write-back are :func:`store_window`'s: the caller checked that the heightfield holds the
    window's heights (:func:`batch_carve_commit`: its lowest new node); the observation
    :meth:`AblationTask.observation` around ``(aim_x, aim_y)`` on the new surface, float32 and clipped into
    ``limits`` (height, phi, beam, centre bounds, mm; progress in [0, 1]).
    """
    store_window(heights, overcut, row_top, r0, c0, new, healthy, block, z_frame, hfield_scale, twin, row_stride,
                 col_stride, patch, patch_row, patch_col)
    aim_z = bilinear(heights, x0, y0, dx, dy, aim_x, aim_y)
    z, phi = patch_values(heights, x0, y0, dx, dy, offsets, aim_x, aim_y, below, values, origin, inv_spacing, spacing)
    side = out_height.shape[1]
    for k in range(z.size):
        out_height[index, k // side, k % side] = _clip32((z[k] - aim_z) * MM_PER_M, limits[0])
    for k in range(phi.size):
        out_phi[index, k // (side * side), (k // side) % side, k % side] = _clip32(phi[k] * MM_PER_M, limits[1])
    aim = (aim_x, aim_y, aim_z)
    for k in range(3):
        out_center[index, k] = _clip32((aim[k] - centroid[k]) * MM_PER_M, limits[3])
        out_beam[index, k] = _clip32(axis[k], limits[2])
    value = np.float32(progress)
    out_progress[index, 0] = min(max(value, np.float32(0.0)), np.float32(1.0))


@numba.njit(cache=True)
def _row_top(row: np.ndarray, c0: int, c1: int, top: float) -> float:
    """``row.max()`` of a row whose nodes ``[c0, c1)`` just fell from at most ``top``, its highest node before.

    A node outside them still at ``top`` is the highest: found, the rest of the row is not searched (a zero
    ``top`` is searched whole: a tie of signed zeros may give either).
    """
    if top != 0.0:
        for j in range(c0):
            if row[j] == top:
                return top
        for j in range(c1, row.size):
            if row[j] == top:
                return top
    return row.max()


@numba.njit(cache=True)
def _clip32(value: float, limit: float) -> np.float32:
    """``np.minimum(np.maximum(np.float32(value), -limit), limit)`` with float32 bounds."""
    bound = np.float32(limit)
    return min(max(np.float32(value), -bound), bound)



# -- a batch of N envs in three calls (:class:`~lasersim.envs.pulse_batch.PulseBatch`) --------------------------------
# Each env's arrays enter as the addresses of their data (an (N, len(ARRAYS)) int64 table) and their shapes, so
# that one call reaches every env's own arrays in place, whatever N (one compiled specialisation); the caller keeps
# the arrays alive and C-contiguous while the table holds them (:class:`~lasersim.envs.pulse_batch.PulseBatch`).

ARRAYS = ("heights", "overcut", "raster", "lit", "observation_offsets", "row_top", "x", "y", "origin", "inv_spacing",
          "spacing", "fractions", "contour_offsets", "block", "twin", "patch", "k_pos", "k_neg", "values")
"""The per-env arrays of the address table, in its column order: float64 2-D (heights to observation_offsets),
float64 1-D (row_top to contour_offsets), float32 2-D (the heightfield's blocks), int16 2-D (the sign tables),
float64 3-D (the field's values)."""
(I_HEIGHTS, I_OVERCUT, I_RASTER, I_LIT, I_OBS_OFFSETS, I_ROW_TOP, I_X, I_Y, I_ORIGIN, I_INV_SPACING, I_SPACING,
 I_FRACTIONS, I_CONTOUR, I_BLOCK, I_TWIN, I_PATCH, I_K_POS, I_K_NEG, I_VALUES) = range(len(ARRAYS))
"""The columns of :data:`ARRAYS` in the table."""


@intrinsic
def _pointer(typingctx, address):
    """The integer ``address`` as a ``void*`` (for :func:`numba.carray`)."""
    if not isinstance(address, types.Integer):
        return None

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)

    return types.voidptr(address), codegen


@numba.njit(cache=True)
def _f8(table: np.ndarray, shapes: np.ndarray, i: int, k: int) -> np.ndarray:
    """Env ``i``'s float64 2-D array ``k`` of the table."""
    return numba.carray(_pointer(table[i, k]), (shapes[i, k, 0], shapes[i, k, 1]), np.float64)


@numba.njit(cache=True)
def _f8_1d(table: np.ndarray, shapes: np.ndarray, i: int, k: int) -> np.ndarray:
    """Env ``i``'s float64 1-D array ``k`` of the table."""
    return numba.carray(_pointer(table[i, k]), shapes[i, k, 0], np.float64)


@numba.njit(cache=True)
def _f4(table: np.ndarray, shapes: np.ndarray, i: int, k: int) -> np.ndarray:
    """Env ``i``'s float32 2-D array ``k`` of the table."""
    return numba.carray(_pointer(table[i, k]), (shapes[i, k, 0], shapes[i, k, 1]), np.float32)


@numba.njit(cache=True)
def _i2(table: np.ndarray, shapes: np.ndarray, i: int, k: int) -> np.ndarray:
    """Env ``i``'s int16 2-D array ``k`` of the table."""
    return numba.carray(_pointer(table[i, k]), (shapes[i, k, 0], shapes[i, k, 1]), np.int16)


@numba.njit(cache=True)
def _field(table: np.ndarray, shapes: np.ndarray, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Env ``i``'s field arrays ``(values, origin, inv_spacing, spacing)``."""
    values = numba.carray(_pointer(table[i, I_VALUES]), (shapes[i, I_VALUES, 0], shapes[i, I_VALUES, 1],
                                                         shapes[i, I_VALUES, 2]), np.float64)
    return (values, _f8_1d(table, shapes, i, I_ORIGIN), _f8_1d(table, shapes, i, I_INV_SPACING),
            _f8_1d(table, shapes, i, I_SPACING))


@numba.njit(cache=True)
def batch_beams(rows: np.ndarray, table: np.ndarray, shapes: np.ndarray, grids: np.ndarray, indices: np.ndarray,
                thetas: np.ndarray, out: np.ndarray) -> None:
    """:func:`beam_of` of each env ``i`` in ``rows``: its raster pulse ``indices[i]`` at ``thetas[i]`` into ``out[i]``.

    ``grids`` (N, 5): x0, y0, dx, dy and the cell area of each env's grid; ``out`` (N, 6).
    """
    for i in rows:
        grid, raster = grids[i], _f8(table, shapes, i, I_RASTER)
        beam_of(_f8(table, shapes, i, I_HEIGHTS), grid[0], grid[1], grid[2], grid[3], raster[indices[i], 0],
                raster[indices[i], 1], thetas[i, 0], thetas[i, 1], thetas[i, 2], out[i])


@numba.njit(cache=True)
def _index_range(start: float, size: int, step: float, center: float, half_width: float) -> tuple[int, int]:
    """:meth:`lasersim.tissue.TissueState._index_range`'s (start, stop)."""
    lo = min(max(math.ceil((center - half_width - start) / step - 1e-9), 0), size)
    hi = min(max(math.floor((center + half_width - start) / step + 1e-9) + 1, 0), size)
    return lo, max(lo, hi)


@numba.njit(cache=True)
def vertical_window(q: np.ndarray, v: np.ndarray, amplitude: float, lowest: float, highest: float, s_max: float,
                    x: np.ndarray, y: np.ndarray, dx: float, dy: float) -> tuple[int, int, int, int, bool]:
    """:meth:`lasersim.tissue.TissueState._window` of a beam with v_x = v_y = 0: (r0, r1, c0, c1, finite).

    The method's operations in their order (``v_i ** 2`` is ``v_i * v_i`` for v_i = 0; Python's ``min`` and
    ``max`` of the offsets keep the first of equal values, as here). ``finite`` False: the window's bounds
    overflow (the method's ParameterError), the rest is then meaningless.
    """
    bounds = np.empty(4, np.int64)
    rise0, rise1, rise2 = lowest - q[2], highest - q[2], q[2] - q[2]
    for k in range(2):
        i = 1 - k
        o0, o1, o2 = rise0 * v[i] / v[2], rise1 * v[i] / v[2], rise2 * v[i] / v[2]
        low_o, high_o = o0, o0
        if o1 < low_o:
            low_o = o1
        if o2 < low_o:
            low_o = o2
        if o1 > high_o:
            high_o = o1
        if o2 > high_o:
            high_o = o2
        reach = s_max * math.sqrt(1.0 + v[i] * v[i] / (v[2] * v[2])) + amplitude * abs(v[i])
        low, high = q[i] + low_o - reach, q[i] + high_o + reach
        if not math.isfinite(high - low):
            return 0, 0, 0, 0, False
        axis, step = (y, dy) if k == 0 else (x, dx)
        lo, hi = _index_range(axis[0], axis.size, step, 0.5 * (low + high), 0.5 * (high - low))
        bounds[2 * k], bounds[2 * k + 1] = lo, hi
    return bounds[0], bounds[1], bounds[2], bounds[3], True


@numba.njit(cache=True)
def batch_arguments(
    rows: np.ndarray, table: np.ndarray, shapes: np.ndarray, given: np.ndarray, windows: np.ndarray,
    grids: np.ndarray, lowests: np.ndarray, s_maxs: np.ndarray, amplitudes: np.ndarray, bounds: np.ndarray,
    planned: np.ndarray, units: np.ndarray, centers: np.ndarray, depth_vs: np.ndarray, scales: np.ndarray,
    buffer: np.ndarray, points: np.ndarray, counts: np.ndarray, starts: np.ndarray, states: np.ndarray,
) -> tuple[np.ndarray, int]:
    """The step's ``arguments`` call for the envs ``rows``: each one's window, contour points and exponents, in turn.

    An env with ``given[i]`` has its window ``windows[i]`` (r0, r1, c0, c1) and lit floor (the table's ``lit``)
    from :meth:`~lasersim.tissue.TissueState.carve_nodes`; any other's beam is vertical, its window
    :func:`vertical_window`'s (written into ``windows[i]``), its lit floor the window's heights. Per env
    :func:`pulse_arguments` writes into ``buffer`` from where the last env's ended; its points go into
    ``points[i, :counts[i]]``, where its contour's and window's exponents start into ``starts[i]``.
    ``states[i]``: 0 fired, 1 no window (the env's own path), 2 a window beyond the float range.
    Returns the buffer (a larger copy when it was too small) and the end of the exponents.
    """
    end = 0
    for i in rows:
        grid, heights = grids[i], _f8(table, shapes, i, I_HEIGHTS)
        x, y = _f8_1d(table, shapes, i, I_X), _f8_1d(table, shapes, i, I_Y)
        if given[i]:
            r0, r1, c0, c1 = windows[i, 0], windows[i, 1], windows[i, 2], windows[i, 3]
            lit, lit_row, lit_col = _f8(table, shapes, i, I_LIT), 0, 0
        else:
            r0, r1, c0, c1, finite = vertical_window(centers[i], depth_vs[i], amplitudes[i], lowests[i],
                                                     _f8_1d(table, shapes, i, I_ROW_TOP).max(), s_maxs[i], x, y,
                                                     grid[2], grid[3])
            if not finite:
                states[i] = 2
                continue
            if r0 >= r1 or c0 >= c1:
                states[i] = 1
                continue
            windows[i, 0], windows[i, 1], windows[i, 2], windows[i, 3] = r0, r1, c0, c1
            lit, lit_row, lit_col = heights, r0, c0  # the window's own heights are its lit floor
        states[i] = 0
        offsets = _f8_1d(table, shapes, i, I_CONTOUR)
        need = end + (r1 - r0) * (c1 - c0) + offsets.size * offsets.size
        if need > buffer.size:
            grown = np.empty(2 * need)
            grown[:end] = buffer[:end]
            buffer = grown
        found, middle, stop = _pulse_arguments(
            heights, x, y, grid[2], grid[3], offsets, bounds[i], planned[i], units[i], scales[i, 0], r0, r1, c0, c1,
            lit, lit_row, lit_col, centers[i], depth_vs[i], scales[i, 1], buffer, end)
        counts[i] = found.shape[0]
        points[i, :found.shape[0]] = found
        starts[i, 0], starts[i, 1] = end, middle
        end = stop
    return buffer, end


@numba.njit(cache=True)
def batch_carve_commit(
    rows: np.ndarray, table: np.ndarray, shapes: np.ndarray, exps: np.ndarray, points: np.ndarray,
    counts: np.ndarray, starts: np.ndarray, contour: np.ndarray, nominal: np.ndarray, units: np.ndarray,
    eps: np.ndarray, windows: np.ndarray, amplitudes: np.ndarray, vs: np.ndarray, grids: np.ndarray,
    query_offset: tuple[float, float], floors: np.ndarray, writers: np.ndarray, strides: np.ndarray,
    indices: np.ndarray, n_pulses: np.ndarray, centroids: np.ndarray, axes: np.ndarray, limits: np.ndarray,
    weights: np.ndarray, out_height: np.ndarray, out_phi: np.ndarray, out_beam: np.ndarray, out_center: np.ndarray,
    out_progress: np.ndarray, results: np.ndarray,
) -> tuple[int, int]:
    """The step's ``carve_commit`` call for the envs ``rows``: check each pulse's lowest node, then carve, commit each.

    Per env ``i`` (``writers`` (N, 3): the heightfield's z frame, scale and tolerance; ``strides`` (N, 4): the
    twin's strides and the patch's first node) its new heights (:func:`vertical_heights`, written over the
    window's exponents in ``exps``, consumed: the caller recomputes them at each step; or :func:`tilted_heights`,
    kept) and their lowest node (:func:`~lasersim.numpy_minmax.first_least`); then, if no pulse cuts below
    ``floors[i]`` and every window fits its heightfield (:func:`window_holds`; so the commit stores without checking
    again), env by env
    (its window's arrays in cache, one set of scratch arrays for all): :func:`contour_cost` (NaN without
    ``contour[i]``), :func:`window_volumes` and :func:`commit_and_observe` into row ``i`` of the observation.
    ``results[i]``: the contour cost, removed, removed target and over-cut volume (m^3), the lowest new node (m); then
    (columns 5 to 10) the reward's terms, the volumes in mm^3 and the contour cost in mm of
    :meth:`~lasersim.envs.ablation_task.AblationTask.info` (the over-cut's weighted by ``weights[i]``), and in
    column 16 the reward, with the task's operations.

    Returns ``(0, -1)`` when every pulse was committed, else ``(1, i)`` (env i cuts too deep) or ``(2, i)``
    (env i's heights lie outside its heightfield's range), having changed no env (only the consumed ``exps``).
    """
    # pass 1: each env's new heights and lowest node, the checks; pass 2: each env in turn, its volumes in the
    # scratch arrays, its commit
    news = [np.empty((0, 0)) for _ in range(rows.size)]  # each env's new heights (a vertical one's over its exponents)
    size = 0
    for k in range(rows.size):
        i = rows[k]
        r0, r1, c0, c1 = windows[i, 0], windows[i, 1], windows[i, 2], windows[i, 3]
        heights, v = _f8(table, shapes, i, I_HEIGHTS), vs[i]
        size = max(size, (r1 - r0) * (c1 - c0))
        if v[0] == 0.0 and v[1] == 0.0:
            news[k] = exps[starts[i, 1]:starts[i, 1] + (r1 - r0) * (c1 - c0)].reshape((r1 - r0, c1 - c0))
            vertical_heights(heights, r0, r1, c0, c1, exps, starts[i, 1], amplitudes[i], v[2], news[k])
        else:
            grid = grids[i]
            news[k] = tilted_heights(heights, r0, r1, c0, c1, _f8_1d(table, shapes, i, I_X)[c0:c1],
                                     _f8_1d(table, shapes, i, I_Y)[r0:r1], _f8(table, shapes, i, I_LIT), exps,
                                     starts[i, 1], amplitudes[i], v, grid[2], grid[3], query_offset)
        results[i, 4] = first_least(news[k])
    for k in range(rows.size):
        if results[rows[k], 4] < floors[rows[k]]:
            return 1, rows[k]
    for k in range(rows.size):  # the lowest new node, and the highest old one of the window's rows, bound them all
        i = rows[k]
        if not window_holds(news[k], results[i, 4], _f8_1d(table, shapes, i, I_ROW_TOP)[windows[i, 0]:windows[i, 1]],
                            writers[i, 0], writers[i, 1], writers[i, 2]):
            return 2, i
    scratch_healthy, scratch_cut = np.empty(size), np.empty(size)
    for k in range(rows.size):
        i = rows[k]
        r0, r1, c0, c1 = windows[i, 0], windows[i, 1], windows[i, 2], windows[i, 3]
        m, n = r1 - r0, c1 - c0
        heights, grid, new = _f8(table, shapes, i, I_HEIGHTS), grids[i], news[k]
        values, origin, inv_spacing, spacing = _field(table, shapes, i)
        cost = contour_cost(points[i, :counts[i]], exps, starts[i, 0], nominal[i], units[i], eps[i], values, origin,
                            inv_spacing, spacing)
        healthy = scratch_healthy[:m * n].reshape((m, n))
        cut, overcut = window_volumes(
            heights, r0, c0, new, _f8_1d(table, shapes, i, I_X)[c0:c1], _f8_1d(table, shapes, i, I_Y)[r0:r1],
            _f8_1d(table, shapes, i, I_FRACTIONS), _i2(table, shapes, i, I_K_POS), _i2(table, shapes, i, I_K_NEG),
            values, origin, inv_spacing, spacing, healthy, scratch_cut)
        removed, overcut = cut * grid[4], overcut * grid[4]
        results[i, 0] = cost if contour[i] else np.nan
        target = removed - overcut
        results[i, 1], results[i, 2], results[i, 3] = removed, target, overcut
        results[i, 5], results[i, 6] = target * MM3_PER_M3, -weights[i] * overcut * MM3_PER_M3
        results[i, 7], results[i, 8], results[i, 9] = removed * MM3_PER_M3, target * MM3_PER_M3, overcut * MM3_PER_M3
        results[i, 10] = results[i, 0] * MM_PER_M
        results[i, 16] = results[i, 5] + results[i, 6]
        raster, index = _f8(table, shapes, i, I_RASTER), indices[i]
        aim = min(index + 1, n_pulses[i] - 1)
        commit_and_observe(
            heights, _f8(table, shapes, i, I_OVERCUT), _f8_1d(table, shapes, i, I_ROW_TOP), r0, c0, new, healthy,
            _f4(table, shapes, i, I_BLOCK), writers[i, 0], writers[i, 1], _f4(table, shapes, i, I_TWIN),
            strides[i, 0], strides[i, 1], _f4(table, shapes, i, I_PATCH), strides[i, 2], strides[i, 3], grid[0],
            grid[1], grid[2], grid[3], raster[aim, 0], raster[aim, 1], _f8(table, shapes, i, I_OBS_OFFSETS),
            nominal[i], values, origin, inv_spacing, spacing, centroids[i], axes[i], (index + 1) / n_pulses[i],
            limits[i], i, out_height, out_phi, out_beam, out_center, out_progress)
    return 0, -1
