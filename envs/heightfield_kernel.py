"""The heightfield write-back compiled with numba: a window of world heights into MuJoCo's normalised blocks.

:func:`write_window` is :class:`lasersim.envs.heightfield.HeightfieldWriter`'s work in one call:
the window's heights :math:`h` become :math:`(h - z_g) / s_2` clipped to [0, 1] and stored as
float32 (:func:`normalised`: numpy's operations, in float64, then the same round-to-nearest cast), after a first
pass that checks the range (:func:`in_range`: a rejected write changes nothing; the window's lowest and highest
heights decide it, the normalisation being monotonic); then :func:`show_window`: the visual twin's nodes in the
window are copied from the field, the field's nodes in the work patch are copied into it, and the
twin's nodes inside the patch are put back at the floor (the module docstring of
:mod:`lasersim.envs.heightfield`). A caller that knows the range holds (the batched pulse,
:mod:`~lasersim.envs.pulse_batch_kernel`, which checked the lowest new node of heights that only fell) stores with
:func:`normalised` in its own pass and calls :func:`show_window`. No window-sized temporaries, no slice objects.
Compiled on first use and cached on disk (``cache=True``); the writer imports this module (and numba) on its
first write.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, inline="always")
def normalised(height: float, z_frame: float, scale: float) -> float:
    """The heightfield's value of world height ``height``, m: :math:`(h - z_g) / s_2` clipped to [0, 1]."""
    return min(max((height - z_frame) / scale, 0.0), 1.0)


@numba.njit(cache=True, inline="always")
def holds(height: float, z_frame: float, scale: float, tolerance: float) -> bool:
    """Whether the heightfield holds world height ``height``, m: :math:`(h - z_g) / s_2` in ``[-tolerance,
    1 + tolerance]`` (False for NaN)."""
    level = (height - z_frame) / scale
    return level >= -tolerance and level <= 1.0 + tolerance


@numba.njit(cache=True)
def in_range(heights: np.ndarray, z_frame: float, scale: float, tolerance: float) -> bool:
    """Whether every height of the non-empty ``heights`` is finite and normalises into ``[-tolerance, 1 + tolerance]``.

    :math:`(h - z_g) / s_2` is monotonic in :math:`h` (correctly rounded steps): the lowest and highest decide,
    found with four running minima and maxima over the columns j mod 4 (one waits on each comparison in turn;
    which of equal values, such as signed zeros, is kept does not change the answer).
    """
    rows, cols = heights.shape
    low0 = low1 = low2 = low3 = high0 = high1 = high2 = high3 = heights[0, 0]
    no_nan = True
    whole = cols - cols % 4
    for i in range(rows):
        line = heights[i]
        for j in range(0, whole, 4):
            v0, v1, v2, v3 = line[j], line[j + 1], line[j + 2], line[j + 3]
            no_nan &= (v0 == v0) & (v1 == v1) & (v2 == v2) & (v3 == v3)
            low0, high0 = v0 if v0 < low0 else low0, v0 if v0 > high0 else high0
            low1, high1 = v1 if v1 < low1 else low1, v1 if v1 > high1 else high1
            low2, high2 = v2 if v2 < low2 else low2, v2 if v2 > high2 else high2
            low3, high3 = v3 if v3 < low3 else low3, v3 if v3 > high3 else high3
        for j in range(whole, cols):
            value = line[j]
            no_nan &= value == value
            low0, high0 = value if value < low0 else low0, value if value > high0 else high0
    for value in (low0, low1, low2, low3, high0, high1, high2, high3):
        if not (no_nan and holds(value, z_frame, scale, tolerance)):
            return False
    return True


@numba.njit(cache=True)
def show_window(block: np.ndarray, row: int, col: int, rows: int, cols: int, twin: np.ndarray, row_stride: int,
                col_stride: int, patch: np.ndarray, patch_row: int, patch_col: int) -> None:
    """Copy the written ``block[row:row + rows, col:col + cols]`` into the twin and the patch (:func:`write_window`)."""
    stop_row, stop_col = row + rows, col + cols
    # twin node (i, j) shows field node (i * row_stride, j * col_stride): those inside the window
    twin_rows = (-(-row // row_stride), -(-stop_row // row_stride))
    twin_cols = (-(-col // col_stride), -(-stop_col // col_stride))
    if twin.size:
        for i in range(twin_rows[0], twin_rows[1]):
            for j in range(twin_cols[0], twin_cols[1]):
                twin[i, j] = block[i * row_stride, j * col_stride]
    if patch.size:
        prows, pcols = patch.shape
        for i in range(max(row, patch_row), min(stop_row, patch_row + prows)):
            for j in range(max(col, patch_col), min(stop_col, patch_col + pcols)):
                patch[i - patch_row, j - patch_col] = block[i, j]
        if twin.size:  # the hole again where the window rewrote twin nodes strictly inside the patch
            hole_rows = (patch_row // row_stride + 1, -(-(patch_row + prows - 1) // row_stride))
            hole_cols = (patch_col // col_stride + 1, -(-(patch_col + pcols - 1) // col_stride))
            for i in range(max(hole_rows[0], twin_rows[0]), min(hole_rows[1], twin_rows[1])):
                for j in range(max(hole_cols[0], twin_cols[0]), min(hole_cols[1], twin_cols[1])):
                    twin[i, j] = 0.0


@numba.njit(cache=True)
def write_window(
    block: np.ndarray, heights: np.ndarray, row: int, col: int, rows: int, cols: int, z_frame: float, scale: float,
    tolerance: float, twin: np.ndarray, row_stride: int, col_stride: int, patch: np.ndarray, patch_row: int,
    patch_col: int,
) -> bool:
    """Write the window ``heights[row:row + rows, col:col + cols]`` of world z, m, normalised, into the same window
    of ``block``, and update the twin and patch.

    ``heights`` is the whole grid: a C-contiguous one's window rows are read as contiguous views, which numba
    vectorises (a window view's strided rows would not be). ``twin`` (0 x 0: none) shows every
    (``row_stride``, ``col_stride``)-th field node; ``patch`` (0 x 0: none) shows the field's nodes from
    (``patch_row``, ``patch_col``) on. Returns False, having written nothing, if a normalised value lies outside
    ``[-tolerance, 1 + tolerance]`` or is not finite.
    """
    window = heights[row:row + rows, col:col + cols]
    if rows * cols and not in_range(window, z_frame, scale, tolerance):
        return False
    for i in range(rows):
        line, out = heights[row + i, col:col + cols], block[row + i, col:col + cols]
        for j in range(cols):
            out[j] = normalised(line[j], z_frame, scale)
    show_window(block, row, col, rows, cols, twin, row_stride, col_stride, patch, patch_row, patch_col)
    return True
