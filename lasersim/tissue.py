r"""Tissue heightfield carved pulse by pulse with the kinematic model (paper eq. 4).

The tissue surface is a height :math:`h(x, y)` (metres, z up) on a regular grid:
``heights[row, col]`` is the height at ``(x[col], y[row])`` (row = y, column = x,
as MuJoCo's heightfield). A pulse with centre :math:`q_c` and unit direction
:math:`v` (into the tissue, :math:`v_z < 0`) moves every surface point
:math:`q = (p, h(p))` to :math:`Q = q + v\,d(q)`. The new surface is that image
re-sampled onto the grid.

Shadowing: the beam removes the segment :math:`[t_1, t_1 + d]` of each line along :math:`v`,
from where the line first meets tissue (a ridge in its path is cut first). The points whose
ray back to the laser meets no tissue lie above the lit floor :math:`Z_L \ge h`
(:func:`_lit_heights`), which every line meets once, where it first meets tissue; the model
moves :math:`Z_L` (:math:`= h` wherever the surface is lit), and each column keeps the tissue
below both :math:`h` and the image. The surface is the grid's triangle mesh (each cell split
along its (i, j)-(i+1, j+1) diagonal); every node of :math:`Z_L` moves by the kinematic model and the
moved mesh is sampled back at the nodes: a node :math:`X` covered by moved triangles
:math:`k` of orientation :math:`s_k = \pm 1` (a triangle flips where the image folds over,
a grazing beam on a steep crater wall) gets the winding-weighted height

.. math::

    H(X) = \frac{\sum_k s_k\, z_k(X)}{\sum_k s_k},

the plain interpolated image height where :math:`X` is covered once, and
:math:`z_3 + (z_1 - z_2)` under a fold with sheets :math:`z_1 > z_2 > z_3`, each sheet
clamped to the old height :math:`h(X)`: the overhang a heightfield cannot hold (a tunnel
under a ridge's rim, a fold on a grazed crater wall) settles on the lowest sheet, so each
column loses exactly the length the beam removed from it, never the overhang as well (its
over-cut is then booked at the top of the column). The new height is :math:`\min(h(X), H(X))`:
ablation only removes tissue.
A vertical beam moves no node sideways and needs no re-sampling. Height queries
(:meth:`TissueState.height_at`, :meth:`TissueState.surface_points`) interpolate bilinearly.

Work is restricted to the nodes whose source can lie within the cut-off radius
:math:`s_{max}` of the beam axis, the profile's support radius at depth :math:`\delta`
(:math:`\sigma\sqrt{2\ln(L/\delta)}` for the Gaussian; depth below ``cutoff`` = :math:`\delta`
is dropped; 0.1 um by default): the axis's footprint stretched
by :math:`1/|v_z|` along the tilt, swept over the heights of the current surface (a
tilted axis crosses a lower or higher surface off :math:`q_c`) and widened by the
image shift :math:`L\,|v_{xy}|`.

Volumes (m^3, with mm^3 properties). Each grid cell is a column of area
:math:`\Delta x \Delta y` cut from the old height :math:`h_0` down to the new
:math:`h_1`; ``removed`` sums :math:`(h_0 - h_1)\Delta x\Delta y`. The signed field
:math:`\phi` (> 0 target, < 0 healthy) is sampled at ``depth_samples + 1``
equally spaced heights in :math:`[h_1, h_0]`; on each sub-interval the healthy
fraction is that of the linear interpolant of :math:`\phi` (exact for a plane
boundary, second order otherwise). ``overcut`` is the healthy part, and
``removed_target = removed - overcut``. The per-cell accumulated over-cut depth
gives the damage mask.

Kernels. A tilted pulse's geometry (the facing test, the lit floor's sweep over the rays' edge
crossings, the kinematic update and the winding re-sampling) runs either as the numpy reference
here (:func:`_all_facing`, :func:`_sweep_crossings`, :func:`_image_heights`) or compiled by numba
(:mod:`lasersim.carving_kernel`): ``TissueState(..., kernel="auto" | "numba" | "numpy")``. Under
``"numba"``, with a :class:`~lasersim.sdf.SignedDistanceField` as the field, the over-cut integral
(:mod:`lasersim.overcut_kernel`: a per-column sign table built on the first pulse skips the columns
cut where the field is one sign), the contour lattice of :meth:`TissueState.surface_points`, the
observation patch of :meth:`TissueState.surface_patch` and one-point :meth:`TissueState.height_at`
(:mod:`lasersim.field_kernel`) and the field lookup :meth:`TissueState.field_value` of the contour cost
(:mod:`lasersim.contour_kernel`) are compiled too; any other field takes the numpy reference. The
compiled steps keep the reference's floating-point operations in their order (no ``fastmath``), so
both give the same heights, volumes and queries bit for bit (tested; ``lasersim bench tissue`` times
both carves in one run, ``lasersim bench env`` both env steps). The grid's lowest and highest node,
which size a pulse's window, are kept by :meth:`TissueState.commit` (heights only fall; each row's
top is refreshed in the pulse's rows), not searched per pulse. The depths :math:`d(s^2)` come from the
profile's own vectorised method under either kernel, so any :class:`~lasersim.beam_profile.BeamProfile` works with both. numba is a
dependency (pyproject) because it makes the carve 4-5x faster; ``"auto"`` (the default) uses
it when it can be imported and falls back to the reference otherwise, which changes the speed and
never a result. numba is imported on a state's first tilted carve, never by ``import lasersim``;
its first compilation takes a few seconds (about 9 s on the shared 2-core machine) and is cached
on disk, so later processes only load it (1-2 s with numba's own import).
"""

from __future__ import annotations

import functools
import importlib.util
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np

from lasersim.beam_profile import BeamProfile
from lasersim.errors import ParameterError, ShapeError
from lasersim.grid_window import WindowBox
from lasersim.lazy_import import lazy_module
from lasersim.sdf import SignedDistanceField
from lasersim.units import MM3_PER_M3
from lasersim.validation import as_array, as_direction, as_points, as_positive, as_vector3


class SignedField(Protocol):
    """Anything with ``value(points (N, 3)) -> (N,)`` in metres, > 0 in the target region."""

    def value(self, points: np.ndarray) -> np.ndarray: ...


class TargetEverywhere:
    """The :class:`SignedField` that is target at every point: a :class:`TissueState` over it books every
    cut as target and none as over-cut, for a state whose heights alone matter (a planner's copy, a bench)."""

    @staticmethod
    def value(points: np.ndarray) -> np.ndarray:
        """1.0 m at each of the (N, 3) ``points``."""
        return np.ones(len(points))


@dataclass(frozen=True)
class PulseVolumes:
    """Tissue removed by one pulse (or a running total), m^3."""

    removed: float
    removed_target: float
    overcut: float

    @property
    def removed_mm3(self) -> float:
        """Removed volume, mm^3."""
        return self.removed * MM3_PER_M3

    @property
    def removed_target_mm3(self) -> float:
        """Removed target (phi > 0) volume, mm^3."""
        return self.removed_target * MM3_PER_M3

    @property
    def overcut_mm3(self) -> float:
        """Removed healthy (phi < 0) volume, mm^3."""
        return self.overcut * MM3_PER_M3

    def __add__(self, other: PulseVolumes) -> PulseVolumes:
        return PulseVolumes(
            self.removed + other.removed,
            self.removed_target + other.removed_target,
            self.overcut + other.overcut,
        )


_NO_VOLUME = PulseVolumes(0.0, 0.0, 0.0)


def _frozen(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


@dataclass(frozen=True)
class PulseResult:
    """What one pulse does to the tissue (:meth:`TissueState.predict_pulse`).

    Attributes:
        volumes: Its removed, target and over-cut volumes, m^3.
        window: (row slice, column slice) of the grid nodes it may change.
        heights: New heights in the window, (rows, cols) m (read-only; empty for a pulse below the cutoff).
        overcut_depth: Healthy depth it removes at each node of the window, m (read-only).
        generation: The tissue state it was predicted on.
    """

    volumes: PulseVolumes
    window: tuple[slice, slice]
    heights: np.ndarray
    overcut_depth: np.ndarray
    generation: int

    @functools.cached_property
    def lowest(self) -> float:
        """The lowest new height in the window, m (inf for an empty window; found once)."""
        return float(self.heights.min()) if self.heights.size else np.inf


def _regular_axis(values, name: str) -> tuple[np.ndarray, float]:
    """Return a read-only copy of an evenly spaced, increasing axis and its step."""
    axis = as_array(values, name, (None,)).copy()
    axis.flags.writeable = False
    if axis.size < 2:
        raise ShapeError(f"{name} needs at least 2 nodes, got {axis.size}")
    steps = np.diff(axis)
    step = float(steps.mean())
    if step <= 0.0 or np.abs(steps - step).max() > 1e-6 * step:
        raise ParameterError(f"{name} must be strictly increasing and evenly spaced")
    return axis, step


MAX_SIGN_NODES = 32767
"""The most z nodes of a field the compiled over-cut takes (its sign tables hold int16 node indices)."""
_QUERY_OFFSET = (0.3183098861837907e-6, 0.2718281828459045e-6)
"""Offset of the query points from the grid nodes, in grid steps: no query lies on a mesh edge."""


def _winding_heights(
    ix, iy, iz, x0: float, y0: float, dx: float, dy: float, ceiling: np.ndarray | None = None,
    query_offset: tuple[float, float] = _QUERY_OFFSET,
) -> tuple[np.ndarray, np.ndarray]:
    r"""Column heights of an image mesh at the grid nodes, counted with the mesh's winding number.

    ``(ix, iy, iz)`` (m, n) are the images of the nodes of an m x n grid (origin ``(x0, y0)``,
    steps ``(dx, dy)``); each grid cell is split into two triangles. At a node :math:`X`
    covered by image triangles :math:`k` with orientations :math:`s_k = \pm 1` and
    interpolated heights :math:`z_k`, returns :math:`H = \sum_k s_k z_k / W` with the winding
    number :math:`W = \sum_k s_k` (``W`` = 1 wherever the node is covered once, and where the
    surface folds over, sheets :math:`z_1 > z_2 > z_3` with signs +, -, +, so
    :math:`H = z_3 + (z_1 - z_2)`: the overhang's tissue settles on the lowest sheet and the
    column keeps the volume the kinematic model predicts). With ``ceiling`` (m, n) each sheet
    counts as :math:`\min(c, z_k)`, :math:`c` the ceiling at the node: :math:`H = \sum_k s_k
    \min(c, z_k) / W` is then the top of the tissue below :math:`c` and below the image, the
    overhangs settled (the pieces between :math:`z_2` and :math:`z_1` stay where they lie under
    :math:`c`). The nodes are queried ``query_offset`` grid steps off the nodes, so that none lies on
    an edge of the image mesh. Returns ``(H, W)``; H is meaningful where ``W > 0.5``.
    """
    m, n = iz.shape
    qx0, qy0 = x0 + query_offset[0] * dx, y0 + query_offset[1] * dy
    index = np.arange(m * n).reshape(m, n)
    corner = index[:-1, :-1].ravel()
    a = np.concatenate((corner, corner))
    b = np.concatenate((index[:-1, 1:].ravel(), index[1:, 1:].ravel()))
    c = np.concatenate((index[1:, 1:].ravel(), index[1:, :-1].ravel()))
    X, Y, Z = ix.ravel(), iy.ravel(), iz.ravel()
    area = (X[b] - X[a]) * (Y[c] - Y[a]) - (Y[b] - Y[a]) * (X[c] - X[a])  # twice the signed area
    keep = area != 0.0
    a, b, c, area = a[keep], b[keep], c[keep], area[keep]
    # candidate nodes: the grid nodes inside each triangle's bounding box
    lo_x = np.minimum(np.minimum(X[a], X[b]), X[c])
    hi_x = np.maximum(np.maximum(X[a], X[b]), X[c])
    lo_y = np.minimum(np.minimum(Y[a], Y[b]), Y[c])
    hi_y = np.maximum(np.maximum(Y[a], Y[b]), Y[c])
    j0 = np.maximum(np.ceil((lo_x - qx0) / dx), 0).astype(np.intp)
    j1 = np.minimum(np.floor((hi_x - qx0) / dx), n - 1).astype(np.intp)
    i0 = np.maximum(np.ceil((lo_y - qy0) / dy), 0).astype(np.intp)
    i1 = np.minimum(np.floor((hi_y - qy0) / dy), m - 1).astype(np.intp)
    width = np.maximum(j1 - j0 + 1, 0)
    count = width * np.maximum(i1 - i0 + 1, 0)
    triangle = np.repeat(np.arange(count.size), count)
    offset = np.arange(triangle.size) - np.repeat(np.cumsum(count) - count, count)
    cols = j0[triangle] + offset % width[triangle]
    rows = i0[triangle] + offset // width[triangle]
    qx, qy = qx0 + cols * dx, qy0 + rows * dy
    a, b, c, area = a[triangle], b[triangle], c[triangle], area[triangle]
    # barycentric coordinates of the query in its candidate triangle
    weight_a = ((X[b] - qx) * (Y[c] - qy) - (Y[b] - qy) * (X[c] - qx)) / area
    weight_b = ((X[c] - qx) * (Y[a] - qy) - (Y[c] - qy) * (X[a] - qx)) / area
    weight_c = 1.0 - weight_a - weight_b
    inside = (weight_a >= 0.0) & (weight_b >= 0.0) & (weight_c >= 0.0)
    sign = np.sign(area[inside])
    z = weight_a[inside] * Z[a[inside]] + weight_b[inside] * Z[b[inside]] + weight_c[inside] * Z[c[inside]]
    node = rows[inside] * n + cols[inside]
    if ceiling is not None:
        z = np.minimum(z, ceiling.ravel()[node])
    total = np.bincount(node, weights=sign * z, minlength=m * n)
    winding = np.bincount(node, weights=sign, minlength=m * n)
    heights = total / np.where(winding > 0.5, winding, 1.0)
    return heights.reshape(m, n), winding.reshape(m, n)


def _image_heights(xs, ys, lit, depth, v, old, dx: float, dy: float, query_offset: tuple[float, float]) -> np.ndarray:
    r"""New heights of a window (m, n) after its lit-floor nodes move by :math:`v\,d`, metres (numpy reference).

    Node (i, j) at ``(xs[j], ys[i], lit[i, j])`` moves to :math:`Q = q + v\,d_{ij}` (``depth``
    (m, n), m); the moved mesh is re-sampled with :func:`_winding_heights`, each sheet clamped to
    ``old``. Nodes it does not cover (the window's rim, where :math:`d` is below the cutoff) keep
    ``old``; no node rises above ``old``. ``query_offset``: as :func:`_winding_heights`'.
    """
    gx, gy = np.meshgrid(xs, ys)
    ix, iy, iz = gx + v[0] * depth, gy + v[1] * depth, lit + v[2] * depth
    image, winding = _winding_heights(ix, iy, iz, xs[0], ys[0], dx, dy, old, query_offset)
    return np.minimum(old, np.where(winding > 0.5, image, old))


_AIR_DROP = 1.0
"""How far below the lowest node the shadow test puts the ground beyond the grid, metres: air there."""


def _ray_crossings(step_x: float, step_y: float, length: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    r"""Where a ray from a grid node crosses the triangle mesh's edges within ``length`` of it (metres).

    The ray runs :math:`(j + \tau a, i + \tau b)` in index units (``step_x`` = :math:`a`,
    ``step_y`` = :math:`b` per metre): it crosses columns at :math:`\tau = m/|a|`, rows at
    :math:`m/|b|` and cell diagonals (:math:`x - y` integer) at :math:`m/|a - b|`, m = 1, 2, ...
    Each crossing lies on a mesh edge between two nodes. Returns ``tau`` (K,), the (row, col)
    offsets from the ray's node of each edge's first and second node, (K, 2) each, and the
    weight of the second (K,): the mesh height there is :math:`(1 - w) h_1 + w h_2`.
    """
    taus, firsts, seconds, weights = [], [], [], []
    for rate, kind in ((abs(step_x), "col"), (abs(step_y), "row"), (abs(step_x - step_y), "diagonal")):
        if rate == 0.0:
            continue
        m = np.arange(1.0, np.floor(length * rate) + 1.0)
        tau = m / rate
        if kind == "col":  # on the column j + sign(a) m, between rows floor(y) and floor(y) + 1
            free, fixed = tau * step_y, np.copysign(m, step_x)
        elif kind == "row":
            free, fixed = tau * step_x, np.copysign(m, step_y)
        else:  # on the diagonal x - y = sign(a - b) m, between (floor(y), floor(y) + D) and one cell on
            free, fixed = tau * step_y, np.copysign(m, step_x - step_y)
        low = np.floor(free)
        first = np.column_stack((low, fixed + (low if kind == "diagonal" else 0.0)))
        step = np.array([1.0, 1.0]) if kind == "diagonal" else np.array([1.0, 0.0])
        if kind == "row":  # (row, col): the row is fixed, the column runs
            first, step = first[:, ::-1], step[::-1]
        taus.append(tau)
        firsts.append(first)
        seconds.append(first + step)
        weights.append(free - low)
    first, second = np.concatenate(firsts).astype(np.intp), np.concatenate(seconds).astype(np.intp)
    return np.concatenate(taus), first, second, np.concatenate(weights)


def _all_facing(heights: np.ndarray, v: np.ndarray, dx: float, dy: float) -> bool:
    r"""Whether every mesh triangle faces the beam, :math:`v_z - \nabla h \cdot v_{xy} < 0`: then each line
    along the beam meets the mesh once (the ray's height above it falls monotonically) and all of it is lit."""
    h00, h01, h10, h11 = heights[:-1, :-1], heights[:-1, 1:], heights[1:, :-1], heights[1:, 1:]
    lower = ((h01 - h00) * v[0] / dx + (h11 - h01) * v[1] / dy).min(initial=np.inf)
    upper = ((h11 - h10) * v[0] / dx + (h10 - h00) * v[1] / dy).min(initial=np.inf)
    return bool(min(lower, upper) > v[2])


def _sweep_crossings(
    local: np.ndarray, lit: np.ndarray, drops: np.ndarray, first: np.ndarray, second: np.ndarray, weight: np.ndarray
) -> None:
    """Raise ``lit`` (rows, cols) in place to the highest point its rays cross, metres (numpy reference).

    Crossing k of node (i, j) lies between ``local[first[k] + (i, j)]`` and ``local[second[k] + (i, j)]``
    (``local`` the padded neighbourhood), at weight ``weight[k]`` of the second, ``drops[k]`` = :math:`v_z\tau_k`
    below it: one pass over the whole window per crossing.
    """
    shape = lit.shape
    seen = np.empty(shape)
    for drop, (r1, c1), (r2, c2), w in zip(drops, first, second, weight):
        np.multiply(local[r1 : r1 + shape[0], c1 : c1 + shape[1]], 1.0 - w, out=seen)
        seen += w * local[r2 : r2 + shape[0], c2 : c2 + shape[1]]
        seen += drop  # the ray's drop from the crossing to the node
        np.maximum(lit, seen, out=lit)


class _Carving(NamedTuple):
    """The geometric steps of a tilted pulse's carve: the numpy reference, or :mod:`lasersim.carving_kernel`'s."""

    all_facing: Callable[[np.ndarray, np.ndarray, float, float], bool]
    sweep_crossings: Callable[..., None]
    image_heights: Callable[..., np.ndarray]
    facing_floor: Callable[..., tuple] | None = None
    """:func:`lasersim.carving_kernel.facing_floor` (compiled: :func:`_lit_heights`'s first steps in one call)."""


_NUMPY_CARVING = _Carving(_all_facing, _sweep_crossings, _image_heights)

KERNELS = ("auto", "numba", "numpy")
"""The values of :class:`TissueState`'s ``kernel``."""


def _resolve_kernel(kernel: str) -> str:
    """Return ``"numba"`` or ``"numpy"`` for a ``kernel`` of :data:`KERNELS`, without importing numba."""
    if kernel not in KERNELS:
        raise ParameterError(f"kernel must be one of {list(KERNELS)}, got {kernel!r}")
    has_numba = importlib.util.find_spec("numba") is not None
    if kernel == "numba" and not has_numba:
        raise ParameterError("kernel 'numba' needs the numba package (pip install numba), or use kernel 'numpy'")
    if kernel == "auto":
        return "numba" if has_numba else "numpy"
    return kernel


@functools.cache
def _carving(kernel: str) -> _Carving:
    """The carving steps of a resolved ``kernel``; the compiled ones import (and on first use compile) numba."""
    if kernel == "numpy":
        return _NUMPY_CARVING
    from lasersim import carving_kernel

    return _Carving(carving_kernel.all_facing, carving_kernel.sweep_crossings, carving_kernel.image_heights,
                    carving_kernel.facing_floor)


def _lit_heights(
    heights: np.ndarray, rows: slice, cols: slice, v: np.ndarray, dx: float, dy: float,
    carving: _Carving = _NUMPY_CARVING, extremes: tuple[float, float] | None = None, facing: bool | None = None,
) -> np.ndarray:
    r"""Height of the lit region's floor at the nodes of a window, (rows, cols) of the window, metres.

    The tissue lies below the grid's triangle mesh :math:`h` (cells split along the
    (i, j)-(i+1, j+1) diagonal); beyond the grid is air. A point is *lit* when the ray from it
    back to the laser, :math:`p - \tau v` (:math:`\tau \ge 0`), meets no tissue; the lit region
    is everything above

    .. math::

        Z_L(x) = \max_{\tau \ge 0}\; h(x - \tau v_{xy}) + \tau v_z \;\ge\; h(x),

    equal to :math:`h` where the surface is lit and above it in the shadow of a ridge (the
    shadow's boundary, a surface of rays grazing the ridge). Every line along the beam meets
    :math:`Z_L` once, where it first meets tissue. Along each ray the mesh is linear between
    its edge crossings (:func:`_ray_crossings`, the same offsets from every node), so the
    maximum is taken over those crossings (in order of :math:`\tau`, by ``carving.sweep_crossings``):
    exact for the mesh. ``extremes``: the grid's (lowest, highest) height, m, when the caller keeps them (None:
    found here). Rays are followed until they rise above the highest node (beyond,
    :math:`h + \tau v_z` is below the node they start from); where every triangle they can pass
    faces the beam (``carving.all_facing``) nothing is in shadow and :math:`Z_L = h`. ``facing``: that test's
    answer when the caller has it (``carving.facing_floor``'s), else None.
    """
    m, n = heights.shape
    window = heights[rows, cols]
    lowest, highest = (float(heights.min()), float(heights.max())) if extremes is None else extremes
    step_x, step_y = -v[0] / dx, -v[1] / dy  # index units per metre of ray, back towards the laser
    length = (highest - float(window.min())) / -v[2]
    pad_x, pad_y = int(np.ceil(length * abs(step_x))) + 2, int(np.ceil(length * abs(step_y))) + 2
    r0, c0 = rows.start - pad_y, cols.start - pad_x
    src_r, src_c = slice(max(r0, 0), min(rows.stop + pad_y, m)), slice(max(c0, 0), min(cols.stop + pad_x, n))
    if facing is None and length > 0.0:
        facing = carving.all_facing(np.ascontiguousarray(heights[src_r, src_c]), v, dx, dy)
    if length <= 0.0 or facing:
        return window.copy()
    tau, first, second, weight = _ray_crossings(step_x, step_y, length)
    if tau.size == 0:  # the rays rise above every node within the first cell
        return window.copy()
    order = np.argsort(tau, kind="stable")
    # the window and every node its rays pass, in an array padded with air
    local = np.full((window.shape[0] + 2 * pad_y, window.shape[1] + 2 * pad_x), lowest - _AIR_DROP)
    local[src_r.start - r0 : src_r.stop - r0, src_c.start - c0 : src_c.stop - c0] = heights[src_r, src_c]
    lit = window.copy()
    pad = np.array([pad_y, pad_x])
    carving.sweep_crossings(local, lit, v[2] * tau[order], first[order] + pad, second[order] + pad, weight[order])
    return lit


_NO_HIGHEST = (-1, 0, 0.0)
"""No highest node kept (:meth:`TissueState._extremes` searches the rows)."""


def _node_range(start: float, size: int, step: float, center: float, half_width: float) -> slice:
    """The nodes of an axis (first node ``start``, ``size`` nodes, ``step`` apart, m) within ``half_width`` of
    ``center`` (m), a tolerance of 1e-9 steps each side."""
    lo = math.ceil((center - half_width - start) / step - 1e-9)
    hi = math.floor((center + half_width - start) / step + 1e-9) + 1
    lo = 0 if lo < 0 else size if lo > size else lo  # min(max(lo, 0), size) of ints, without the calls
    hi = 0 if hi < 0 else size if hi > size else hi
    return slice(lo, hi if hi > lo else lo)


def _axis_window(c: float, v_i: float, v_z: float, rise: tuple[float, float, float], s_max: float, amplitude: float,
                 start: float, size: int, step: float) -> slice:
    """:meth:`TissueState._window`'s nodes along one axis: the axis's crossings of the heights ``c_z + rise`` (m) off
    the centre's coordinate ``c``, widened by the reach; the axis's nodes as :func:`_node_range`'s."""
    low = high = rise[0] * v_i / v_z
    for offset in (rise[1] * v_i / v_z, rise[2] * v_i / v_z):  # min() and max(): the first of equal values kept
        if offset < low:
            low = offset
        if offset > high:
            high = offset
    reach = s_max * math.sqrt(1.0 + v_i ** 2 / v_z ** 2) + amplitude * abs(v_i)
    low, high = c + low - reach, c + high + reach
    if not math.isfinite(high - low):  # e.g. an amplitude near the float range: no window, no NaN index
        raise ParameterError(f"a pulse of amplitude {amplitude:g} m reaches no finite window of the grid")
    return _node_range(start, size, step, 0.5 * (low + high), 0.5 * (high - low))


class TissueState:
    """Heights on a regular grid, carved by Gaussian pulses, with volume bookkeeping.

    Args:
        x: node x coordinates (ncol,), evenly spaced, increasing, metres.
        y: node y coordinates (nrow,), evenly spaced, increasing, metres.
        heights: pristine surface (nrow, ncol), metres; ``heights[row, col]`` at ``(x[col], y[row])``.
        field: signed field of the target region (``value(points) -> (N,)``, metres).
        cutoff: depths below this are not carved, metres (sets the work window).
        depth_samples: sub-intervals per column for the over-cut integral, >= 1.
        damage_threshold: accumulated over-cut depth that marks a cell damaged, metres.
        kernel: the carving's geometry: ``"numba"`` (:mod:`lasersim.carving_kernel`, compiled),
            ``"numpy"`` (the reference) or ``"auto"``: numba when it can be imported, else numpy.
            Both give the same heights bit for bit.

    Raises:
        ParameterError: a parameter is out of range; ``kernel`` is unknown, or ``"numba"`` without numba.
    """

    def __init__(
        self,
        x,
        y,
        heights,
        field: SignedField,
        *,
        cutoff: float = 1e-7,
        depth_samples: int = 2,
        damage_threshold: float = 1e-5,
        kernel: str = "auto",
    ) -> None:
        self.x, self._dx = _regular_axis(x, "x")
        self.y, self._dy = _regular_axis(y, "y")
        self._pristine = as_array(heights, "heights", (self.y.size, self.x.size)).copy()
        self._pristine.flags.writeable = False
        if not callable(getattr(field, "value", None)):
            raise ParameterError("field must have a value(points) method")
        if int(depth_samples) < 1:
            raise ParameterError(f"depth_samples must be >= 1, got {depth_samples}")
        self._field = field
        self.cutoff = as_positive(cutoff, "cutoff")
        self.depth_samples = int(depth_samples)
        self.damage_threshold = as_positive(damage_threshold, "damage_threshold")
        self._kernel = _resolve_kernel(kernel)
        self._fractions = np.linspace(0.0, 1.0, self.depth_samples + 1)
        # the compiled over-cut and field queries: for the SDF itself (a subclass may override value()) of at most
        # MAX_SIGN_NODES nodes along z (the over-cut's int16 sign tables; a finer field takes the numpy over-cut)
        self._compiled_field = (self._kernel == "numba" and type(field) is SignedDistanceField
                                and field.values.shape[2] <= MAX_SIGN_NODES)
        self._field_arrays: tuple | None = None  # the field's arrays for the compiled over-cut, on first use
        self.cell_area = self._dx * self._dy
        self._support: tuple = (None, 0.0, 0.0)  # (profile, cutoff, the profile's support radius there): _window
        self._generation = 0
        # the arrays are made once and restored in place (their identities last: the batched env's address table)
        self._heights = self._pristine.copy()
        self._overcut_depth = np.zeros_like(self._pristine)
        self._pristine_row_top = self._pristine.max(axis=1)  # each row's highest node: heights only fall
        self._row_top = self._pristine_row_top.copy()
        self._pristine_lowest = float(self._pristine.min())
        self._changed = WindowBox(self._pristine.shape)  # the windows written since the reset
        self.reset()

    # -- state ---------------------------------------------------------------------------------
    def reset(self) -> None:
        """Restore the pristine surface and zero the running totals and the damage record.

        Only the nodes in :attr:`changed_window` are written back, in the same arrays: the state's own pulses
        (:meth:`commit`, :meth:`count_pulse`) note their windows, a caller writing the arrays another way notes
        its own (:meth:`mark_changed`).
        """
        window = self._changed.window
        if window is not None:
            rows, cols = window
            self._heights[rows, cols] = self._pristine[rows, cols]
            self._overcut_depth[rows, cols] = 0.0
            self._row_top[rows] = self._pristine_row_top[rows]
        self._changed.clear()
        self._lowest = self._pristine_lowest
        self._totals = [0.0, 0.0, 0.0]  # removed, removed target, over-cut: :attr:`totals`
        self.n_pulses = 0
        self._generation += 1

    @property
    def totals(self) -> PulseVolumes:
        """The volumes of the pulses since the :meth:`reset`, summed pulse by pulse, m^3."""
        return PulseVolumes(*self._totals)

    @property
    def changed_window(self) -> tuple[slice, slice] | None:
        """The (row slice, column slice) box around every node whose height or over-cut depth was noted changed
        since the last :meth:`reset` (None: none), by the commits and :meth:`mark_changed`."""
        return self._changed.window

    def mark_changed(self, window: tuple[slice, slice] | None = None) -> None:
        """Note that the heights or the over-cut depths were written in ``window`` (a (row slice, column slice)
        pair, :func:`~lasersim.grid_window.unit_window`; None: anywhere): :meth:`reset` restores it.

        Raises:
            ParameterError: a bad window.
        """
        self._changed.add(window)

    @property
    def field(self) -> SignedField:
        """The target's signed field (read-only: the compiled paths keep its arrays and a per-column sign table)."""
        return self._field

    @property
    def kernel(self) -> str:
        """The carving kernel in use, ``"numba"`` or ``"numpy"`` (``"auto"`` resolved)."""
        return self._kernel

    @property
    def heights(self) -> np.ndarray:
        """Current surface (nrow, ncol), metres (read-only view)."""
        view = self._heights.view()
        view.flags.writeable = False
        return view

    @property
    def pristine(self) -> np.ndarray:
        """Surface before any pulse (nrow, ncol), metres (read-only)."""
        return self._pristine

    @property
    def overcut_depth(self) -> np.ndarray:
        """Accumulated healthy-tissue depth removed per cell (nrow, ncol), metres (read-only view)."""
        view = self._overcut_depth.view()
        view.flags.writeable = False
        return view

    @property
    def damage_mask(self) -> np.ndarray:
        """Cells whose accumulated over-cut depth exceeds ``damage_threshold``, (nrow, ncol) bool."""
        return self._overcut_depth > self.damage_threshold

    # -- queries -------------------------------------------------------------------------------
    def _interpolate(self, heights: np.ndarray, px: np.ndarray, py: np.ndarray) -> np.ndarray:
        """Bilinear interpolation of ``heights`` at (px, py), clamped to the grid's edge."""
        fx = np.clip((px - self.x[0]) / self._dx, 0.0, self.x.size - 1.0)
        fy = np.clip((py - self.y[0]) / self._dy, 0.0, self.y.size - 1.0)
        ix = np.minimum(fx.astype(np.intp), self.x.size - 2)
        iy = np.minimum(fy.astype(np.intp), self.y.size - 2)
        tx = fx - ix
        ty = fy - iy
        flat = heights.ravel()
        corner = iy * self.x.size + ix
        h00, h01 = flat.take(corner), flat.take(corner + 1)
        h10, h11 = flat.take(corner + self.x.size), flat.take(corner + self.x.size + 1)
        low = h00 + tx * (h01 - h00)
        high = h10 + tx * (h11 - h10)
        return low + ty * (high - low)

    def height_at(self, xy) -> np.ndarray | float:
        """Return the current surface height at ``xy`` ((2,) -> float, (N, 2) -> (N,)), metres, bilinear."""
        if self._kernel == "numba" and type(xy) is np.ndarray and xy.shape == (2,) and xy.dtype == np.float64:
            px, py = float(xy[0]), float(xy[1])  # one point of the env's own: the compiled bilinear, same value
            if math.isfinite(px) and math.isfinite(py):
                kernel = lazy_module("lasersim.field_kernel")
                return kernel.bilinear(self._heights, self.x[0], self.y[0], self._dx, self._dy, px, py)
        single = np.ndim(xy) == 1
        points = as_array(xy, "xy", (2,) if single else (None, 2)).reshape(-1, 2)
        z = self._interpolate(self._heights, points[:, 0], points[:, 1])
        return float(z[0]) if single else z

    def contains(self, xy) -> bool:
        """Return whether ``xy`` (2,) lies on the grid."""
        px, py = as_array(xy, "xy", (2,))
        return bool(self.x[0] <= px <= self.x[-1] and self.y[0] <= py <= self.y[-1])

    def surface_points(self, center_xy, radius: float, spacing: float | None = None) -> np.ndarray:
        """Return current surface points within ``radius`` of ``center_xy`` (horizontally), (N, 3), metres.

        With ``spacing`` None these are the grid nodes in the disc; otherwise a square
        lattice of that pitch centred on ``center_xy``, heights by bilinear interpolation.
        """
        cx, cy = as_array(center_xy, "center_xy", (2,))
        radius = as_positive(radius, "radius")
        if spacing is not None and self._kernel == "numba":
            offsets = self._lattice(radius, as_positive(spacing, "spacing"))
            return lazy_module("lasersim.field_kernel").lattice_points(
                self._heights, self.x[0], self.y[0], self._dx, self._dy, self.x[-1], self.y[-1], offsets, cx, cy,
                radius**2 * (1.0 + 1e-9))
        if spacing is None:
            cols = self._index_range(self.x, self._dx, cx, radius)
            rows = self._index_range(self.y, self._dy, cy, radius)
            gx, gy = np.meshgrid(self.x[cols], self.y[rows])
            gz = self._heights[rows, cols]
        else:
            offsets = self._lattice(radius, as_positive(spacing, "spacing"))
            gx, gy = np.meshgrid(cx + offsets, cy + offsets)
            gz = None
        inside = (gx - cx) ** 2 + (gy - cy) ** 2 <= radius**2 * (1.0 + 1e-9)
        inside &= (gx >= self.x[0]) & (gx <= self.x[-1]) & (gy >= self.y[0]) & (gy <= self.y[-1])
        px, py = gx[inside], gy[inside]
        pz = gz[inside] if gz is not None else self._interpolate(self._heights, px, py)
        return np.column_stack((px, py, pz))

    @staticmethod
    @functools.cache
    def _lattice(radius: float, pitch: float) -> np.ndarray:
        """Offsets of a square lattice of pitch ``pitch`` within ``radius`` of 0 along one axis (read-only), m."""
        return _frozen(np.arange(-np.floor(radius / pitch), np.floor(radius / pitch) + 1) * pitch)

    def surface_patch(self, center_xy: np.ndarray, offsets: np.ndarray, depth: float) -> tuple[np.ndarray, np.ndarray]:
        """Heights (K,) at ``center_xy + offsets`` ((2,) and (K, 2), m, bilinear), and the field (2K,) at those surface
        points followed by the same points ``depth`` (m) lower.

        Compiled (:func:`lasersim.field_kernel.patch_values`) for a
        :class:`~lasersim.sdf.SignedDistanceField` under the numba kernel, the same values as the reference.
        """
        if self._compiled_field:
            field, _ = self._compiled_field_arrays()
            return lazy_module("lasersim.field_kernel").patch_values(
                self._heights, self.x[0], self.y[0], self._dx, self._dy, offsets, center_xy[0], center_xy[1], depth,
                *field)
        xy = center_xy + offsets
        z = self._interpolate(self._heights, xy[:, 0], xy[:, 1])
        surface = np.column_stack((xy, z))
        below = surface - np.array([0.0, 0.0, depth])
        return z, np.asarray(self.field.value(np.concatenate((surface, below))), dtype=np.float64)

    def field_value(self, points: np.ndarray) -> np.ndarray:
        """The target's signed field at ``points`` (N, 3) float64 (m), (N,) m: :attr:`field`'s ``value``.

        Compiled (:func:`lasersim.contour_kernel.field_values`) for a
        :class:`~lasersim.sdf.SignedDistanceField` under the numba kernel, the same values as the reference.

        Raises:
            ShapeError: points not (N, 3) numeric.
            NonFiniteError: NaN or infinity in points.
        """
        points = as_points(points)
        if self._compiled_field:
            return lazy_module("lasersim.contour_kernel").field_values(points, *self._compiled_field_arrays()[0])
        return np.asarray(self.field.value(points), dtype=np.float64)

    @staticmethod
    def _index_range(axis: np.ndarray, step: float, center: float, half_width: float) -> slice:
        return _node_range(float(axis[0]), axis.size, step, center, half_width)

    # -- carving -------------------------------------------------------------------------------
    _highest: tuple[int, int, float] = _NO_HIGHEST
    """The highest node :meth:`_extremes` found last: (the reset epoch, its row, its height); a class default."""

    def _extremes(self) -> tuple[float, float]:
        """The surface's lowest and highest node, m (kept up to date by :meth:`commit`, not searched).

        The highest is the rows' (``_row_top``): between two resets a compiled commit only lowers heights, so the row
        that held it last holds it still unless that row fell; the rows are searched again only then, after a reset
        (the epoch ``_generation - n_pulses``, which a pulse keeps and a reset raises) or a :meth:`commit` (whose
        result may raise heights). Their ``max``'s float: the value at
        ``argmax`` (a zero is searched by ``max``, whose tie of signed zeros may give either, and not kept).
        """
        epoch, row, top = self._highest
        tops = self._row_top
        if epoch != self._generation - self.n_pulses or tops[row] != top:
            row = int(tops.argmax())
            top = float(tops[row])
            if top == 0.0:
                return self._lowest, float(tops.max())
            self._highest = (self._generation - self.n_pulses, row, top)
        return self._lowest, top

    def _window(self, q_c: np.ndarray, v: np.ndarray, beam: BeamProfile,
                extremes: tuple[float, float]) -> tuple[slice, slice]:
        r"""Grid rows and columns whose nodes a pulse can change (module docstring).

        A surface point at height :math:`z` is within :math:`s_{max}` of the axis only inside
        an ellipse centred where the axis crosses that height, :math:`(z - z_c)\,v_{xy}/v_z` from
        :math:`q_c`, whose extent along axis :math:`i` is :math:`\pm s_{max}\sqrt{1 + v_i^2/v_z^2}`
        (semi-axes :math:`s_{max}` and :math:`s_{max}/|v_z|`, the latter along the tilt); the heights span
        the current surface's range, and images land up to :math:`L\,|v_{xy}|` from their sources.
        ``extremes``: the surface's lowest and highest node, :meth:`_extremes` (the caller reads them once).
        """
        support = self._support
        if beam is not support[0] or self.cutoff != support[1]:  # once per profile and cutoff
            support = self._support = (beam, self.cutoff, beam.support_radius(self.cutoff))
        s_max, amplitude = support[2], beam.amplitude
        (cx, cy, cz), (vx, vy, vz) = q_c.tolist(), v.tolist()  # Python floats: numpy's IEEE operations, cheaper
        rise = (extremes[0] - cz, extremes[1] - cz, cz - cz)
        x, y = self.x, self.y
        return (_axis_window(cy, vy, vz, rise, s_max, amplitude, float(y[0]), y.size, self._dy),
                _axis_window(cx, vx, vz, rise, s_max, amplitude, float(x[0]), x.size, self._dx))

    def carve(self, center, direction, beam: BeamProfile) -> tuple[tuple[slice, slice], np.ndarray]:
        """Return the window (row slice, col slice) a pulse changes and its new heights there.

        Pure: the state is not modified (see :meth:`apply_pulse`).
        """
        q_c, v, window, old, lit = self.carve_nodes(center, direction, beam)
        if window is None:
            return (slice(0, 0), slice(0, 0)), np.empty((0, 0))
        rows, cols = window
        xs, ys = self.x[cols], self.y[rows]
        # the profile seam: the depths come from the profile's own vectorised method, whichever kernel
        nodes = np.empty((*old.shape, 3))
        nodes[:, :, 0], nodes[:, :, 1], nodes[:, :, 2] = xs, ys[:, None], lit
        depth = beam.depth(nodes.reshape(-1, 3), q_c, v).reshape(old.shape)
        if lit is old:
            return (rows, cols), old + v[2] * depth
        return (rows, cols), _carving(self._kernel).image_heights(xs, ys, lit, depth, v, old, self._dx, self._dy,
                                                                  _QUERY_OFFSET)

    def carve_nodes(self, center, direction, beam: BeamProfile, *, old_heights: bool = True) -> tuple:
        """The checked centre q_c (3,) and unit beam v (3,) of a pulse, its window, old heights and lit floor there.

        Returns ``(q_c, v, window, old, lit)``: ``window`` None when the pulse carves nothing (a peak
        at most :attr:`cutoff`, or a support narrower than a cell between the nodes); ``old`` the
        window's heights (contiguous; a tilted beam's None without ``old_heights``, for a caller that reads the
        grid itself); ``lit`` the lit floor the nodes move from, ``old`` itself for a
        vertical beam (every node lit and its own source). :meth:`carve` moves the nodes by the
        profile's depths there (the batched env's kernels the same way, :mod:`lasersim.envs.pulse_batch`).

        Raises:
            ParameterError: a direction that does not point into the tissue (v_z > -1e-3).
        """
        q_c = as_vector3(center, "center")
        v = as_direction(direction, "direction")
        vx, vy, vz = v.tolist()
        if vz > -1e-3:
            raise ParameterError(f"direction must point into the tissue (v_z < 0), got v = {[vx, vy, vz]}")
        if beam.amplitude <= self.cutoff:
            return q_c, v, None, None, None
        extremes = self._extremes()
        rows, cols = self._window(q_c, v, beam, extremes)
        if rows.start >= rows.stop or cols.start >= cols.stop:  # a support narrower than a cell between the nodes
            return q_c, v, None, None, None
        vertical = vx == 0.0 and vy == 0.0  # every node is lit and its own source
        old = np.ascontiguousarray(self._heights[rows, cols]) if old_heights or vertical else None
        if vertical:
            return q_c, v, (rows, cols), old, old
        carving, facing = _carving(self._kernel), None
        if carving.facing_floor is not None:  # compiled: the common case (nothing in shadow) in one call
            state, lit = carving.facing_floor(self._heights, rows.start, rows.stop, cols.start, cols.stop, v, self._dx,
                                              self._dy, extremes[1])
            if state == 0:
                return q_c, v, (rows, cols), old, lit
            facing = False if state == 1 else None
        lit = _lit_heights(self._heights, rows, cols, v, self._dx, self._dy, carving, extremes, facing)
        return q_c, v, (rows, cols), old, lit

    def _overcut_columns(self, gx: np.ndarray, gy: np.ndarray, top: np.ndarray, bottom: np.ndarray) -> np.ndarray:
        """Healthy length of each column [bottom, top] from the linear interpolant of phi, metres."""
        k = self.depth_samples
        z = bottom[:, None] + (top - bottom)[:, None] * self._fractions[None, :]
        points = np.column_stack((np.repeat(gx, k + 1), np.repeat(gy, k + 1), z.ravel()))
        phi = np.asarray(self.field.value(points), dtype=np.float64).reshape(-1, k + 1)
        a, b = phi[:, :-1], phi[:, 1:]
        # Healthy share of a sub-interval where phi is linear from a to b: 1 if both < 0, 0 if both >= 0,
        # else -min(a, b) / |a - b|; one expression covers all three cases.
        fraction = np.minimum(1.0, np.maximum(0.0, -np.minimum(a, b)) / np.maximum(np.abs(a - b), 1e-300))
        return (top - bottom) * fraction.sum(axis=1) / k

    def _compiled_field_arrays(self) -> tuple:
        """The field's arrays and the columns' sign table for :mod:`lasersim.overcut_kernel`, built on first use."""
        if self._field_arrays is None:
            from lasersim.field_kernel import field_arrays

            field = field_arrays(self.field)
            self._field_arrays = field, lazy_module("lasersim.overcut_kernel").column_signs(self.x, self.y, *field)
        return self._field_arrays

    def share_field_arrays(self, other: TissueState) -> bool:
        """Read ``other``'s compiled field arrays and column sign table instead of this state's own copies, if equal.

        N envs of one configuration sample N equal fields; sharing one copy keeps a batched step's field
        lookups in cache. Returns whether they were equal (and are now shared); results are unchanged.
        """
        if not (self._compiled_field and other._compiled_field):
            return False
        mine, theirs = self._compiled_field_arrays(), other._compiled_field_arrays()
        same = (np.array_equal(self.x, other.x) and np.array_equal(self.y, other.y)
                and all(np.array_equal(a, b) for a, b in zip(mine[0], theirs[0])))
        if same:
            self._field_arrays = theirs
        return same

    def predict_pulse(self, center, direction, beam: BeamProfile) -> PulseResult:
        """Return what one pulse would do to the current surface, without changing the state.

        Args:
            center: ablation centre q_c on the surface, world metres (3,).
            direction: beam direction v (3,), into the tissue (normalised here).
            beam: the pulse's crater profile.

        The result is valid for this state only: :meth:`commit` rejects it after any other
        commit or a reset.
        """
        (rows, cols), new = self.carve(center, direction, beam)
        if new.size == 0:
            return PulseResult(_NO_VOLUME, (rows, cols), _frozen(new), _frozen(new), self._generation)
        old = self._heights[rows, cols]
        cut = old - new
        if self._compiled_field:
            field, (k_pos, k_neg) = self._compiled_field_arrays()
            healthy = lazy_module("lasersim.overcut_kernel").overcut_depths(
                self.x[cols], self.y[rows], old, new, self._fractions, k_pos[rows, cols], k_neg[rows, cols], *field
            )
        else:
            changed = cut > 0.0
            gx, gy = np.meshgrid(self.x[cols], self.y[rows])
            healthy = np.zeros_like(cut)
            healthy[changed] = self._overcut_columns(gx[changed], gy[changed], old[changed], new[changed])
        removed = float(cut.sum()) * self.cell_area
        overcut = float(healthy.sum()) * self.cell_area
        volumes = PulseVolumes(removed, removed - overcut, overcut)
        return PulseResult(volumes, (rows, cols), _frozen(new), _frozen(healthy), self._generation)

    def commit(self, result: PulseResult) -> None:
        """Write a :meth:`predict_pulse` result into the state: heights, damage record, totals, pulse count.

        Raises:
            ParameterError: ``result`` was predicted on another state (before a commit or a reset).
        """
        if result.generation != self._generation:
            raise ParameterError("this pulse result was predicted on an earlier tissue state; predict it again")
        rows, cols = result.window
        if result.heights.size:
            self._heights[rows, cols] = result.heights
            self._row_top[rows] = self._heights[rows].max(axis=1)
            self._highest = _NO_HIGHEST  # a result may raise heights (made by hand, a profile cutting < 0)
            self._overcut_depth[rows, cols] += result.overcut_depth
        self.count_pulse(result.volumes, result.lowest, result.window)

    def count_pulse(self, volumes: PulseVolumes, lowest: float, window: tuple[slice, slice] | None = None) -> None:
        """The bookkeeping of a committed pulse whose window's arrays are written (:meth:`commit`, the batched env's
        kernels): the lowest node (``lowest``, m, the window's new minimum), the totals, the count and generation,
        and the written ``window`` (a pulse's, unchecked: unit-step slices with their bounds inside the grid; None: not
        known, anywhere)."""
        self._changed.widen(window)
        if lowest < np.inf:
            self._lowest = min(self._lowest, lowest)
            totals = self._totals  # PulseVolumes.__add__'s sums, without a PulseVolumes per pulse
            totals[0] += volumes.removed
            totals[1] += volumes.removed_target
            totals[2] += volumes.overcut
        self.n_pulses += 1
        self._generation += 1

    def apply_pulse(self, center, direction, beam: BeamProfile) -> PulseResult:
        """Carve one pulse into the surface (:meth:`predict_pulse`, then :meth:`commit`) and return its result.

        Every node it changes lies in the result's ``window`` (row slice, column slice), so a
        copy of the surface elsewhere only needs that window refreshed.
        """
        result = self.predict_pulse(center, direction, beam)
        self.commit(result)
        return result
