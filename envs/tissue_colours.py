r"""Colours of the tissue surface: cut depth on a perceptual colormap, over-cut and critical structures.

:func:`tissue_colours` turns per-node maps into an ``(nrow, ncol, 3)`` uint8 image
(row = y, column = x, as the heightfield) that the renderer paints onto the tissue:

* uncut nodes (cut depth :math:`d <` :data:`UNCUT_DEPTH`) keep the tissue colour
  (:data:`lasersim.envs.scene.TISSUE_RGB`);
* cut nodes take matplotlib's ``viridis`` at :math:`\min(d / d_{max}, 1)` (dark blue:
  shallow, yellow: ``depth_range_m`` deep or more), a colormap that is perceptually
  uniform and readable in grey;
* healthy tissue that was cut (over-cut, the tissue's damage mask) is :data:`OVERCUT_RGB`,
  a crimson that viridis does not contain;
* a critical structure lying :math:`c` below the pristine surface (the optional
  ``critical_depth_m`` map, ``inf`` where there is none) is shown beneath the surface as
  :data:`CRITICAL_RGB` stripes blended half-way into the colour above, and solid
  :data:`CRITICAL_RGB` where the cut exposed it (:math:`d \ge c`); an exposed structure
  wins over the over-cut colour.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from lasersim.envs.scene import TISSUE_RGB
from lasersim.errors import ParameterError
from lasersim.validation import as_array

UNCUT_DEPTH = 2e-6
"""Cut depth below which a node counts as uncut, m (well under one pulse's smallest carving). The
close-up thereby also shows the 3-15 um grooves the carving leaves along diagonals 4-7 mm from the
default episode's craters (nodes the Gaussian crater itself would not move)."""

DEPTH_RANGE = 3e-3
"""Default cut depth at the top of the colormap, m (the default episode digs about 2.6 mm)."""

OVERCUT_RGB = (0.86, 0.08, 0.24)
"""Colour of over-cut nodes (healthy tissue removed)."""

CRITICAL_RGB = (1.0, 1.0, 1.0)
"""Colour of a critical structure: solid where exposed, stripes where beneath the surface."""

STRIPE = 3
"""Width of the stripes that show a critical structure beneath the surface, nodes."""


@cache
def colormap_table(name: str = "viridis", levels: int = 256) -> np.ndarray:
    """matplotlib colormap ``name`` sampled at ``levels`` evenly spaced values: (levels, 3) uint8."""
    from matplotlib import colormaps

    rgb = colormaps[name](np.linspace(0.0, 1.0, levels))[:, :3]
    table = np.round(rgb * 255).astype(np.uint8)
    table.flags.writeable = False
    return table


def _rgb(colour) -> np.ndarray:
    return np.round(np.asarray(colour) * 255).astype(np.uint8)


def tissue_colours(
    depth_m, damage=None, critical_depth_m=None, depth_range_m: float = DEPTH_RANGE, origin: tuple[int, int] = (0, 0)
) -> np.ndarray:
    """RGB image of the tissue, one pixel per heightfield node (module docstring).

    Args:
        depth_m: (nrow, ncol) cut depth below the pristine surface, m (>= 0).
        damage: (nrow, ncol) bool over-cut mask, or None.
        critical_depth_m: (nrow, ncol) depth of a critical structure's top below the
            pristine surface, m (``inf`` where there is none), or None.
        depth_range_m: Cut depth at the top of the colormap, m (> 0).
        origin: Grid (row, column) of ``depth_m[0, 0]``, for the stripes' phase: a block of a
            larger map is coloured as in the whole map's image.

    Returns:
        (nrow, ncol, 3) uint8.
    """
    depth = as_array(depth_m, "depth_m", (None, None))
    if not 0 < depth_range_m < np.inf:
        raise ParameterError(f"depth_range_m must be > 0, got {depth_range_m}")
    table = colormap_table()
    levels = np.clip(depth / depth_range_m, 0.0, 1.0) * (len(table) - 1)
    image = table[np.round(levels).astype(np.intp)]
    image[depth < UNCUT_DEPTH] = _rgb(TISSUE_RGB)
    if critical_depth_m is not None:
        critical = np.asarray(critical_depth_m, dtype=float)
        if critical.shape != depth.shape or np.isnan(critical).any():
            raise ParameterError(f"critical_depth_m must be a {depth.shape} array without NaN, got {critical.shape}")
        rows, cols = np.indices(depth.shape) + np.reshape(origin, (2, 1, 1))
        stripes = (critical < np.inf) & (((rows + cols) // STRIPE) % 2 == 0)
        image[stripes] = (image[stripes].astype(np.uint16) + _rgb(CRITICAL_RGB)) // 2
    if damage is not None:
        image[as_array(damage, "damage", depth.shape).astype(bool)] = _rgb(OVERCUT_RGB)
    if critical_depth_m is not None:
        image[depth >= critical] = _rgb(CRITICAL_RGB)
    return image


def critical_depth(critical_distance, x, y, max_depth: float, samples: int = 81) -> np.ndarray:
    r"""Depth below the pristine surface of the first critical tissue under each node, m: (ny, nx).

    Args:
        critical_distance: Signed distance to the critical region at (N, 3) points of the tissue
            frame (pristine surface at z = 0), > 0 inside (:meth:`lasersim.lesion.Lesion.critical_distance`).
        x, y: (nx,), (ny,) node coordinates in the tissue frame, m.
        max_depth: Deepest depth looked at, m.
        samples: Depths sampled per column, ``0 .. max_depth``; the crossing is refined linearly
            between the two samples around it.

    Returns:
        The depths, 0 where the column starts inside, ``inf`` where it meets none.
    """
    depths = np.linspace(0.0, max_depth, samples)
    gx, gy = np.meshgrid(np.asarray(x, float), np.asarray(y, float))
    count = gx.size
    points = np.column_stack((np.repeat(gx.ravel(), samples), np.repeat(gy.ravel(), samples), np.tile(-depths, count)))
    values = np.asarray(critical_distance(points), dtype=float).reshape(count, samples)
    inside = values > 0.0
    first = np.argmax(inside, axis=1)
    rows = np.arange(count)
    below, above = values[rows, first - 1], values[rows, first]
    refined = depths[first - 1] + (depths[1] - depths[0]) * -below / np.where(first > 0, above - below, 1.0)
    depth = np.where(first > 0, refined, 0.0)
    depth[~inside.any(axis=1)] = np.inf
    return depth.reshape(gx.shape)
