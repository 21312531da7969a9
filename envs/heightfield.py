r"""Heights in world metres <-> MuJoCo's normalised ``model.hfield_data``.

MuJoCo stores a heightfield as ``nrow * ncol`` float32 values in ``[0, 1]``; the
elevation of node ``(row, col)`` above the frame of the geom showing it is
``hfield_data[row * ncol + col] * size[2]``, with ``size = model.hfield_size[id]``.
Node ``(row, col)`` lies at local ``x = -size[0] + 2 size[0] col / (ncol - 1)`` and
``y = -size[1] + 2 size[1] row / (nrow - 1)``: row index = y, column index = x, as in
:class:`lasersim.tissue.TissueState`. The compiler rescales user data to ``[0, 1]``,
so the real surface is written after compilation, here.

For a heightfield geom at world height :math:`z_g` (an unrotated geom of the world
body), a world height :math:`h` is stored as :math:`(h - z_g) / s_2`.

Physics and rays (``mj_ray``) see a write at once; a renderer does not until
:func:`upload_heightfield` runs in its GL context.

Visual twin. A heightfield ``name`` may have a coarser twin ``name + "_visual"``
of the same size and placement with ``(nrow - 1) / (nrow_v - 1)`` and
``(ncol - 1) / (ncol_v - 1)`` integer strides: :func:`write_heights` keeps it equal to
every stride-th node of the field, and :func:`upload_heightfield` uploads the twin
(what is drawn) instead of the field.

Work patch. A heightfield ``name + "_work"`` of the same spacing and elevation scale,
placed over a block of the field's nodes (rows ``r0 .. r1``, columns ``c0 .. c1``, whose
corners are twin nodes), draws that block at the full resolution: :func:`write_heights`
keeps it equal to the field's nodes there, and keeps the twin's nodes strictly inside
the block at the floor (elevation 0), so that the coarse surface ducks under the fine one
(its slopes down from the block's edge lie within the block, below the fine surface
unless a cut reaches the edge). :func:`work_patch` finds the block from the geoms' placement.
"""

from __future__ import annotations

import mujoco
import numpy as np

from lasersim.errors import ParameterError, ShapeError
from lasersim.grid_window import unit_window
from lasersim.validation import as_array


_IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])
_HFIELD = int(mujoco.mjtGeom.mjGEOM_HFIELD)


def hfield_geom(model: mujoco.MjModel, hfield_id: int) -> int:
    """Id of the one world-body, unrotated geom that shows heightfield ``hfield_id``.

    Raises:
        ParameterError: No such heightfield, or not exactly one such geom.
    """
    if not 0 <= hfield_id < model.nhfield:
        raise ParameterError(f"hfield_id {hfield_id} out of range (model has {model.nhfield})")
    is_hfield = model.geom_type == _HFIELD
    geoms = np.flatnonzero(is_hfield & (model.geom_dataid == hfield_id))
    if geoms.size != 1:
        raise ParameterError(f"heightfield {hfield_id} is shown by {geoms.size} geoms, expected 1")
    geom_id = int(geoms[0])
    if model.geom_bodyid[geom_id] != 0 or np.abs(model.geom_quat[geom_id] - _IDENTITY).max() > 1e-8:
        raise ParameterError("the heightfield geom must be an unrotated geom of the world body")
    return geom_id


def _frame_and_scale(model: mujoco.MjModel, hfield_id: int, geom_id: int | None = None) -> tuple[float, float]:
    geom_id = hfield_geom(model, hfield_id) if geom_id is None else geom_id
    return float(model.geom_pos[geom_id, 2]), float(model.hfield_size[hfield_id, 2])


def visual_twin(model: mujoco.MjModel, hfield_id: int) -> int | None:
    """Id of the visual twin of heightfield ``hfield_id``, or ``None`` (module docstring)."""
    twin = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_HFIELD, f"{model.hfield(hfield_id).name}_visual")
    return None if twin < 0 else int(twin)


def _strides(model: mujoco.MjModel, hfield_id: int, twin: int) -> tuple[int, int]:
    strides = []
    for counts in (model.hfield_nrow, model.hfield_ncol):
        fine, coarse = int(counts[hfield_id]) - 1, int(counts[twin]) - 1
        if fine % coarse:
            raise ParameterError(f"visual twin {twin} does not subsample heightfield {hfield_id}")
        strides.append(fine // coarse)
    return strides[0], strides[1]


def _block(model: mujoco.MjModel, hfield_id: int) -> np.ndarray:
    nrow, ncol = int(model.hfield_nrow[hfield_id]), int(model.hfield_ncol[hfield_id])
    start = int(model.hfield_adr[hfield_id])
    return model.hfield_data[start : start + nrow * ncol].reshape(nrow, ncol)


def work_patch(model: mujoco.MjModel, hfield_id: int) -> tuple[int, slice, slice] | None:
    r"""The work patch of heightfield ``hfield_id``: (its id, field rows, field columns), or ``None``.

    The block's first node is found from the geoms: column :math:`c_0 = (x_w - s_{w,0} - x_f
    + s_{f,0}) / \Delta x` with the geoms' x positions, the half sizes and the field's
    spacing :math:`\Delta x = 2 s_{f,0} / (n_{col} - 1)` (rows alike, along y).

    Raises:
        ParameterError: a patch whose spacing, elevation scale or placement does not match
            nodes of the field.
    """
    patch = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_HFIELD, f"{model.hfield(hfield_id).name}_work")
    if patch < 0:
        return None
    field_geom, patch_geom = hfield_geom(model, hfield_id), hfield_geom(model, patch)
    spans = []
    for axis, counts in ((1, model.hfield_nrow), (0, model.hfield_ncol)):
        step = 2 * model.hfield_size[hfield_id, axis] / (counts[hfield_id] - 1)
        patch_step = 2 * model.hfield_size[patch, axis] / (counts[patch] - 1)
        low = model.geom_pos[patch_geom, axis] - model.hfield_size[patch, axis]
        start = (low - model.geom_pos[field_geom, axis] + model.hfield_size[hfield_id, axis]) / step
        first = int(round(start))
        if abs(patch_step - step) > 1e-9 * step or abs(start - first) > 1e-6 or first < 0:
            raise ParameterError(f"work patch {patch} does not lie on nodes of heightfield {hfield_id}")
        spans.append(slice(first, first + int(counts[patch])))
    if spans[0].stop > model.hfield_nrow[hfield_id] or spans[1].stop > model.hfield_ncol[hfield_id]:
        raise ParameterError(f"work patch {patch} reaches beyond heightfield {hfield_id}")
    if _frame_and_scale(model, patch, patch_geom) != _frame_and_scale(model, hfield_id, field_geom):
        raise ParameterError(f"work patch {patch} must have the elevation frame and scale of heightfield {hfield_id}")
    return int(patch), spans[0], spans[1]


class HeightfieldWriter:
    """Writes world heights into one heightfield, its visual twin and its work patch (module docstring).

    The geom, the elevation frame and scale, the twin's strides and the work patch are looked up
    and checked once, here; :meth:`write` then only converts and checks the written window. The
    geom's placement is read here: a model edited afterwards needs a new writer.

    Args:
        model: Compiled model.
        hfield_id: Heightfield to overwrite.

    Raises:
        ParameterError: no such heightfield, not exactly one world-body geom showing it, or a twin
            or work patch that does not match it.
    """

    def __init__(self, model: mujoco.MjModel, hfield_id: int) -> None:
        self._z_frame, self._scale = _frame_and_scale(model, hfield_id)
        self._tolerance = 1e-9 / self._scale  # write_window's slack on the normalised range [0, 1]: 1 nm
        self._block = _block(model, hfield_id)
        none = np.zeros((0, 0), np.float32)  # the kernel's "no twin", "no patch"
        self._twin = (none, 1, 1)
        twin = visual_twin(model, hfield_id)
        if twin is not None:
            if not np.array_equal(model.hfield_size[twin], model.hfield_size[hfield_id]):
                raise ParameterError(f"visual twin {twin} must have the size of heightfield {hfield_id}")
            self._twin = (_block(model, twin), *_strides(model, hfield_id, twin))
        patch = work_patch(model, hfield_id)
        self._patch = (none, 0, 0) if patch is None else (_block(model, patch[0]), patch[1].start, patch[2].start)

    @property
    def shape(self) -> tuple[int, int]:
        """(nrow, ncol) of the heightfield."""
        return self._block.shape

    def write(self, heights_m: np.ndarray, window: tuple[slice, slice] | None = None) -> None:
        """Write ``heights_m`` (nrow, ncol) float64 world z, m, in ``window`` (as :func:`write_heights`; None: all).

        Only the window's values are checked (finite, inside the elevation range): the rest of
        the grid is not read.

        Raises:
            ShapeError: wrong grid shape. ParameterError: a non-unit window step, or a height in
                the window outside the elevation range (or not finite).
        """
        block = self._block
        if np.shape(heights_m) != block.shape:
            raise ShapeError(f"heights_m must have shape {block.shape}, got {np.shape(heights_m)}")
        rows, cols = unit_window((slice(None), slice(None)) if window is None else window, block.shape)
        heights = heights_m[rows, cols]
        if heights.size == 0:
            return  # an empty window (e.g. a pulse too weak to cut)
        from lasersim.envs.heightfield_kernel import write_window

        if not write_window(block, heights_m, rows.start, cols.start, rows.stop - rows.start,
                            cols.stop - cols.start, self._z_frame, self._scale, self._tolerance, *self._twin,
                            *self._patch):
            raise self._range_error(heights)

    def check(self, heights_m: np.ndarray) -> None:
        """Check that :meth:`write` would take the heights ``heights_m`` (a window's, (rows, cols) world z, m), writing
        nothing: a pulse is refused before its commit.

        Raises:
            ParameterError: a height outside the elevation range (or not finite).
        """
        from lasersim.envs.heightfield_kernel import in_range

        heights = np.ascontiguousarray(heights_m, dtype=np.float64)
        if heights.size and not in_range(heights, self._z_frame, self._scale, self._tolerance):
            raise self._range_error(heights)

    def range_message(self) -> str:
        """What a refused height must satisfy (the message of the writer's ParameterError)."""
        return f"heights must lie in [{self._z_frame}, {self._z_frame + self._scale}] m (the heightfield's range)"

    def _range_error(self, heights: np.ndarray) -> ParameterError:
        return ParameterError(f"{self.range_message()}, got [{heights.min()}, {heights.max()}]")


def write_heights(
    model: mujoco.MjModel, hfield_id: int, heights_m, window: tuple[slice, slice] | None = None
) -> None:
    """Write world heights into ``model.hfield_data`` (in place, float32).

    One write of a :class:`HeightfieldWriter` (which a caller writing often keeps instead).

    Args:
        model: Compiled model.
        hfield_id: Heightfield to overwrite.
        heights_m: (nrow, ncol) world z of the surface nodes, m; each within
            ``[z_g, z_g + size[2]]`` (the heightfield's elevation range).
        window: (row slice, column slice) of unit-step slices: only these nodes (and the
            twin's nodes among them) are written, e.g. the window a pulse changed; None: all.

    Raises:
        ShapeError: Wrong grid shape. NonFiniteError: NaN or infinity.
        ParameterError: A height outside the elevation range (cut deeper than the
            heightfield can hold, or above its top).
    """
    writer = HeightfieldWriter(model, hfield_id)
    writer.write(as_array(heights_m, "heights_m", writer.shape), window)


def node_texrepeat(shape: tuple[int, int]) -> tuple[float, float]:
    r"""The ``texrepeat`` that centres texel (i, j) of a (rows, cols) heightfield texture on node (rows - 1 - i, j).

    MuJoCo maps local :math:`x \in [-s_0, s_0]` of a heightfield geom to the texture coordinate
    :math:`u = \tfrac{1}{2} t_0 x / s_0 - \tfrac{1}{2}` (texture-space, repeating; :math:`t_0` the
    material's texrepeat), so with :math:`t_0 = 1` the texture's ``cols`` texels span the field's
    ``cols - 1`` cells and texel centres drift from the nodes (half a cell at either edge).
    :math:`t_0 = (n - 1)/n` puts node :math:`j` (:math:`x_j = -s_0 + 2 s_0 j/(n - 1)`) at
    :math:`u = -1 + (j + \tfrac{1}{2})/n`, the centre of texel :math:`j`; along y (texture rows, which
    run from the +y edge) alike. With nearest-texel sampling each node then shows its own colour
    over the half cells around it.
    """
    rows, cols = (int(n) for n in shape)
    return (cols - 1) / cols, (rows - 1) / rows


def read_heights(model: mujoco.MjModel, hfield_id: int) -> np.ndarray:
    """World heights (nrow, ncol) of heightfield ``hfield_id`` as the physics sees them, m."""
    z_frame, scale = _frame_and_scale(model, hfield_id)
    return z_frame + scale * _block(model, hfield_id).astype(np.float64)


def upload_heightfield(
    model: mujoco.MjModel, context: mujoco.MjrContext, hfield_id: int, *, patch: bool = True
) -> None:
    """Send ``model.hfield_data`` of ``hfield_id`` (or of its visual twin, and its work patch) to a GL context.

    The context must be current (a :class:`mujoco.Renderer` makes its own current
    when created; :class:`lasersim.envs.rendering.OffscreenRenderer` does it for you).
    ``patch=False`` leaves the work patch out (a renderer that draws it in tiles sends it itself).
    """
    if not isinstance(context, mujoco.MjrContext):
        raise ParameterError(f"context must be a mujoco.MjrContext, got {type(context).__name__}")
    if not 0 <= hfield_id < model.nhfield:
        raise ParameterError(f"hfield_id {hfield_id} out of range (model has {model.nhfield})")
    twin = visual_twin(model, hfield_id)
    mujoco.mjr_uploadHField(model, context, hfield_id if twin is None else twin)
    work = work_patch(model, hfield_id) if patch else None
    if work is not None:
        mujoco.mjr_uploadHField(model, context, work[0])
