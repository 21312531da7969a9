r"""The resection task's observation maps, compiled with numba (see :mod:`lasersim.envs.resection_task`).

:func:`observe` samples the cut :math:`h_0 - h` again at the lattice nodes a list of grid windows
reaches (or at every node), with :func:`~lasersim.field_kernel.bilinear` (the operations of
:meth:`~lasersim.tissue.TissueState.height_at`, the same value bit for bit), and returns the
float32 maps the numpy formulas give: the cut, the reachable target left
:math:`\max(\rho - \max(c, 0), 0)`, the depth of critical tissue under the surface (none: the
limit), each in mm clipped as ``np.clip`` clips (a NaN would pass), and the pulse fraction and
completeness :math:`1 - \sum \text{left} / \sum \rho` (numpy's pairwise sum,
:mod:`lasersim.pairwise_sum`). A node's maps follow from its cut alone: the :class:`MapState` keeps them between
calls and only the nodes sampled again are mapped again.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba.core import types
from numba.experimental import structref

from lasersim.field_kernel import bilinear
from lasersim.pairwise_sum import tree_sum
from lasersim.resection_kernel import StateType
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


class MapState(structref.StructRefProxy):
    """What :func:`observe` reads and keeps between calls, in one reference (:func:`map_state`): the lattice, the
    scan's maps, the cut and the maps of the last call (a node's maps follow from its cut alone). It does not copy
    (``copy.deepcopy``, pickle)."""


@structref.register
class _MapStateType(StateType):
    """The numba type of a :class:`MapState`."""


structref.define_boxing(_MapStateType, MapState)
_F1, _F4 = types.float64[::1], types.float32[::1]
_LAYOUT = types.Array(types.int64, 1, "C", readonly=True)
_MAP_STATE = _MapStateType([
    ("grid", types.UniTuple(types.float64, 4)), ("map_x", _F1), ("map_y", _F1),
    ("cells", types.UniTuple(types.intp[::1], 2)), ("top", types.float64), ("cut", _F1), ("reach", _F1),
    ("critical", _F1), ("target", types.float64), ("limit", types.float64), ("layout", types.UniTuple(_LAYOUT, 6)),
    ("surface", _F4), ("thickness", _F4), ("depth", _F4), ("left", _F1), ("tree", _F1), ("blocks", types.int64[::1])])


@numba.njit(cache=True)
def map_state(grid, map_x, map_y, cells, top, cut, reach, critical, target, limit, layout) -> MapState:
    """The :class:`MapState` of these (held by reference; ``cut`` is updated by each :func:`observe`).

    Args:
        grid: The heightfield's (x0, y0, dx, dy), m.
        map_x, map_y: (n,) the lattice's axes, m; ``cells`` (the lattice's grid cells along y, along x: the lower
            node of each node's bilinear stencil).
        top: The pristine height, m.
        cut: (n^2,) the cut at the lattice nodes, m, row-major (row = y), sampled by :func:`observe`.
        reach, critical: (n^2,) the reachable target thickness and the depth of the first critical tissue under the
            pristine surface (NaN: none), m.
        target: The sum of ``reach`` (> 0, else completeness 1).
        limit: Bound of the maps, mm; ``layout``: :func:`~lasersim.pairwise_sum.tree_layout` of (n^2,).
    """
    state = structref.new(_MAP_STATE)
    state.grid, state.map_x, state.map_y, state.cells, state.top = grid, map_x, map_y, cells, top
    state.cut, state.reach, state.critical, state.target, state.limit = cut, reach, critical, target, limit
    size = len(map_x) ** 2
    state.surface, state.thickness, state.depth = (np.empty(size, np.float32), np.empty(size, np.float32),
                                                   np.empty(size, np.float32))
    state.layout, state.left, state.tree = layout, np.empty(size), np.empty(len(layout[0]) + len(layout[2]))
    state.blocks = np.arange(len(layout[0]))
    return state


@numba.njit(cache=True)
def _maps(state: MapState, rows: tuple[int, int], cols: tuple[int, int]) -> None:
    """The maps at the lattice nodes of ``rows`` x ``cols`` (index ranges) from their cut."""
    n, limit = len(state.map_x), state.limit
    cut, reach, critical, left = state.cut, state.reach, state.critical, state.left
    for i in range(rows[0], rows[1]):
        for k in range(i * n + cols[0], i * n + cols[1]):
            removed = cut[k] if cut[k] >= 0.0 else 0.0  # np.maximum's values
            rest = reach[k] - removed
            left[k] = rest if rest >= 0.0 else 0.0
            below = np.inf if math.isnan(critical[k]) else critical[k] - cut[k]
            state.surface[k] = clip(cut[k] * MM_PER_M, -limit, limit)
            state.thickness[k] = clip(left[k] * MM_PER_M, 0.0, limit)
            state.depth[k] = clip(below * MM_PER_M, -limit, limit)


@numba.njit(cache=True)
def observe(state: MapState, heights: np.ndarray, windows, fraction: float
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Sample the state's ``cut`` and its maps again where ``windows`` reach and return the five observation
    arrays, float32 (fresh).

    Args:
        state: The :func:`map_state`.
        heights: (nrow, ncol) current heights, m.
        windows: (m, 4) grid windows (r0, r1, c0, c1) changed since the last call; a lattice node is sampled again if
            its stencil, with a node's margin, meets one; None: every node (so the first call).
        fraction: The pulse fraction.

    Returns:
        surface depth, target thickness, critical depth (mm, (n^2,)), budget and completeness ((1,)).
    """
    n, top = len(state.map_x), state.top
    if windows is None:
        _sample(heights, state.grid, state.map_x, state.map_y, top, (0, n), (0, n), state.cut)
        _maps(state, (0, n), (0, n))
    else:
        cells_y, cells_x = state.cells
        for w in range(windows.shape[0]):
            rows = (np.searchsorted(cells_y, windows[w, 0] - 2), np.searchsorted(cells_y, windows[w, 1], side="right"))
            cols = (np.searchsorted(cells_x, windows[w, 2] - 2), np.searchsorted(cells_x, windows[w, 3], side="right"))
            _sample(heights, state.grid, state.map_x, state.map_y, top, rows, cols, state.cut)
            _maps(state, rows, cols)
    starts, counts, inner_left, inner_right, roots, _ = state.layout
    total = tree_sum(state.left, starts, counts, inner_left, inner_right, roots, state.tree, state.blocks)
    target = state.target
    done = 1.0 - total / target if target > 0.0 else 1.0
    budget, completeness = np.empty(1, dtype=np.float32), np.empty(1, dtype=np.float32)
    budget[0], completeness[0] = clip(fraction, 0.0, 1.0), clip(done, 0.0, 1.0)
    return state.surface.copy(), state.thickness.copy(), state.depth.copy(), budget, completeness


__all__ = ["MapState", "clip", "map_state", "observe"]
