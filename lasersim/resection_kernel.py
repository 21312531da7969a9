r"""The per-column state of a resection metrics window, compiled with numba (see :mod:`lasersim.resection_metrics`).

:func:`score_window` writes, for each column of a window whose height changed since it was last
scored, what :meth:`~lasersim.resection_metrics.ResectionGrid.metrics` sums: the cut, the removed
target and critical lengths within the column table (each class's segment overlaps summed as numpy
sums a row, :mod:`lasersim.pairwise_sum`), the removed reachable target, and the footprint's surface
errors; the same floats as the numpy formulas (tested). A column's state depends on its height
alone, so a column whose height did not change keeps the state it has. :func:`values_from` gathers the
values above a bound, among which :meth:`~lasersim.resection_metrics.ResectionGrid.metrics` selects
the 95th percentile's order statistics.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from lasersim.pairwise_sum import BLOCK, UNROLL, block_sum, tree_sum
from lasersim.resection_metrics import CRITICAL, TARGET
from lasersim.units import MM_PER_M


@numba.njit(cache=True)
def score_window(current, window, scored, pristine, starts, classes, depth, reach, healthy_below, footprint_index,
                 footprint_floor, columns, errors, layout) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    """Score the columns of ``current[r0:r1, c0:c1]`` (``window`` = (r0, r1, c0, c1)) whose height differs from
    ``scored`` (flat, row-major; NaN: never scored), which then holds it.

    Per column, as :func:`~lasersim.resection_metrics._lengths` computes them (numpy's pairwise sum over each class's
    segments, ``layout`` the :func:`~lasersim.pairwise_sum.tree_layout` of a row of segments): ``columns`` rows cut,
    removed target and critical lengths within the table, removed reachable target; per footprint column ``errors``
    rows e (mm), e^2, |e|.

    Returns:
        (the flat nodes scored, those cut below the table where ``healthy_below`` does not vouch (below it a known
        column is healthy, which no row holds), the footprint indices of the nodes scored, True); or empty arrays
        and False if a height in the window is not finite, with nothing written.
    """
    r0, r1, c0, c1 = window
    ncol = current.shape[1]
    nodes = np.empty(max(r1 - r0, 0) * max(c1 - c0, 0), dtype=np.int64)
    values = np.empty(len(nodes))
    n_nodes = 0
    for r in range(r0, r1):
        for c in range(c0, c1):
            height = current[r, c]
            if not math.isfinite(height):
                return nodes[:0], nodes[:0], nodes[:0], False
            if height != scored[r * ncol + c]:
                nodes[n_nodes], values[n_nodes] = r * ncol + c, height
                n_nodes += 1
    width = starts.shape[1]
    leaf_starts, leaf_counts, left, right, roots, _ = layout
    buffer, tree, blocks = np.empty(width), np.empty(len(leaf_starts) + len(left)), np.arange(len(leaf_starts))
    deep, footprint = np.empty(n_nodes, dtype=np.int64), np.empty(n_nodes, dtype=np.int64)
    n_deep = n_footprint = 0
    for i in range(n_nodes):
        node, height = nodes[i], values[i]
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
            columns[1, node], columns[2, node] = target, critical
        else:
            for row in (1, 2):  # the row of TARGET, CRITICAL
                for k in range(width):
                    end = starts[node, k + 1] if k + 1 < width else np.inf
                    buffer[k] = max(min(within, end) - starts[node, k], 0.0) if classes[node, k] == row else 0.0
                columns[row, node] = 0.0 + (block_sum(buffer, 0, width) if width <= BLOCK else  # numpy's 0 + sum
                                            tree_sum(buffer, leaf_starts, leaf_counts, left, right, roots, tree,
                                                     blocks))
        columns[0, node] = cut
        columns[3, node] = min(cut, reach[node])
        if cut > depth and not healthy_below[node]:
            deep[n_deep] = node
            n_deep += 1
        index = footprint_index[node]
        if index >= 0:
            error = (height - footprint_floor[index]) * MM_PER_M
            errors[0, index], errors[1, index], errors[2, index] = error, error * error, abs(error)
            footprint[n_footprint] = index
            n_footprint += 1
    return nodes[:n_nodes], deep[:n_deep], footprint[:n_footprint], True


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


__all__ = ["score_window", "values_from"]
