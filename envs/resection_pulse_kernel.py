r"""The commit of a resection pulse compiled with numba (:mod:`lasersim.envs.resection_pulse`).

:func:`commit_window` writes a carved window into the tissue's arrays and MuJoCo's heightfield
with the operations of :meth:`lasersim.tissue.TissueState.commit` and
:meth:`lasersim.envs.heightfield.HeightfieldWriter.write`: the heightfield first
(:func:`~lasersim.envs.heightfield_kernel.write_window`, which checks the range and changes nothing
if a height lies outside it), then the heights, each changed row's highest node and the over-cut
record. No ``fastmath``, single-threaded, cached on disk.
"""

from __future__ import annotations

import numba
import numpy as np

from lasersim.envs.heightfield_kernel import write_window


@numba.njit(cache=True)
def commit_window(
    heights: np.ndarray, overcut: np.ndarray, row_top: np.ndarray, r0: int, c0: int, new: np.ndarray,
    healthy: np.ndarray, block: np.ndarray, z_frame: float, hfield_scale: float, tolerance: float, twin: np.ndarray,
    row_stride: int, col_stride: int, patch: np.ndarray, patch_row: int, patch_col: int,
) -> bool:
    """Write the window ``new`` (m, n) at (``r0``, ``c0``) into MuJoCo's ``block``, then into the tissue's arrays.

    ``row_top`` (each row's highest node) is refreshed for a row whose highest node may lie in the
    window, or that a new height would top (otherwise it stays the highest: the same value as
    recomputing every window row's maximum); ``overcut`` gains ``healthy``.
    Returns False, having changed nothing, if the heightfield rejects a height (outside its range).
    """
    m, n = new.shape
    if m * n == 0:  # an empty window: nothing to write
        return True
    if not write_window(block, new, r0, c0, z_frame, hfield_scale, tolerance, twin, row_stride, col_stride, patch,
                        patch_row, patch_col):
        return False
    window = heights[r0:r0 + m, c0:c0 + n]
    for i in range(m):
        top = row_top[r0 + i]
        refresh = window[i].max() >= top or new[i].max() > top  # the row's highest node may change
        window[i] = new[i]
        overcut[r0 + i, c0:c0 + n] += healthy[i]
        if refresh:
            row_top[r0 + i] = heights[r0 + i].max()
    return True


__all__ = ["commit_window"]
