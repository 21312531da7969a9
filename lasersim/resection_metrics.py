r"""Metrics of a resection: how much of a lesion a carved heightfield removed, and what else it cut.

The tissue is a heightfield on a regular grid (x, y axes, heights (len(y), len(x)), metres, as
:class:`~lasersim.tissue.TissueState` keeps it); each column (i, j) stands for a cell of area
:math:`\Delta x \Delta y`. Every column is split once, from its pristine height down a
``depth`` (default :data:`DEFAULT_DEPTH`), into segments of three classes: *critical*
(:meth:`~lasersim.lesion.Lesion.critical_distance` > 0), else *target* (:math:`\phi > 0`),
else *healthy*. The split samples both fields every :data:`COARSE_FACTOR` ``step`` along the
column, resamples every ``step`` the coarse cells where a field changes sign or could (see
:func:`_column_events`: for distance fields no thin segment is missed), and puts each class
change at the zero of the linear interpolant, refined by :data:`REFINE_STEPS` steps of regula
falsi on the fields themselves (exact for planes). A carved surface removes the interval
[current, pristine] of each column, whose lengths per class are then a sum over segments
(cuts below the table are split the same way on the fly). Volumes, mm^3:

- ``target_mm3``: the *reachable* target, per column the target from the pristine surface
  down to the first healthy or critical tissue (its length is the column's reach :math:`\rho`);
- ``unreachable_target_mm3``: target deeper than that (a heightfield cannot remove it without
  cutting healthy tissue first);
- ``removed_mm3`` = ``removed_target_mm3`` + ``overcut_mm3`` + ``critical_mm3``: all removed
  tissue, split by class (``removed_target_mm3`` counts unreachable target a cut went through
  too; over-cut is the remainder, so the sum holds to rounding);
- ``completeness``: removed reachable target / ``target_mm3`` (removed reachable target per
  column is :math:`\min(\text{cut}, \rho)`), ``residual_target_mm3`` = ``target_mm3`` - that;
- ``overcut_fraction`` = ``overcut_mm3`` / ``target_mm3``; ``iou`` = removed reachable target /
  (``removed_mm3`` + ``target_mm3`` - removed reachable target), the removed region against the
  reachable target region.

Surface deviation over the *footprint*, the columns whose reach exceeds ``footprint_depth``
(default :data:`~lasersim.lesion_generators.FOOTPRINT_DEPTH`): :math:`e = h - (h_0 - \rho)`, the
final surface's height above the boundary (> 0: residual target left, < 0: cut below the
boundary); ``surface_rmse_mm`` = :math:`\sqrt{\overline{e^2}}` and ``surface_p95_mm`` the 95th
percentile of :math:`|e|`, over the footprint's columns (0 on an empty footprint).

After a pulse only its window changed: :meth:`ResectionGrid.metrics` given that window scores
only its columns (:mod:`lasersim.resection_kernel`, numba, imported with the first grid),
re-adds of each column sum only the blocks where its values changed (:class:`~lasersim.pairwise_sum.PairwiseSum`,
numpy's own pairwise tree) and takes the 95th percentile from two order statistics (:func:`linear_percentile`),
selected (:func:`~lasersim.resection_kernel.bucket_select`) among the errors above a floor kept about
:data:`PERCENTILE_MARGIN` ranks below the last call's: the same floats as scoring the whole surface with numpy
(tested over random pulses).
"""

from __future__ import annotations

import math

import numpy as np

from lasersim.errors import NonFiniteError, ParameterError, ShapeError
from lasersim.grid_window import unit_window
from lasersim.lazy_import import lazy_module
from lasersim.lesion import Lesion
from lasersim.lesion_generators import FOOTPRINT_DEPTH
from lasersim.units import M_PER_MM, MM3_PER_M3, MM_PER_M
from lasersim.validation import as_array, as_vector3

HEALTHY, TARGET, CRITICAL = 0, 1, 2
"""Classes of a column segment."""
DEFAULT_DEPTH = 6.0 * M_PER_MM
"""Depth of the column table under the pristine surface, metres (the deepest lesion plus a tube below it)."""
DEFAULT_STEP = 0.05 * M_PER_MM
"""Sampling step along a column, metres."""
COARSE_FACTOR = 8
"""Fine steps per coarse cell of the column sampling."""
REFINE_STEPS = 4
"""Regula falsi steps on each class change."""
METRIC_KEYS = (
    "target_mm3", "unreachable_target_mm3", "removed_mm3", "removed_target_mm3", "completeness",
    "residual_target_mm3", "overcut_mm3", "overcut_fraction", "critical_mm3", "surface_rmse_mm",
    "surface_p95_mm", "iou",
)
"""Keys of :meth:`ResectionGrid.metrics`, in order."""
P95 = 95.0
"""Percentile of ``surface_p95_mm``."""
PERCENTILE_MARGIN = 512
"""Ranks below the 95th percentile above which a windowed update selects it (the values below are only counted)."""
_CHUNK_POINTS = 1 << 19
_WHOLE = np.ones(1)
"""The one fraction of :meth:`_Fields.at_depth`'s columns: their whole length."""


def _axis(values, name: str) -> np.ndarray:
    axis = as_array(values, name, (None,))
    if len(axis) < 2 or not (np.diff(axis) > 0.0).all():
        raise ParameterError(f"{name} must hold at least 2 increasing values")
    return axis


class _Fields:
    """phi and the critical field at world points, the lesion's tissue frame at ``offset``."""

    def __init__(self, lesion: Lesion, offset: np.ndarray) -> None:
        self.lesion, self.offset = lesion, offset
        self.has_critical = lesion.critical_distance(np.zeros((1, 3))) is not None
        grids = lesion.sampled_fields()
        if grids is None or (grids[1] is not None) != self.has_critical:  # grids that are not its fields: points
            self.grids = None
        else:  # the grids' arrays for the compiled columns (lasersim.column_kernel), numba imported here
            arrays = lazy_module("lasersim.field_kernel").field_arrays
            self.grids = tuple(None if grid is None else arrays(grid) for grid in grids)

    def columns(self, xy, top, length, count: int) -> tuple[np.ndarray, np.ndarray]:
        """Return phi and the critical field (N, ``count``) at ``count`` points evenly from each column's top down
        ``length``: the values ``self(points)`` gives at them (a sampled lesion's in one compiled call per field)."""
        fractions = np.linspace(0.0, 1.0, count)
        if self.grids is None:
            z = top[:, None] - length[:, None] * fractions
            points = np.column_stack((np.repeat(xy, count, axis=0), z.ravel()))
            return tuple(v.reshape(z.shape) for v in self(points))
        phi = self._sampled(0, xy, top, length, fractions)
        if self.grids[1] is None:
            return phi, np.full(phi.shape, -np.inf)
        return phi, self._sampled(1, xy, top, length, fractions)

    def at_depth(self, xy, top, depth, which: int) -> np.ndarray:
        """Field ``which`` (0: phi, 1: the critical field, of a lesion that has one) at (x, y, top - depth) of each
        column ``xy`` (N, 2), ``top`` and ``depth`` (N,), finite float64: the values ``self(points)[which]`` gives
        there (a sampled lesion's in one compiled call: :func:`~lasersim.column_kernel.field_columns`' points at the
        fraction 1 of ``depth``, the same floats)."""
        if self.grids is None:
            return self(np.column_stack((xy, top - depth)))[which]
        return self._sampled(which, xy, top, depth, _WHOLE)[:, 0]

    def _sampled(self, which: int, xy, top, length, fractions: np.ndarray) -> np.ndarray:
        """:func:`~lasersim.column_kernel.field_columns` of grid ``which`` (numba imported on first use)."""
        sample = lazy_module("lasersim.column_kernel").field_columns
        xy, top, length = (np.ascontiguousarray(a, dtype=np.float64) for a in (xy, top, length))
        return sample(xy, top, length, fractions, self.offset, *self.grids[which])

    def __call__(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if len(points) == 0:
            return np.empty(0), np.empty(0)
        local = points - self.offset
        phi = np.asarray(self.lesion.signed_distance(local), dtype=np.float64)
        critical = self.lesion.critical_distance(local) if self.has_critical else None
        return phi, (np.full(len(local), -np.inf) if critical is None else np.asarray(critical, dtype=np.float64))


def _crossings(fields: _Fields, xy, top, length, values, which: int):
    """Return (column, depth below top) of the class changes of field ``which`` along sampled columns."""
    fraction = np.linspace(0.0, 1.0, values.shape[1])
    positive = values > 0.0
    column, cell = np.nonzero(positive[:, :-1] != positive[:, 1:])
    s_lo, s_hi = fraction[cell] * length[column], fraction[cell + 1] * length[column]
    v_lo, v_hi = values[column, cell], values[column, cell + 1]
    crossing_xy, crossing_top = xy[column], top[column]
    for _ in range(REFINE_STEPS):
        s = s_lo + (s_hi - s_lo) * v_lo / (v_lo - v_hi)
        v = fields.at_depth(crossing_xy, crossing_top, s, which)
        same = (v > 0.0) == (v_lo > 0.0)
        s_lo, v_lo = np.where(same, s, s_lo), np.where(same, v, v_lo)
        s_hi, v_hi = np.where(same, s_hi, s), np.where(same, v_hi, v)
    return column, s_lo + (s_hi - s_lo) * v_lo / (v_lo - v_hi)


def _column_events(fields: _Fields, xy, top, length, step: float):
    """Return (column, depth below top, field) of every class change along the columns.

    Coarse samples every :data:`COARSE_FACTOR` steps first; a coarse cell is resampled every
    ``step`` only where a field changes sign in it or could (|a| + |b| < 1.5 x its length: two
    zeros of a distance field need |a| + |b| <= the length between them), then each sign change
    is refined (:func:`_crossings`).
    """
    cells = max(1, int(np.ceil(length.max(initial=0.0) / (COARSE_FACTOR * step))))
    coarse = fields.columns(xy, top, length, cells + 1)
    cell_length = length / cells
    fields_used = (0, 1) if fields.has_critical else (0,)
    suspect = np.zeros((len(xy), cells), dtype=bool)
    for which in fields_used:
        a, b = coarse[which][:, :-1], coarse[which][:, 1:]
        suspect |= ((a > 0.0) != (b > 0.0)) | (np.abs(a) + np.abs(b) < 1.5 * cell_length[:, None])
    column, cell = np.nonzero(suspect)
    sub_top = top[column] - cell * cell_length[column]
    fine = fields.columns(xy[column], sub_top, cell_length[column], COARSE_FACTOR + 1)
    events = []
    for which in fields_used:
        sub, depth = _crossings(fields, xy[column], sub_top, cell_length[column], fine[which], which)
        events.append((column[sub], depth + cell[sub] * cell_length[column[sub]], np.full(len(sub), which)))
    first = np.column_stack((coarse[0][:, 0] > 0.0, coarse[1][:, 0] > 0.0))
    return first, [np.concatenate(parts) for parts in zip(*events)]


def _segments(fields: _Fields, xy, top, bottom, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Split columns [bottom, top] into class segments: starts (N, M) below top (inf: none) and classes (N, M)."""
    first = np.empty((len(xy), 2), dtype=bool)
    parts = []
    per_chunk = max(1, _CHUNK_POINTS // max(1, int(np.ceil((top - bottom).max(initial=0.0) / step))))
    for begin in range(0, len(xy), per_chunk):
        rows = slice(begin, begin + per_chunk)
        length = top[rows] - bottom[rows]
        first[rows], (column, depth, which) = _column_events(fields, xy[rows], top[rows], length, step)
        parts.append((column + begin, depth, which))
    column, depth, which = (np.concatenate(part) for part in zip(*parts))
    order = np.lexsort((depth, column))
    column, depth, which = column[order], depth[order], which[order]
    rank = np.arange(len(column)) - np.searchsorted(column, column)
    width = 1 + (int(rank.max()) + 1 if len(rank) else 0)
    starts = np.full((len(xy), width), np.inf)
    starts[:, 0] = 0.0
    states = np.repeat(first[:, None, :], width, axis=1)
    for k in (0, 1):  # each event toggles one field's sign: the state after it is the parity of the toggles so far
        toggles = np.zeros((len(xy), width), dtype=np.int64)
        toggles[column[which == k], rank[which == k] + 1] = 1
        states[:, :, k] ^= (np.cumsum(toggles, axis=1) % 2).astype(bool)
    starts[column, rank + 1] = depth
    classes = np.where(states[:, :, 1], CRITICAL, np.where(states[:, :, 0], TARGET, HEALTHY)).astype(np.int8)
    return starts, classes


def _lengths(starts: np.ndarray, classes: np.ndarray, cut: np.ndarray) -> np.ndarray:
    """Return the length of each class (N, 3) in the top ``cut`` (N,) of each column, metres."""
    ends = np.concatenate((starts[:, 1:], np.full((len(starts), 1), np.inf)), axis=1)
    overlap = np.maximum(np.minimum(cut[:, None], ends) - starts, 0.0)
    return np.column_stack([np.where(classes == c, overlap, 0.0).sum(axis=1) for c in (HEALTHY, TARGET, CRITICAL)])


def _percentile_index(n: int, q: float) -> tuple[float, int]:
    """numpy's virtual index of the ``q`` th percentile of ``n`` values and its floor (-1: at the largest value)."""
    virtual = (n - 1) * (q / 100)  # numpy's true_divide and floor, on Python floats
    return virtual, -1 if virtual >= n - 1 else math.floor(virtual)


def linear_percentile(values: np.ndarray, q: float, select=None) -> float:
    r"""``np.percentile(values, q)`` (method "linear") bit for bit, from the two order statistics it interpolates.

    numpy's arithmetic: virtual index :math:`v = (n - 1)\,q/100`, :math:`i = \lfloor v \rfloor`,
    :math:`\gamma = v - i`, between :math:`a = x_{(i)}` and :math:`b = x_{(i+1)}` the value
    :math:`a + (b - a)\gamma`, or :math:`b - (b - a)(1 - \gamma)` for :math:`\gamma \ge 0.5`; the largest
    value when :math:`v \ge n - 1`. ``values`` (1-D, finite, non-empty) is not changed; ``select(values, i)``,
    if given, returns :math:`(x_{(i)}, x_{(i+1)})` (else ``np.partition`` finds them).
    """
    n = len(values)
    virtual, below = _percentile_index(n, q)
    if below < 0:
        return float(values.max())
    pair = np.partition(values, (below, below + 1))[below:below + 2] if select is None else select(values, below)
    a, b = (float(v) for v in pair)
    gamma = virtual - below
    return b - (b - a) * (1 - gamma) if gamma >= 0.5 else a + (b - a) * gamma


class ResectionGrid:
    """The column table of a lesion on a heightfield grid; :meth:`metrics` scores a carved surface.

    Args:
        x: (nx,) increasing x of the grid's columns, metres.
        y: (ny,) increasing y.
        pristine: (ny, nx) pristine heights, metres.
        lesion: the lesion, in its tissue frame.
        offset: (3,) where the tissue frame's origin sits in the grid's frame, metres.
        depth: depth of the table under the pristine surface, metres, > 0.
        step: sampling step along the columns, metres, > 0.
        footprint_depth: reach above which a column is in the footprint, metres, >= 0.
        healthy_below: None, or (ny, nx) bool: the columns where the caller knows both fields to be
            <= 0 everywhere below the table (as :meth:`~lasersim.envs.resection_target.SampledLesion.healthy_below`
            tells for sampled fields): a cut below the table there is healthy tissue, booked without
            sampling (the lengths a split gives: no class change, so the whole length is healthy).

    Raises:
        ParameterError, ShapeError: bad axes, heights or options.
    """

    def __init__(self, x, y, pristine, lesion: Lesion, offset=(0.0, 0.0, 0.0), *, depth: float = DEFAULT_DEPTH,
                 step: float = DEFAULT_STEP, footprint_depth: float = FOOTPRINT_DEPTH, healthy_below=None) -> None:
        self.x, self.y = _axis(x, "x"), _axis(y, "y")
        self.pristine = as_array(pristine, "pristine", (len(self.y), len(self.x))).copy()
        if not (depth > 0.0 and step > 0.0 and footprint_depth >= 0.0):
            raise ParameterError(
                f"need depth > 0, step > 0, footprint_depth >= 0; got {depth}, {step}, {footprint_depth}")
        self.depth, self.step, self.footprint_depth = float(depth), float(step), float(footprint_depth)
        self.cell_area = float(np.mean(np.diff(self.x)) * np.mean(np.diff(self.y)))
        self._fields = _Fields(lesion, as_vector3(offset, "offset"))
        known = np.zeros(self.pristine.shape, dtype=bool) if healthy_below is None else np.asarray(healthy_below)
        if known.dtype != bool or known.shape != self.pristine.shape:
            raise ShapeError(f"healthy_below must be a bool array of shape {self.pristine.shape}, got "
                             f"{known.dtype} {known.shape}")
        self._healthy_below = known.ravel().copy()
        gx, gy = np.meshgrid(self.x, self.y)
        self._xy = np.column_stack((gx.ravel(), gy.ravel()))
        top = self.pristine.ravel()
        self._starts, self._classes = _segments(self._fields, self._xy, top, top - self.depth, self.step)
        table = _lengths(self._starts, self._classes, np.full(len(top), self.depth))
        first_end = np.minimum(self._starts[:, 1] if self._starts.shape[1] > 1 else np.inf, self.depth)
        self.reach = np.where(self._classes[:, 0] == TARGET, first_end, 0.0).reshape(self.pristine.shape)
        """Reachable target thickness per column, metres, (ny, nx)."""
        self.footprint = self.reach > self.footprint_depth
        """Columns of the footprint, (ny, nx) bool."""
        self._footprint_nodes = np.flatnonzero(self.footprint)
        self._footprint_floor = (self.pristine - self.reach).ravel()[self._footprint_nodes]
        self._footprint_index = np.full(top.size, -1)
        self._footprint_index[self._footprint_nodes] = np.arange(len(self._footprint_nodes))
        self.target_mm3 = float(self.reach.sum()) * self.cell_area * MM3_PER_M3
        self.unreachable_target_mm3 = float(table[:, TARGET].sum()) * self.cell_area * MM3_PER_M3 - self.target_mm3
        # the state of the last call: per column its cut, removed target and critical lengths and removed
        # reachable target; per footprint column its error (mm), squared and absolute; and their sums
        self._columns = np.zeros((4, top.size))
        self._errors = np.zeros((3, len(self._footprint_nodes)))
        self._reach = self.reach.ravel()
        self._top = self.pristine.ravel()
        self._heights = np.full(top.size, np.nan)  # the heights last scored (NaN: never)
        pairwise_sum = lazy_module("lasersim.pairwise_sum")
        self._column_sums = pairwise_sum.PairwiseSum(self._columns)
        self._square_sum = pairwise_sum.PairwiseSum(self._errors[1])
        self._layout = pairwise_sum.tree_layout((self._starts.shape[1],))
        # the arrays a windowed call updates and the percentile's candidates (GridState); whatever writes the errors
        # outside score_and_sum must drop it (as _score does)
        self._state = None
        self._scored = False

    def __getstate__(self) -> dict:
        """A copy (``copy.deepcopy``, pickle) without the compiled state, which the next windowed call builds again
        from the copy's own arrays (the same floats: its percentile floor starts at -inf again), nor the squared
        errors' sum, which watches a view of a row of the errors (a copy would detach it)."""
        return {**self.__dict__, "_state": None, "_square_sum": None}

    def __setstate__(self, state: dict) -> None:
        """Restore a copy, its squared errors' sum on its own errors (``np.sum`` of them: the floats it had)."""
        self.__dict__.update(state)
        self._square_sum = lazy_module("lasersim.pairwise_sum").PairwiseSum(self._errors[1])

    def critical_depth(self) -> np.ndarray:
        """Return the depth of the first critical tissue under each pristine node, metres (ny, nx); nan: none."""
        critical = self._classes == CRITICAL
        first = np.where(critical.any(axis=1), self._starts[np.arange(len(critical)), critical.argmax(axis=1)], np.nan)
        return first.reshape(self.pristine.shape)

    def metrics(self, heights, window: tuple[slice, slice] | None = None) -> dict[str, float]:
        """Return the metrics (:data:`METRIC_KEYS`, see the module docstring) of the surface ``heights`` (ny, nx).

        Args:
            heights: (ny, nx) current heights, metres.
            window: (row slice, column slice) holding every node changed since the previous call
                (as the ``window`` of the :class:`~lasersim.tissue.PulseResult` of a pulse): only those
                columns are split again and only their part of each sum re-added (:mod:`lasersim.pairwise_sum`:
                the same floats as a full call). None (the default, and always on the first call) splits
                every column and sums with numpy (the reference).

        Raises:
            ShapeError: heights not (ny, nx).
            ParameterError: a window that is not two unit-step slices.
        """
        if window is not None:
            window = unit_window(window, self.pristine.shape)
        if window is None or not self._scored:
            current = as_array(heights, "heights", self.pristine.shape)
            self._heights[:] = np.nan  # every column scored again
            self._score(current, (slice(0, current.shape[0]), slice(0, current.shape[1])))
            self._column_sums.update()
            self._square_sum.update()
            self._scored = True
            error = self._errors[0]
            return self._report(
                *(np.sum(row) for row in self._columns), float(np.sqrt(np.mean(error**2))) if error.size else 0.0,
                float(np.percentile(self._errors[2], P95)) if error.size else 0.0)
        current = heights  # only the window can have changed since the last call: its heights are checked
        if not (type(current) is np.ndarray and current.dtype == np.float64 and current.shape == self.pristine.shape):
            current = as_array(heights, "heights", self.pristine.shape)
        rows, cols = window
        # the columns scored, the sums' trees re-added and the percentile's order statistics, in one compiled call
        deep, finite, low, high = lazy_module("lasersim.resection_kernel").score_and_sum(
            self._grid_state(), current, (rows.start, rows.stop, cols.start, cols.stop))
        if not finite:
            raise NonFiniteError("heights contains NaN or infinity")
        return self._windowed(deep, low, high)

    def metrics_with_cut(self, book, pristine: np.ndarray, heights: np.ndarray, window: tuple[int, int, int, int]
                         ) -> dict[str, float]:
        """:meth:`metrics` of a window of a larger grid after a pulse, and the book of its cut, in one compiled call
        (:func:`~lasersim.resection_kernel.score_and_book`: the same floats as the two calls).

        Args:
            book: the :class:`~lasersim.resection_kernel.CutBook` of the larger grid's cut, its window ``inner``
                where this grid lies.
            pristine: the larger grid's pristine heights, metres.
            heights: its current heights (float64), metres.
            window: (r0, r1, c0, c1) of the larger grid holding every node changed since the previous call: this
                grid's part of it is scored (as :meth:`metrics` with that window), and the cut
                ``pristine - heights`` of it booked (:func:`~lasersim.resection_kernel.book_cut`).

        Raises:
            NonFiniteError: a height in this grid's part of the window is not finite (nothing written or booked).
            ParameterError: no surface scored yet (:meth:`metrics`), or a window outside the heights (nothing read).
            ShapeError: heights or pristine heights not 2-D float64 arrays of the book's cut's shape, or a book whose
                window is not this grid's shape or does not lie in them (nothing read).
        """
        if not self._scored:
            raise ParameterError("metrics_with_cut: score a whole surface first (metrics(heights))")
        if not (all(type(a) is np.ndarray and a.dtype == np.float64 and a.ndim == 2 for a in (pristine, heights))
                and pristine.shape == heights.shape):
            raise ShapeError("metrics_with_cut: heights and pristine must be 2-D float64 arrays of one shape")
        deep, status, low, high = lazy_module("lasersim.resection_kernel").score_and_book(
            self._grid_state(), book, pristine, heights, window, self.pristine.shape)
        if status:
            if status == 1:
                raise NonFiniteError("heights contains NaN or infinity")
            if all(0 <= start <= stop <= size for start, stop, size in zip(window[::2], window[1::2], heights.shape)):
                raise ShapeError(f"heights {heights.shape} must be the book's cut's shape and hold its window, of this "
                                 f"grid's shape {self.pristine.shape}")
            raise ParameterError(f"the window {window} must lie in the heights {heights.shape}")
        return self._windowed(deep, low, high)

    def _grid_state(self):
        """The compiled state of the windowed calls, built on first use (the 95th percentile's lower rank; its floor
        starts at -inf, every error a candidate)."""
        if self._state is None:
            self._state = lazy_module("lasersim.resection_kernel").grid_state(
                self._heights, self._top, self._starts, self._classes, self.depth, self._reach, self._healthy_below,
                self._footprint_index, self._footprint_floor, self._columns, self._errors, self._layout,
                self._column_sums.arrays, self._square_sum.arrays,
                _percentile_index(len(self._footprint_nodes), P95)[1], -np.inf, PERCENTILE_MARGIN)
        return self._state

    def _windowed(self, deep: np.ndarray, low: float, high: float) -> dict[str, float]:
        """The metrics after a windowed call: the cut below the table of the columns ``deep`` split and summed again,
        the 95th percentile interpolated between the order statistics ``low`` and ``high``."""
        if len(deep):
            self._split_deep(deep)
            self._column_sums.update(deep)
        n = self._errors.shape[1]
        return self._report(*self._column_sums.totals.tolist(), math.sqrt(self._square_sum.total / n) if n else 0.0,
                            linear_percentile(self._errors[2], P95, lambda values, k: (low, high)) if n else 0.0)

    def _score(self, current: np.ndarray, window: tuple[slice, slice]) -> None:
        """Write the state of the columns in ``window`` whose heights changed
        (:func:`~lasersim.resection_kernel.score_window`, then :meth:`_split_deep`).

        Raises:
            NonFiniteError: a height in the window is not finite (nothing is written).
        """
        rows, cols = window
        self._state = None  # it writes errors outside score_and_sum: the percentile's candidates are gathered again
        _, _, deep, _, finite = lazy_module("lasersim.resection_kernel").score_window(
            current, (rows.start, rows.stop, cols.start, cols.stop), self._heights, self._top, self._starts,
            self._classes, self.depth, self._reach, self._healthy_below, self._footprint_index, self._footprint_floor,
            self._columns, self._errors, self._layout)
        if not finite:
            raise NonFiniteError("heights contains NaN or infinity")
        self._split_deep(deep)

    def _split_deep(self, deep: np.ndarray) -> None:
        """Add the cut below the table of the (flat) columns ``deep`` to their removed target and critical lengths.

        A cut below the table is split on the fly ([current, pristine - depth]), the columns grouped
        by their number of coarse cells (so each one's split is its own, whatever else is cut); the
        columns the caller vouched for (``healthy_below``: healthy, booked in no row) are not in ``deep``.
        """
        if len(deep):
            top = self._top[deep] - self.depth
            length = top - self._heights[deep]
            cells = np.ceil(length / (COARSE_FACTOR * self.step))
            for group in np.unique(cells):
                part = np.flatnonzero(cells == group)
                starts, classes = _segments(self._fields, self._xy[deep[part]], top[part], self._heights[deep[part]],
                                            self.step)
                below = _lengths(starts, classes, length[part])
                self._columns[1, deep[part]] += below[:, TARGET]
                self._columns[2, deep[part]] += below[:, CRITICAL]

    def _report(self, cut: float, removed_target: float, critical: float, reached: float, rmse: float,
                p95: float) -> dict[str, float]:
        """The metrics from the sums over the columns (m^3 / cell area) and the surface errors (mm)."""
        to_mm3 = self.cell_area * MM3_PER_M3
        removed = float(cut) * to_mm3
        removed_target = float(removed_target) * to_mm3
        critical = float(critical) * to_mm3
        overcut = removed - removed_target - critical
        reached = float(reached) * to_mm3
        target = self.target_mm3
        union = removed + target - reached
        return {
            "target_mm3": target,
            "unreachable_target_mm3": self.unreachable_target_mm3,
            "removed_mm3": removed,
            "removed_target_mm3": removed_target,
            "completeness": reached / target if target > 0.0 else 1.0,
            "residual_target_mm3": target - reached,
            "overcut_mm3": overcut,
            "overcut_fraction": overcut / target if target > 0.0 else 0.0,
            "critical_mm3": critical,
            "surface_rmse_mm": rmse,
            "surface_p95_mm": p95,
            "iou": reached / union if union > 0.0 else 1.0,
        }


def resection_metrics(x, y, pristine, heights, lesion: Lesion, offset=(0.0, 0.0, 0.0), **options) -> dict[str, float]:
    """Return :meth:`ResectionGrid.metrics` of ``heights`` (one call; keep a :class:`ResectionGrid` to score many)."""
    return ResectionGrid(x, y, pristine, lesion, offset, **options).metrics(heights)
