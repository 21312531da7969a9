r"""Signed Euclidean distance field on a regular voxel grid (paper section II.D).

:math:`\phi > 0` in the target region (tissue meant to go), :math:`\phi < 0` in
healthy tissue, :math:`\phi = 0` on the obstacle boundary; metres. Grid node
:math:`(i, j, k)` sits at ``origin + (i, j, k) * spacing``.

Inside the grid box, :math:`\phi` and :math:`\nabla\phi` are the value and the
*exact* gradient of the trilinear interpolant of the node values (piecewise
multilinear, continuous; the gradient jumps across cell faces, as the
interpolant's does).

Outside the grid box (the policy for points the scan did not cover): with
:math:`p_c` the point clamped to the box,

.. math::

    \phi(p) = \phi(p_c) - \lVert p - p_c \rVert .

A signed distance is 1-Lipschitz, so this is the largest value any distance
field consistent with the box's boundary values can take: tissue the scan did
not see is presumed healthy as fast as geometry allows, never more target-like
than the data proves. The value is continuous across the box faces and
:func:`SignedDistanceField.value_and_gradient` returns the exact gradient of
this extension (the interpolant's gradient with clamped axes removed, minus the
unit vector pointing away from the box), so planners are pushed back into the
scanned volume.

:meth:`SignedDistanceField.from_mask` uses the ``edt`` package (seung-lab), which earns its
place as a dependency by speed: one multi-threaded multi-label transform gives both sides'
distances in one pass, and the half-voxel offset is applied slab by slab, so a 256^3 mask
becomes a field 3 to 6 times faster than with ``scipy.ndimage.distance_transform_edt``
(single-threaded, one transform per side, the offset over the whole grid: ``transform="scipy"``,
the reference; ``lasersim bench sdf`` times both in one run). ``edt`` works in float32 on
squared distances in units of the smallest spacing, integers and so exact on isotropic grids
and for integer spacing ratios; the roots, the offset and the field are float64 (differences of
node values make the gradient, so they are not left in float32), and the two fields agree to
about 1e-17 m. Both are imported where the transform runs, so ``import lasersim`` stays light.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from functools import partial

import numpy as np

from lasersim.errors import DegenerateDataError, ParameterError, ShapeError
from lasersim.validation import as_array, as_points, as_vector3

_CHUNK = 1 << 14  # points per block: keeps the temporaries in cache
_SLAB = 1 << 18  # voxels per slab of the mask-to-field pass (whole planes): its temporaries stay in cache


def _as_spacing(spacing) -> np.ndarray:
    """Return a finite (3,) spacing with every entry > 0 (a scalar means isotropic)."""
    array = as_vector3([spacing] * 3 if np.ndim(spacing) == 0 else spacing, "spacing")
    if (array <= 0.0).any():
        raise ParameterError(f"spacing must be > 0 along every axis, got {array.tolist()}")
    return array.copy()


def node_axes(lower, upper, spacing) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """The nodes of :meth:`SignedDistanceField.from_function`'s grid: (lower (3,), spacing (3,), the three axes).

    Each axis runs from ``lower`` in steps of ``spacing`` up to the last node not beyond ``upper`` plus half a step.

    Raises:
        ShapeError, NonFiniteError: ``lower``, ``upper`` or ``spacing`` not finite (3,) vectors (``spacing`` may be
            a scalar).
        ParameterError: a spacing not > 0, ``upper`` not above ``lower`` on every axis, or a spacing leaving fewer
            than 2 nodes on one.
    """
    low = as_vector3(lower, "lower")
    high = as_vector3(upper, "upper")
    step = _as_spacing(spacing)
    if (high <= low).any():
        raise ParameterError(f"upper must exceed lower on every axis, got {low.tolist()} and {high.tolist()}")
    counts = np.floor((high - low) / step + 0.5).astype(np.intp) + 1
    if counts.min() < 2:
        raise ParameterError(f"spacing {step.tolist()} leaves fewer than 2 nodes along an axis")
    return low, step, [low[k] + step[k] * np.arange(counts[k]) for k in range(3)]


TRANSFORMS = ("edt", "scipy")
"""Transforms :meth:`SignedDistanceField.from_mask` can use: ``edt`` (default), ``scipy`` (the reference)."""


def _distance_to_other(selected: np.ndarray, spacing: np.ndarray) -> np.ndarray:
    """Return, for each True voxel, the Euclidean distance (metres) to the nearest False voxel centre (0 elsewhere).

    ``scipy.ndimage.distance_transform_edt``, float64: the reference transform. Only the bounding
    box of the True voxels padded by one voxel is transformed: the nearest False voxel of a True
    one always lies in it (a False voxel further out could step towards the box and stay False).
    """
    from scipy import ndimage  # lazily, as fitting imports scipy.optimize

    box = []
    for axis in range(3):
        hit = np.flatnonzero(selected.any(axis=tuple(k for k in range(3) if k != axis)))
        box.append(slice(max(int(hit[0]) - 1, 0), int(hit[-1]) + 2))
    box = tuple(box)
    distance = np.zeros(selected.shape)
    distance[box] = ndimage.distance_transform_edt(selected[box], sampling=spacing)
    return distance


def _half_voxel(raw: np.ndarray, spacing: np.ndarray) -> np.ndarray | float:
    r"""Return half a voxel along the direction of :math:`\nabla` ``raw``, metres (a scalar on an isotropic grid).

    The voxel is taken as the ellipsoid inscribed in its box (semi-axes :math:`h_k/2`); its
    radius along the unit vector :math:`u` is :math:`\tfrac12 (\sum_k u_k^2 / h_k^2)^{-1/2}`:
    :math:`h_k/2` along axis k, :math:`h/2` in every direction when isotropic. :math:`u` is the
    direction of the central-difference gradient of ``raw``; where that gradient vanishes,
    :math:`h_\text{min}/2`.
    """
    if (spacing == spacing[0]).all():
        return 0.5 * float(spacing[0])
    length = np.zeros(raw.shape)  # sum_k g_k^2
    weighted = np.zeros(raw.shape)  # sum_k g_k^2 / h_k^2
    for axis in range(3):
        slope = np.gradient(raw, axis=axis)  # per node index; g_k = slope / h_k
        slope *= slope
        slope *= float(spacing[axis] ** -2)
        length += slope
        slope *= float(spacing[axis] ** -2)
        weighted += slope
    np.divide(length, weighted, out=length, where=weighted > 0.0)  # 0 where the gradient vanishes
    half = np.sqrt(length, out=length)
    half *= 0.5
    return np.maximum(half, 0.5 * float(spacing.min()), out=half)  # the radius is never below h_min / 2


def _reference_field(mask: np.ndarray, spacing: np.ndarray) -> np.ndarray:
    """phi at every node the straightforward way: scipy's transform per side, :func:`_half_voxel` on the whole grid."""
    with ThreadPoolExecutor(max_workers=2) as pool:  # one thread per side, the GIL released
        inside, outside = pool.map(partial(_distance_to_other, spacing=spacing), (mask, ~mask))
    inside -= outside  # = d_in in the target, -d_out in healthy tissue
    half = _half_voxel(inside, spacing)
    np.subtract(inside, half, out=inside, where=mask)
    np.add(inside, half, out=inside, where=~mask)
    return inside


def _doubled_difference(values: np.ndarray, axis: int, out: np.ndarray) -> None:
    """Write twice ``np.gradient(values, axis=axis)`` into ``out``: f[i+1] - f[i-1], 2 (f[1] - f[0]) at the ends."""

    def part(start, stop):
        return (slice(None),) * axis + (slice(start, stop),)

    np.subtract(values[part(2, None)], values[part(None, -2)], out=out[part(1, -1)])
    np.subtract(values[part(1, 2)], values[part(0, 1)], out=out[part(0, 1)])
    np.subtract(values[part(-1, None)], values[part(-2, -1)], out=out[part(-1, None)])
    out[part(0, 1)] *= 2.0
    out[part(-1, None)] *= 2.0


def _fill_slab(squared: np.ndarray, mask: np.ndarray, field: np.ndarray, spacing: np.ndarray, rows: slice) -> None:
    r"""Write phi into ``field[rows]`` (whole planes along axis 0) from squared distances in units of :math:`h_\text{min}^2`.

    :func:`_half_voxel`'s operations, element for element (so the same bits), on one slab whose
    temporaries stay in cache; axis 0's central differences read the planes either side of the
    slab. The slopes are twice :func:`_half_voxel`'s, which scales both sums by 4 exactly and
    leaves their ratio unchanged. On an isotropic grid :math:`r = h / 2` and no difference is taken.
    """
    unit = float(spacing.min())
    out = field[rows]
    if (spacing == unit).all():
        np.sqrt(squared[rows], out=out, dtype=np.float64)
        out *= unit
        out -= 0.5 * unit
        np.negative(out, out=out, where=~mask[rows])
        return
    ghosts = slice(max(rows.start - 1, 0), min(rows.stop + 1, len(field)))
    raw = np.sqrt(squared[ghosts], dtype=np.float64)
    raw *= unit
    np.negative(raw, out=raw, where=~mask[ghosts])  # d_in in the target, -d_out in healthy tissue
    inner = slice(rows.start - ghosts.start, rows.stop - ghosts.start)
    core = raw[inner]
    buffer = np.empty(raw.shape)
    slope = buffer[inner]
    _doubled_difference(raw, 0, buffer)  # a ghost plane's own entries are not used
    slope *= slope
    length = np.multiply(slope, float(spacing[0] ** -2))  # 0 + x: the first term as it stands
    weighted = length * float(spacing[0] ** -2)
    for axis in (1, 2):
        _doubled_difference(core, axis, slope)
        slope *= slope
        slope *= float(spacing[axis] ** -2)
        length += slope
        slope *= float(spacing[axis] ** -2)
        weighted += slope
    with np.errstate(invalid="ignore"):
        half = np.divide(length, weighted, out=length)  # 0 / 0 = NaN where the gradient vanishes
    np.sqrt(half, out=half)
    half *= 0.5
    np.fmax(half, 0.5 * unit, out=half)  # NaN -> h_min / 2; the radius is never below it
    np.copysign(half, core, out=half)  # |raw| >= h_min: its sign is the side
    np.subtract(core, half, out=out)


def _edt_field(mask: np.ndarray, spacing: np.ndarray) -> np.ndarray:
    """phi at every node with the ``edt`` package: one multi-label transform, then :func:`_fill_slab` per slab.

    Labelled 1 (healthy) and 2 (target), the grid gets from edt's multi-label transform, in one
    multi-threaded pass, every voxel's squared distance to the nearest voxel of the other label:
    :math:`d_\text{in}^2` in the target, :math:`d_\text{out}^2` in healthy tissue. The slabs are
    filled by a thread pool (numpy releases the GIL). Squares are float32 in units of the
    smallest spacing: integers, so exact, on isotropic grids and for integer spacing ratios while
    below 2^24 (a grid diagonal under 4096 smallest spacings); else rounded to 6e-8 relative.
    Everything after is float64.
    """
    import edt  # lazily, like scipy.ndimage: keeps ``import lasersim`` light

    labels = np.ascontiguousarray(mask, dtype=np.uint8)
    labels += 1
    workers = os.cpu_count() or 1
    squared = edt.edtsq(labels, anisotropy=tuple(spacing / spacing.min()), parallel=workers)
    field = np.empty(mask.shape)
    planes = max(1, _SLAB // (mask.shape[1] * mask.shape[2]))
    slabs = [slice(start, min(start + planes, len(field))) for start in range(0, len(field), planes)]
    with ThreadPoolExecutor(max_workers=workers) as pool:
        list(pool.map(partial(_fill_slab, squared, mask, field, spacing), slabs))  # list(): re-raises
    return field


class SignedDistanceField:
    """Trilinearly interpolated signed distance on a regular grid.

    Args:
        values: (nx, ny, nz) signed distances at the grid nodes, metres, every
            axis at least 2 nodes long.
        origin: (3,) position of node (0, 0, 0), metres.
        spacing: (3,) node spacing along x, y, z (or one number), metres, > 0.
    """

    def __init__(self, values, origin, spacing) -> None:
        grid = as_array(values, "values", (None, None, None))
        if min(grid.shape) < 2:
            raise ShapeError(f"values needs at least 2 nodes along every axis, got {grid.shape}")
        self._adopt(np.array(grid, order="C"), origin, spacing)  # an own copy: the caller's stays writable, unshared

    def _adopt(self, values: np.ndarray, origin, spacing) -> None:
        """Take ``values`` (C-ordered finite float64, at least 2 nodes per axis, held by no one else) as the nodes."""
        self._values = values
        self._values.setflags(write=False)
        self._origin = as_vector3(origin, "origin").copy()
        self._spacing = _as_spacing(spacing)
        self._shape = np.array(values.shape, dtype=np.intp)
        self._inv_spacing = 1.0 / self._spacing
        self._last = (self._shape - 1).astype(np.float64)
        nx, ny, nz = values.shape
        self._strides = np.array([ny * nz, nz, 1], dtype=np.intp)
        # flat offsets of the 8 cell corners, bit order (dx, dy, dz) -> 4 dx + 2 dy + dz
        self._corners = np.array(
            [dx * ny * nz + dy * nz + dz for dx in (0, 1) for dy in (0, 1) for dz in (0, 1)], dtype=np.intp
        )
        self._flat = self._values.ravel()

    @property
    def values(self) -> np.ndarray:
        """Node values (nx, ny, nz), metres (read-only)."""
        return self._values

    @property
    def origin(self) -> np.ndarray:
        """Position of node (0, 0, 0), metres."""
        return self._origin.copy()

    @property
    def spacing(self) -> np.ndarray:
        """Node spacing along x, y, z, metres."""
        return self._spacing.copy()

    @property
    def upper(self) -> np.ndarray:
        """Position of the last node, the box's upper corner, metres."""
        return self._origin + self._spacing * self._last

    def value(self, points) -> np.ndarray:
        """Return phi at ``points`` (N, 3), metres, (N,)."""
        return self._evaluate(as_points(points), gradient=False)[0]

    def value_and_gradient(self, points) -> tuple[np.ndarray, np.ndarray]:
        """Return phi (N,) and its exact gradient (N, 3) at ``points`` (N, 3).

        The gradient is the transposed view of a row-major (3, N) array (column-major (N, 3)).
        """
        value, grad = self._evaluate(as_points(points), gradient=True)
        return value, grad

    def _evaluate(self, points: np.ndarray, gradient: bool) -> tuple[np.ndarray, np.ndarray | None]:
        n = len(points)
        value = np.empty(n)
        rows = np.empty((3, n)) if gradient else None  # gradient as rows: contiguous writes, returned as (n, 3)
        for start in range(0, n, _CHUNK):
            block = slice(start, start + _CHUNK)
            self._evaluate_block(points[block], value[block], None if rows is None else rows[:, block])
        return value, None if rows is None else rows.T

    def _evaluate_block(self, points: np.ndarray, value: np.ndarray, grad: np.ndarray | None) -> None:
        """Fill ``value`` (n,) and, unless None, ``grad`` (3, n) for one block of points (n, 3)."""
        # coordinates as rows (3, n): row-wise arithmetic is several times faster than on (n, 3)
        index = np.array(points.T, order="C")  # always a copy: the caller's points are never written
        index -= self._origin[:, None]
        index *= self._inv_spacing[:, None]  # fractional node index
        clamped = np.minimum(np.maximum(index, 0.0), self._last[:, None])  # np.clip's wrapper costs more
        cell = np.minimum(clamped.astype(np.intp), self._shape[:, None] - 2)
        tx, ty, tz = clamped - cell
        base = cell[0] * self._strides[0]
        base += cell[1] * self._strides[1]
        base += cell[2]
        corner = np.take(self._flat, base + self._corners[:, None])  # (8, n)
        low, high = corner[0::2], corner[1::2]  # dz = 0, 1; rows (dx, dy) = 00, 01, 10, 11
        step_z = high - low
        along_z = low + tz * step_z
        step_y = along_z[1::2] - along_z[0::2]
        along_y = along_z[0::2] + ty * step_y  # rows dx = 0, 1
        step_x = along_y[1] - along_y[0]
        np.add(along_y[0], tx * step_x, out=value)
        outside = None
        if (index != clamped).any():
            outside = np.flatnonzero((index != clamped).any(axis=0))
            offset = ((index[:, outside] - clamped[:, outside]) * self._spacing[:, None]).T  # p - p_c, metres
            distance = np.sqrt(np.einsum("ij,ij->i", offset, offset))
            value[outside] -= distance
        if grad is None:
            return
        np.multiply(step_x, self._inv_spacing[0], out=grad[0])
        np.add(step_y[0], tx * (step_y[1] - step_y[0]), out=grad[1])
        grad[1] *= self._inv_spacing[1]
        dz_y = step_z[0::2] + ty * (step_z[1::2] - step_z[0::2])
        np.add(dz_y[0], tx * (dz_y[1] - dz_y[0]), out=grad[2])
        grad[2] *= self._inv_spacing[2]
        if outside is not None:
            inner = grad[:, outside].T
            inner[offset != 0.0] = 0.0  # along clamped axes the clamped point does not move
            grad[:, outside] = (inner - offset / distance[:, None]).T

    @classmethod
    def from_mask(cls, mask, spacing, origin=(0.0, 0.0, 0.0), *, transform: str = "edt") -> SignedDistanceField:
        r"""Build phi from a voxel mask of the target region (True = target), as a CT or OCT scan gives.

        Voxel centres are the grid nodes. With :math:`d_\text{in}` the Euclidean
        distance (anisotropic ``spacing``) from a target voxel centre to the nearest
        healthy one, and :math:`d_\text{out}` the converse, the boundary is put half a
        voxel from either centre: :math:`\phi = d_\text{in} - r` in the target,
        :math:`-(d_\text{out} - r)` in healthy tissue, where :math:`r` is the radius of
        the voxel's inscribed ellipsoid (semi-axes :math:`h_k / 2`) along the direction
        of :math:`\nabla(d_\text{in} - d_\text{out})` (:func:`_half_voxel`): :math:`h/2`
        on an isotropic grid, :math:`h_k/2` across a plane normal to axis k. So a
        grid-aligned plane along any axis is exact at the nodes, also on an
        anisotropic grid; other surfaces are within about a voxel diagonal.

        Args:
            mask: (nx, ny, nz) bool, True = target, at least 2 voxels per axis.
            spacing: (3,) voxel spacing along x, y, z (or one number), metres, > 0.
            origin: (3,) centre of voxel (0, 0, 0), metres.
            transform: ``"edt"`` (the ``edt`` package's multi-threaded transform, the offset
                slab by slab: the default) or ``"scipy"`` (``scipy.ndimage.distance_transform_edt``,
                float64, one thread per side, :func:`_half_voxel` on the whole grid: the reference
                of ``lasersim bench sdf``). Both give the same field to float64 rounding for integer
                spacing ratios (else to the float32 rounding of edt's squares, 6e-8 relative).

        Raises:
            ShapeError: ``mask`` is not a 3D bool array of at least 2 voxels per axis, or ``origin`` not (3,).
            DegenerateDataError: the mask is all target or all healthy (no boundary).
            ParameterError: a non-positive spacing or an unknown ``transform``.
            NonFiniteError: a NaN or infinite spacing or origin.
        """
        array = np.asarray(mask)
        if array.ndim != 3 or min(array.shape) < 2:
            raise ShapeError(f"mask must be 3D with at least 2 voxels per axis, got shape {array.shape}")
        if array.dtype != np.bool_:
            raise ShapeError(f"mask must be boolean, got dtype {array.dtype}")
        if transform not in TRANSFORMS:
            raise ParameterError(f"transform must be one of {list(TRANSFORMS)}, got {transform!r}")
        step = _as_spacing(spacing)
        place = as_vector3(origin, "origin")
        count = int(np.count_nonzero(array))
        if count == 0:
            raise DegenerateDataError("mask has no target voxel: every voxel is healthy, there is no boundary")
        if count == array.size:
            raise DegenerateDataError("mask has no healthy voxel: every voxel is target, there is no boundary")
        build = _edt_field if transform == "edt" else _reference_field
        field = cls.__new__(cls)
        field._adopt(build(array, step), place, step)  # finite by construction, and new: no check, no copy
        return field

    @classmethod
    def from_function(
        cls, function: Callable[[np.ndarray], np.ndarray], lower, upper, spacing
    ) -> SignedDistanceField:
        """Sample an analytic signed distance ``function(points (M, 3)) -> (M,)`` on a grid.

        Nodes run from ``lower`` in steps of ``spacing`` up to the last node not
        beyond ``upper`` plus half a step (so ``upper`` is reached when it lies on the lattice).
        """
        low, step, axes = node_axes(lower, upper, spacing)
        nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        sampled = as_array(function(nodes), "function(points)", (len(nodes),))
        return cls(sampled.reshape(tuple(len(axis) for axis in axes)), low, step)
