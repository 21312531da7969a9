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
column and square sums' trees, :func:`candidate_pair`: the percentile's pair among the errors kept at
or above its floor), and :func:`book_cut` the resection task's cut outside the metrics window
(:meth:`~lasersim.envs.resection_task.ResectionTask.fire`); :func:`score_and_book` does both in one call (the
task's step): the same floats as the calls one by one.
Each takes its arrays in one ``structref`` (:class:`GridState`, :class:`CutBook`): a compiled call's
cost was mostly the unboxing of some forty array arguments.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba.core import types
from numba.experimental import structref

from lasersim.pairwise_sum import BLOCK, UNROLL, block_sum, refresh_nodes, refresh_rows, refresh_window, tree_sum
from lasersim.resection_metrics import CRITICAL, TARGET
from lasersim.units import MM_PER_M

SELECT_BUCKETS = 256
"""Buckets of :func:`bucket_select`."""
SORTED_AT_MOST = 64
"""Values :func:`bucket_select` sorts at most: more in the buckets of the order statistics are bucketed again."""


class StateType(types.StructRef):
    """The numba type of a state held by one reference (a ``structref``): its fields' types."""

    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(kind)) for name, kind in fields)


@structref.register
class _GridStateType(StateType):
    """The numba type of a :class:`GridState`."""


@structref.register
class _CutBookType(StateType):
    """The numba type of a :class:`CutBook`."""


class GridState(structref.StructRefProxy):
    """The arrays of a :class:`~lasersim.resection_metrics.ResectionGrid` that :func:`score_and_sum` reads and
    writes, and the percentile's floor, in one reference (:func:`grid_state`): a compiled call unboxes it as one
    argument instead of some forty arrays (what dominated the call's cost). It does not copy (``copy.deepcopy``,
    pickle): a copied grid leaves it behind and builds its own."""


class CutBook(structref.StructRefProxy):
    """The resection task's cut and its sums' trees that :func:`book_cut` updates, in one reference
    (:func:`cut_book`)."""


structref.define_boxing(_GridStateType, GridState)
structref.define_boxing(_CutBookType, CutBook)
_F1, _F2 = types.float64[::1], types.float64[:, ::1]
_LAYOUT = types.Array(types.int64, 1, "C", readonly=True)
_SUM = types.Tuple((_F2, _LAYOUT, _LAYOUT, _LAYOUT, _LAYOUT, _LAYOUT, _F2, _LAYOUT, types.bool_[::1], _F1))
_WINDOW = types.UniTuple(types.int64, 4)
_GRID_STATE = _GridStateType([
    ("scored", _F1), ("pristine", _F1), ("starts", _F2), ("classes", types.int8[:, ::1]), ("depth", types.float64),
    ("reach", _F1), ("healthy_below", types.bool_[::1]), ("footprint_index", types.int64[::1]),
    ("footprint_floor", _F1), ("columns", _F2), ("errors", _F2), ("layout", types.UniTuple(_LAYOUT, 6)),
    ("column_sums", _SUM), ("square_sum", _SUM), ("rank", types.int64), ("floor", types.float64),
    ("margin", types.int64), ("candidates", types.int64[::1]), ("count", types.int64), ("member", types.bool_[::1])])
_CUT_BOOK = _CutBookType([("cut", _F2), ("cut_sum", _SUM), ("inner", _WINDOW), ("inner_cut", _F1), ("inner_sum", _SUM)])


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
    bits = columns.view(np.int64)  # a value moved if its bits did (a zero's sign too)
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
            old_target, old_critical, old_reached = bits[1, node], bits[2, node], bits[3, node]
            columns[0, node], columns[1, node], columns[2, node], columns[3, node] = cut, target, critical, reached
            changed[i] = (1 | (bits[1, node] != old_target) << 1  # the cut moves with the height
                          | (bits[2, node] != old_critical) << 2 | (bits[3, node] != old_reached) << 3)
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
    gathered, bucketed again between their own extremes while more than :data:`SORTED_AT_MOST` (the crowded low
    buckets below an outlier), and sorted: the values ``np.partition`` selects (equal; of two zeros the sign may
    differ, which the grid's absolute errors do not hold) in a few passes over them, the bucket counts without a
    branch (``np.partition`` itself when the extremes are equal or their span or scale overflows).
    """
    return select_between(values, rank, low, values.min(), values.max())


@numba.njit(cache=True)
def select_between(values: np.ndarray, rank: int, low: int, lo: float, hi: float) -> tuple[float, float, float]:
    """:func:`bucket_select` of ``values`` whose extremes the caller found: ``lo`` and ``hi`` must be exactly
    ``values.min()`` and ``values.max()`` (anything else gives wrong order statistics, without an error)."""
    span = hi - lo
    scale = (SELECT_BUCKETS - 1) / span if span > 0.0 else np.inf
    if not (math.isfinite(span) and math.isfinite(scale)):  # one value, or a range whose span or scale overflows
        ranked = np.partition(values, np.array([low, rank, rank + 1]))
        return ranked[rank], ranked[rank + 1], ranked[low]
    buckets, counts, first, start, last, end = _bucket_pass(values, rank, lo, scale)
    bottom, before = 0, 0  # the bucket holding low
    while before + counts[bottom] <= low:
        before += counts[bottom]
        bottom += 1
    floor = np.inf
    for i in range(len(values)):
        floor = min(floor, values[i]) if buckets[i] == bottom else floor
    a, b = _refine(values, buckets, first, last, end - start, rank - start)
    return a, b, floor


@numba.njit(cache=True)
def _bucket_pass(values: np.ndarray, rank: int, lo: float, scale: float
                 ) -> tuple[np.ndarray, np.ndarray, int, int, int, int]:
    """Count ``values`` into :data:`SELECT_BUCKETS` buckets from ``lo`` by ``scale``: (each value's bucket, the counts,
    the bucket holding rank, the count before it, the bucket holding rank + 1, the count up to it)."""
    counts, buckets = np.zeros(SELECT_BUCKETS, dtype=np.int64), np.empty(len(values), dtype=np.uint8)
    for i in range(len(values)):
        bucket = min(int((values[i] - lo) * scale), SELECT_BUCKETS - 1)
        buckets[i] = bucket
        counts[bucket] += 1
    first, start = 0, 0  # the bucket holding rank, and the count of values in the buckets before it
    while start + counts[first] <= rank:
        start += counts[first]
        first += 1
    last, end = first, start + counts[first]  # the bucket holding rank + 1, and the count up to it
    while end <= rank + 1:
        last += 1
        end += counts[last]
    return buckets, counts, first, start, last, end


@numba.njit(cache=True)
def _refine(values: np.ndarray, buckets: np.ndarray, first: int, last: int, size: int, rank: int
            ) -> tuple[float, float]:
    """:math:`(x_{(r)}, x_{(r+1)})` of the ``size`` values in buckets ``first`` to ``last`` (r = ``rank`` among them).

    In two buckets, they are the largest of the first and the smallest of the last; in one, its values are gathered,
    counted into buckets again between their own extremes while more than :data:`SORTED_AT_MOST` (a crowded bucket,
    e.g. below an outlier, spread again: each pass keeps one bucket, never the largest value with the smallest), then
    sorted.
    """
    while True:
        if first != last:
            a, b = -np.inf, np.inf
            for i in range(len(values)):
                value, bucket = values[i], buckets[i]
                a = max(a, value) if bucket == first else a
                b = min(b, value) if bucket == last else b
            return a, b
        gathered, n, lo, hi = np.empty(size), 0, np.inf, -np.inf
        for i in range(len(values)):
            value = values[i]
            if buckets[i] == first:
                gathered[n] = value
                n += 1
                lo, hi = min(lo, value), max(hi, value)
        if lo == hi:  # all equal
            return lo, hi
        span = hi - lo
        scale = (SELECT_BUCKETS - 1) / span
        if n <= SORTED_AT_MOST or not math.isfinite(scale):  # few values, or a span too small to scale
            gathered.sort()
            return gathered[rank], gathered[rank + 1]
        values = gathered
        buckets, _, first, start, last, end = _bucket_pass(values, rank, lo, scale)
        size, rank = end - start, rank - start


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
def grid_state(scored, pristine, starts, classes, depth, reach, healthy_below, footprint_index, footprint_floor,
               columns, errors, layout, column_sums, square_sum, rank, floor, margin) -> GridState:
    """The :class:`GridState` of these arrays (held by reference; :func:`score_window` documents the first twelve,
    :func:`score_and_sum` the rest)."""
    state = structref.new(_GRID_STATE)
    state.scored, state.pristine, state.starts, state.classes, state.depth = scored, pristine, starts, classes, depth
    state.reach, state.healthy_below, state.footprint_index = reach, healthy_below, footprint_index
    state.footprint_floor, state.columns, state.errors, state.layout = footprint_floor, columns, errors, layout
    state.column_sums, state.square_sum, state.rank, state.floor = column_sums, square_sum, rank, floor
    state.margin = margin
    n = errors.shape[1]
    state.candidates, state.count, state.member = np.arange(n), n, np.ones(n, dtype=np.bool_)  # every error
    return state


@numba.njit(cache=True)
def score_and_sum(state: GridState, current: np.ndarray, window: tuple[int, int, int, int]
                  ) -> tuple[np.ndarray, bool, float, float]:
    """:func:`score_window` of ``state``'s arrays, then the trees of the column sums (``column_sums``) and of the
    footprint's squared errors (``square_sum``; :attr:`~lasersim.pairwise_sum.PairwiseSum.arrays`) over the nodes
    scored, then :func:`candidate_pair`: :func:`order_pair` of the absolute errors at ``rank`` (< 0: none) above
    ``floor``, which then holds the next floor (``margin`` its margin).

    Returns:
        (the nodes cut below the table, True, the pair); the first two as :func:`score_window`'s when a height is not
        finite (nothing written, the pair NaN).
    """
    nodes, changed, deep, footprint, finite = score_window(
        current, window, state.scored, state.pristine, state.starts, state.classes, state.depth, state.reach,
        state.healthy_below, state.footprint_index, state.footprint_floor, state.columns, state.errors, state.layout)
    if not finite:
        return deep, False, np.nan, np.nan
    refresh_rows(state.column_sums, nodes, changed)  # a row's blocks whose values did not change keep their sums
    if len(footprint):
        refresh_nodes(state.square_sum, footprint)
    if state.rank < 0:
        return deep, True, np.nan, np.nan
    low, high = candidate_pair(state, footprint)
    return deep, True, low, high


@numba.njit(cache=True)
def candidate_pair(state: GridState, footprint: np.ndarray) -> tuple[float, float]:
    """:func:`order_pair` of the absolute errors (``state.errors[2]``) at ``rank`` above ``floor`` (which then holds
    the next floor), gathered from the state's candidates instead of every error: the same floats.

    The candidates (the first ``count`` of ``candidates``, flagged in ``member``) hold every error at or above the
    floor: the floor only rises between calls but for the fallback (which takes them all again), and an error
    changes only at the ``footprint`` indices just scored, which join them if at or above it; those found below it
    leave. The errors at or above the floor are the same set in another order, so :func:`bucket_select` selects the
    same values from them (their extremes and bucket counts are the same; of equal values the bits are, as the
    absolute errors hold no negative zero).
    """
    values, candidates, member, floor, k = state.errors[2], state.candidates, state.member, state.floor, state.rank
    count = state.count
    for index in footprint:
        if not member[index] and not values[index] < floor:
            member[index] = True
            candidates[count] = index
            count += 1
    upper = np.empty(count)
    kept, lo, hi = 0, np.inf, -np.inf
    for j in range(count):  # the errors at or above the floor and their extremes, those below leave
        index = candidates[j]
        value = values[index]
        if value < floor:
            member[index] = False
        else:
            upper[kept] = value
            candidates[kept] = index
            kept += 1
            lo, hi = min(lo, value), max(hi, value)
    state.count = kept
    below = len(values) - kept
    if below > k:  # the floor lies above the k-th order statistic: select among every error, all candidates again
        candidates[:] = np.arange(len(values))
        member[:] = True
        state.count = len(values)
        low, high, state.floor = order_pair(values, k, -np.inf, state.margin)
        return low, high
    rank = k - below
    low, high, state.floor = select_between(upper[:kept], rank, max(rank - state.margin, 0), lo, hi)
    return low, high


@numba.njit(cache=True)
def cut_book(cut: np.ndarray, cut_sum: tuple, inner: tuple[int, int, int, int], inner_cut: np.ndarray,
             inner_sum: tuple) -> CutBook:
    """The :class:`CutBook` of these arrays (held by reference; :func:`book_cut` documents them)."""
    book = structref.new(_CUT_BOOK)
    book.cut, book.cut_sum, book.inner, book.inner_cut, book.inner_sum = cut, cut_sum, inner, inner_cut, inner_sum
    return book


@numba.njit(cache=True)
def score_and_book(state: GridState, book: CutBook, pristine: np.ndarray, heights: np.ndarray,
                   window: tuple[int, int, int, int], shape: tuple[int, int]) -> tuple[np.ndarray, int, float, float]:
    """The resection task's step in one call: :func:`score_and_sum` of the grid lying at the book's window ``inner``
    of ``heights`` over its part of ``window`` (r0, r1, c0, c1 of ``heights``), then, if that part is finite,
    :func:`book_cut` of ``window``: the same floats as the two calls.

    Returns:
        (the nodes cut below the table, 0, the pair) as :func:`score_and_sum`; the status 1 for a non-finite height
        (nothing written), 2 for heights, pristine heights or the book's cut of different shapes, heights not holding
        ``inner``, an ``inner`` not of the grid's ``shape`` (rows, cols), or a window not within the heights (nothing
        read).
    """
    r0, r1, c0, c1 = window
    top, bottom, left, right = book.inner
    nrow, ncol = heights.shape
    if (pristine.shape != heights.shape or book.cut.shape != heights.shape
            or (bottom - top, right - left) != shape or not (0 <= top <= bottom <= nrow and 0 <= left <= right <= ncol)
            or not (0 <= r0 <= r1 <= nrow and 0 <= c0 <= c1 <= ncol)):
        return np.empty(0, dtype=np.int64), 2, np.nan, np.nan
    i0, i1 = _overlap(r0, r1, top, bottom)
    j0, j1 = _overlap(c0, c1, left, right)
    deep, finite, low, high = score_and_sum(state, heights[top:bottom, left:right],
                                            (i0 - top, i1 - top, j0 - left, j1 - left))
    if not finite:
        return deep, 1, low, high
    book_cut(book, pristine, heights, window)
    return deep, 0, low, high


@numba.njit(cache=True)
def _overlap(start: int, stop: int, low: int, high: int) -> tuple[int, int]:
    """The part of ``start:stop`` within ``low:high`` (``start:start`` clipped into it if none)."""
    first = min(max(start, low), high)
    return first, max(min(stop, high), first)


@numba.njit(cache=True)
def book_cut(book: CutBook, pristine: np.ndarray, heights: np.ndarray, window: tuple[int, int, int, int]) -> None:
    """Write the cut ``pristine - heights`` of the grid ``window`` (r0, r1, c0, c1) into the book's ``cut`` (the
    grid's) and, where it meets the grid window ``inner``, into ``inner_cut`` (that window's, flat row-major); update
    their sums' trees (``cut_sum``, ``inner_sum``: :attr:`~lasersim.pairwise_sum.PairwiseSum.arrays`)."""
    r0, r1, c0, c1 = window
    cut = book.cut
    ncol = cut.shape[1]
    for r in range(r0, r1):  # row by row, the rows as 1-D views (vectorised)
        out, before, after = cut[r, c0:c1], pristine[r, c0:c1], heights[r, c0:c1]
        for j in range(c1 - c0):
            out[j] = before[j] - after[j]
    refresh_window(book.cut_sum, window, ncol)
    top, bottom, left, right = book.inner
    inner_cut = book.inner_cut
    width = right - left
    i0, i1 = _overlap(r0, r1, top, bottom)
    j0, j1 = _overlap(c0, c1, left, right)
    for r in range(i0, i1):
        start = (r - top) * width + j0 - left
        inner_cut[start:start + j1 - j0] = cut[r, j0:j1]
    refresh_window(book.inner_sum, (i0 - top, i1 - top, j0 - left, j1 - left), width)


__all__ = ["SELECT_BUCKETS", "SORTED_AT_MOST", "CutBook", "GridState", "StateType", "book_cut", "bucket_select",
           "candidate_pair", "cut_book", "grid_state", "order_pair", "score_and_book", "score_and_sum", "score_window",
           "select_between", "values_from"]
