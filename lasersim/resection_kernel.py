r"""The per-column state of a resection metrics window, compiled with numba (see :mod:`lasersim.resection_metrics`).

:func:`score_window` writes, for each column of a window whose height changed since it was last
scored, what :meth:`~lasersim.resection_metrics.ResectionGrid.metrics` sums: the cut, the removed
target and critical lengths within the column table (each class's segment overlaps summed as numpy
sums a row, :mod:`lasersim.pairwise_sum`), the removed reachable target, and the footprint's surface
errors; the same floats as the numpy formulas (tested). A column's state depends on its height
alone, so a column whose height did not change keeps the state it has. :func:`values_from` gathers the
values above a bound, among which :func:`order_pair` selects the 95th percentile's order statistics.

After a pulse, :func:`score_and_sum` does a windowed update of
:meth:`~lasersim.resection_metrics.ResectionGrid.metrics` in one call (:func:`score_window`, the
column and square sums' trees, :func:`order_pair`), and :func:`book_cut` the resection task's cut
outside the metrics window (:meth:`~lasersim.envs.resection_task.ResectionTask.fire`): the
same floats as the calls one by one.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from lasersim.pairwise_sum import BLOCK, UNROLL, block_sum, refresh_nodes, refresh_rows, refresh_window, tree_sum
from lasersim.resection_metrics import CRITICAL, TARGET
from lasersim.units import MM_PER_M

SELECT_BUCKETS = 256
"""Buckets of :func:`bucket_select`."""


@numba.njit(cache=True)
def score_window(current, window, scored, pristine, starts, classes, depth, reach, healthy_below, footprint_index,
                 footprint_floor, columns, errors, layout) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]:
    """Score the columns of ``current[r0:r1, c0:c1]`` (``window`` = (r0, r1, c0, c1)) whose height differs from
    ``scored`` (flat, row-major; NaN: never scored), which then holds it.

    Per column, as :func:`~lasersim.resection_metrics._lengths` computes them (numpy's pairwise sum over each class's
    segments, ``layout`` the :func:`~lasersim.pairwise_sum.tree_layout` of a row of segments): ``columns`` rows cut,
    removed target and critical lengths within the table, removed reachable target; per footprint column ``errors``
    rows e (mm), e^2, |e|.

    Returns:
        (the flat nodes scored, per node the rows of ``columns`` whose value may have changed (bit r: row r; set
        for the cut, else where its bits changed, a zero's sign too), those cut below the table where ``healthy_below`` does not vouch (below it a known
        column is healthy, which no row holds), the footprint indices of the nodes scored, True); or empty arrays
        and False if a height in the window is not finite, with nothing written.
    """
    r0, r1, c0, c1 = window
    ncol = current.shape[1]
    size = max(r1 - r0, 0) * max(c1 - c0, 0)
    nodes = np.empty(size, dtype=np.int64)
    for r in range(r0, r1):  # every height checked before anything is written
        for c in range(c0, c1):
            if not math.isfinite(current[r, c]):
                return nodes[:0], np.empty(0, dtype=np.uint8), nodes[:0], nodes[:0], False
    width = starts.shape[1]
    leaf_starts, _, left, _, _, _ = layout
    buffer, tree, blocks = np.empty(width), np.empty(len(leaf_starts) + len(left)), np.arange(len(leaf_starts))
    deep, footprint = np.empty(size, dtype=np.int64), np.empty(size, dtype=np.int64)
    changed = np.empty(size, dtype=np.uint8)
    n_nodes = n_deep = n_footprint = 0
    for r in range(r0, r1):
        for c in range(c0, c1):
            node, height = r * ncol + c, current[r, c]
            if height == scored[node]:  # unchanged: its state is the one it has
                continue
            i = n_nodes
            nodes[i] = node
            n_nodes += 1
            scored[node] = height
            cut = max(pristine[node] - height, 0.0)
            within = min(cut, depth)
            if width < UNROLL:  # numpy sums fewer than 8 values in turn from 0: both classes in one pass
                target = critical = 0.0
                for k in range(width):
                    end = starts[node, k + 1] if k + 1 < width else np.inf
                    overlap = max(min(within, end) - starts[node, k], 0.0)
                    target += overlap if classes[node, k] == TARGET else 0.0
                    critical += overlap if classes[node, k] == CRITICAL else 0.0
            else:
                target = _class_length(starts, classes, node, within, TARGET, buffer, layout, tree, blocks)
                critical = _class_length(starts, classes, node, within, CRITICAL, buffer, layout, tree, blocks)
            reached = min(cut, reach[node])
            changed[i] = (1 | _moved(columns[1, node], target) << 1  # the cut moves with the height
                          | _moved(columns[2, node], critical) << 2 | _moved(columns[3, node], reached) << 3)
            columns[0, node], columns[1, node], columns[2, node], columns[3, node] = cut, target, critical, reached
            if cut > depth and not healthy_below[node]:
                deep[n_deep] = node
                n_deep += 1
            index = footprint_index[node]
            if index >= 0:
                error = (height - footprint_floor[index]) * MM_PER_M
                errors[0, index], errors[1, index], errors[2, index] = error, error * error, abs(error)
                footprint[n_footprint] = index
                n_footprint += 1
    return nodes[:n_nodes], changed[:n_nodes], deep[:n_deep], footprint[:n_footprint], True


@numba.njit(cache=True)
def _class_length(starts, classes, node, within, which, buffer, layout, tree, blocks) -> float:
    """The length of class ``which`` in the top ``within`` of column ``node``, as numpy sums its segments' overlaps
    (0 + their pairwise sum)."""
    width = starts.shape[1]
    for k in range(width):
        end = starts[node, k + 1] if k + 1 < width else np.inf
        buffer[k] = max(min(within, end) - starts[node, k], 0.0) if classes[node, k] == which else 0.0
    if width <= BLOCK:
        return 0.0 + block_sum(buffer, 0, width)
    leaf_starts, leaf_counts, left, right, roots, _ = layout
    return 0.0 + tree_sum(buffer, leaf_starts, leaf_counts, left, right, roots, tree, blocks)


@numba.njit(cache=True)
def _moved(old: float, new: float) -> int:
    """1 if ``new`` differs from ``old`` in its bits (a zero's sign too; neither is NaN), else 0."""
    return 1 if old != new or math.copysign(1.0, old) != math.copysign(1.0, new) else 0


@numba.njit(cache=True)
def values_from(values: np.ndarray, low: float) -> tuple[int, np.ndarray]:
    """The count of ``values`` below ``low`` and those at or above it, in order (a copy)."""
    upper = np.empty(len(values))
    below = n = 0
    for value in values:
        if value < low:
            below += 1
        else:
            upper[n] = value
            n += 1
    return below, upper[:n]


@numba.njit(cache=True)
def bucket_select(values: np.ndarray, rank: int, low: int) -> tuple[float, float, float]:
    r""":math:`(x_{(r)}, x_{(r+1)})` of finite ``values`` (r = ``rank``, r + 1 < their count) and the smallest value
    of the bucket holding :math:`x_{(l)}` (l = ``low`` <= r: at most l values lie below it).

    The values are counted into :data:`SELECT_BUCKETS` equal-width buckets between their extremes,
    :math:`b(x) = \lfloor (x - x_{\min})\,s \rfloor` (IEEE subtraction and product are monotone, so
    :math:`b(x) < b(y)` implies :math:`x < y`); only the one or two buckets holding ranks r and r + 1 are
    gathered and sorted: the values ``np.partition`` selects (equal; of two zeros the sign may differ, which the
    grid's absolute errors do not hold) in a few passes over them, the bucket counts without a branch
    (``np.partition`` itself when the extremes are equal or their span or scale overflows).
    """
    lo, hi = values.min(), values.max()
    span = hi - lo
    scale = (SELECT_BUCKETS - 1) / span if span > 0.0 else np.inf
    if not (math.isfinite(span) and math.isfinite(scale)):  # one value, or a range whose span or scale overflows
        ranked = np.partition(values, np.array([low, rank, rank + 1]))
        return ranked[rank], ranked[rank + 1], ranked[low]
    counts = np.zeros(SELECT_BUCKETS, dtype=np.int64)
    for value in values:
        counts[min(int((value - lo) * scale), SELECT_BUCKETS - 1)] += 1
    first, start = 0, 0  # the bucket holding rank, and the count of values in the buckets before it
    while start + counts[first] <= rank:
        start += counts[first]
        first += 1
    last, end = first, start + counts[first]  # the bucket holding rank + 1, and the count up to it
    while end <= rank + 1:
        last += 1
        end += counts[last]
    bottom, before = 0, 0  # the bucket holding low
    while before + counts[bottom] <= low:
        before += counts[bottom]
        bottom += 1
    gathered, n, floor = np.empty(end - start), 0, np.inf
    for value in values:
        bucket = min(int((value - lo) * scale), SELECT_BUCKETS - 1)
        if first <= bucket <= last:
            gathered[n] = value
            n += 1
        floor = min(floor, value) if bucket == bottom else floor
    gathered.sort()
    return gathered[rank - start], gathered[rank + 1 - start], floor


@numba.njit(cache=True)
def order_pair(values: np.ndarray, k: int, floor: float, margin: int) -> tuple[float, float, float]:
    """:math:`(x_{(k)}, x_{(k+1)})` of ``values``, selected among those at or above ``floor`` (among all if more than
    k lie below it: the floor then lies above :math:`x_{(k)}`) by :func:`bucket_select`, and the next floor: the
    smallest value of the bucket holding the value ``margin`` ranks below :math:`x_{(k)}` among those selected (at
    least that many ranks below it, at most k values below it)."""
    below, upper = values_from(values, floor)
    if below > k:
        below, upper = values_from(values, -np.inf)
    rank = k - below
    return bucket_select(upper, rank, max(rank - margin, 0))


@numba.njit(cache=True)
def score_and_sum(current, window, scored, pristine, starts, classes, depth, reach, healthy_below, footprint_index,
                  footprint_floor, columns, errors, layout, column_sums, square_sum, rank, floor,
                  margin) -> tuple[np.ndarray, bool, float, float, float]:
    """:func:`score_window`, then the trees of the column sums (``column_sums``) and of the footprint's squared errors
    (``square_sum``; :attr:`~lasersim.pairwise_sum.PairwiseSum.arrays`) over the nodes scored, then
    :func:`order_pair` of the absolute errors at ``rank`` (< 0: none) above ``floor``.

    Returns:
        (the nodes cut below the table, True, the next floor, the pair); the first two as :func:`score_window`'s
        when a height is not finite (nothing written, the floor as given, the pair NaN).
    """
    nodes, changed, deep, footprint, finite = score_window(current, window, scored, pristine, starts, classes, depth,
                                                           reach, healthy_below, footprint_index, footprint_floor,
                                                           columns, errors, layout)
    if not finite:
        return deep, False, floor, np.nan, np.nan
    refresh_rows(column_sums, nodes, changed)  # a row's blocks whose values did not change keep their sums
    if len(footprint):
        refresh_nodes(square_sum, footprint)
    if rank < 0:
        return deep, True, floor, np.nan, np.nan
    low, high, floor = order_pair(errors[2], rank, floor, margin)
    return deep, True, floor, low, high


@numba.njit(cache=True)
def book_cut(pristine: np.ndarray, heights: np.ndarray, window: tuple[int, int, int, int], cut: np.ndarray,
             cut_sum: tuple, inner: tuple[int, int, int, int], inner_cut: np.ndarray, inner_sum: tuple) -> None:
    """Write the cut ``pristine - heights`` of the grid ``window`` (r0, r1, c0, c1) into ``cut`` (the grid's) and,
    where it meets the grid window ``inner``, into ``inner_cut`` (that window's, flat row-major); update their sums'
    trees (``cut_sum``, ``inner_sum``: :attr:`~lasersim.pairwise_sum.PairwiseSum.arrays`)."""
    r0, r1, c0, c1 = window
    ncol = cut.shape[1]
    for r in range(r0, r1):
        for c in range(c0, c1):
            cut[r, c] = pristine[r, c] - heights[r, c]
    refresh_window(cut_sum, window, ncol)
    top, bottom, left, right = inner
    width = right - left
    i0, i1 = min(max(r0, top), bottom), max(min(r1, bottom), min(max(r0, top), bottom))
    j0, j1 = min(max(c0, left), right), max(min(c1, right), min(max(c0, left), right))
    for r in range(i0, i1):
        for c in range(j0, j1):
            inner_cut[(r - top) * width + c - left] = cut[r, c]
    refresh_window(inner_sum, (i0 - top, i1 - top, j0 - left, j1 - left), width)


__all__ = ["SELECT_BUCKETS", "book_cut", "bucket_select", "order_pair", "score_and_sum", "score_window", "values_from"]
