r"""The resection task's observation maps, compiled with numba (see :mod:`lasersim.envs.resection_task`).

:func:`observe` samples the cut :math:`h_0 - h` again at the lattice nodes a list of grid windows
reaches (or at every node), with :func:`~lasersim.field_kernel.bilinear` (the operations of
:meth:`~lasersim.tissue.TissueState.height_at`, the same value bit for bit), and returns the
float32 maps the numpy formulas give: the cut, the reachable target left
:math:`\max(\rho - \max(c, 0), 0)`, the depth of critical tissue under the surface (none: the
limit), each in mm clipped as ``np.clip`` clips (a NaN would pass), and the pulse fraction and
completeness :math:`1 - \sum \text{left} / \sum \rho` (numpy's pairwise sum,
:mod:`lasersim.pairwise_sum`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from lasersim.field_kernel import bilinear
from lasersim.pairwise_sum import tree_sum
from lasersim.units import MM_PER_M


@numba.njit(cache=True)
def clip(value: float, low: float, high: float) -> float:
    """``np.clip``'s value for a float into float32 bound arrays: a NaN passes, else the bound it crosses or equals
    (with scalar bounds numpy keeps a value equal to one: only a zero's sign differs)."""
    if math.isnan(value):
        return value
    value = value if value > low else low
    return value if value < high else high


@numba.njit(cache=True)
def _sample(heights, grid, map_x, map_y, top, rows, cols, cut) -> None:
    """``cut`` at the lattice nodes of ``rows`` x ``cols`` (index ranges): ``top`` minus the bilinear height there."""
    x0, y0, dx, dy = grid
    n = len(map_x)
    for i in range(rows[0], rows[1]):
        for j in range(cols[0], cols[1]):
            cut[i * n + j] = top - bilinear(heights, x0, y0, dx, dy, map_x[j], map_y[i])


@numba.njit(cache=True)
def observe(heights, grid, map_x, map_y, cells, top, windows, cut, reach, critical, target, fraction, limit,
            layout) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Sample ``cut`` again where ``windows`` reach and return the five observation arrays, float32.

    Args:
        heights: (nrow, ncol) current heights, m; ``grid`` its (x0, y0, dx, dy).
        map_x, map_y: (n,) the lattice's axes, m; ``cells`` (the lattice's grid cells along y, along x: the lower
            node of each node's bilinear stencil).
        top: The pristine height, m.
        windows: (m, 4) grid windows (r0, r1, c0, c1) changed since ``cut`` was sampled; a lattice node is sampled
            again if its stencil, with a node's margin, meets one; None: every node.
        cut: (n^2,) the cut at the lattice nodes, m, row-major (row = y), updated.
        reach, critical: (n^2,) the reachable target thickness and the depth of the first critical tissue under the
            pristine surface (NaN: none), m.
        target: Their sum of ``reach`` (> 0, else completeness 1); ``fraction`` the pulse fraction.
        limit: Bound of the maps, mm; ``layout``: :func:`~lasersim.pairwise_sum.tree_layout` of (n^2,).

    Returns:
        surface depth, target thickness, critical depth (mm, (n^2,)), budget and completeness ((1,)).
    """
    n = len(map_x)
    if windows is None:
        _sample(heights, grid, map_x, map_y, top, (0, n), (0, n), cut)
    else:
        cells_y, cells_x = cells
        for w in range(windows.shape[0]):
            rows = (np.searchsorted(cells_y, windows[w, 0] - 2), np.searchsorted(cells_y, windows[w, 1], side="right"))
            cols = (np.searchsorted(cells_x, windows[w, 2] - 2), np.searchsorted(cells_x, windows[w, 3], side="right"))
            _sample(heights, grid, map_x, map_y, top, rows, cols, cut)
    size = n * n
    surface, thickness, depth = np.empty(size, np.float32), np.empty(size, np.float32), np.empty(size, np.float32)
    left = np.empty(size)
    for k in range(size):
        removed = cut[k] if cut[k] >= 0.0 else 0.0  # np.maximum's values
        rest = reach[k] - removed
        left[k] = rest if rest >= 0.0 else 0.0
        below = np.inf if math.isnan(critical[k]) else critical[k] - cut[k]
        surface[k] = clip(cut[k] * MM_PER_M, -limit, limit)
        thickness[k] = clip(left[k] * MM_PER_M, 0.0, limit)
        depth[k] = clip(below * MM_PER_M, -limit, limit)
    starts, counts, inner_left, inner_right, roots, _ = layout
    total = tree_sum(left, starts, counts, inner_left, inner_right, roots, np.empty(len(starts) + len(inner_left)),
                     np.arange(len(starts)))
    done = 1.0 - total / target if target > 0.0 else 1.0
    budget, completeness = np.empty(1, dtype=np.float32), np.empty(1, dtype=np.float32)
    budget[0], completeness[0] = clip(fraction, 0.0, 1.0), clip(done, 0.0, 1.0)
    return surface, thickness, depth, budget, completeness


__all__ = ["clip", "observe"]
