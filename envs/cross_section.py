r"""A cross-section of the tissue drawn with numpy into a small RGB inset (no matplotlib per frame).

:func:`section_inset` draws the section of one grid row: depth below the pristine surface
runs down the inset, :math:`x` across it. Pixel row of a depth :math:`d` (:func:`depth_row`):

.. math:: r(d) = p + \frac{d}{d_{max}} (h - 1 - p)

with the top padding :math:`p` (:data:`PAD` rows of air above the pristine surface) and
the inset height :math:`h`. Regions: air (above the surface), target tissue (between the
surface and the boundary), healthy tissue (below the boundary), and over-cut (healthy
tissue removed: between the boundary and a surface below it); lines: the surface, the
boundary :math:`\phi = 0` and, optionally, the current pulse's :math:`x`.
:func:`paste` puts an inset into a frame with a one-pixel frame line.
"""

from __future__ import annotations

import numpy as np

from lasersim.envs.tissue_colours import OVERCUT_RGB
from lasersim.errors import ParameterError

PAD = 6
"""Rows of air above the pristine surface in the inset."""

AIR, TARGET, HEALTHY = (22, 22, 28), (150, 92, 90), (92, 62, 60)
"""Fill colours of the inset's regions (uint8 RGB)."""

SURFACE_LINE, BOUNDARY_LINE, PULSE_LINE = (255, 214, 90), (250, 250, 250), (255, 60, 30)
"""Line colours: the cut surface, the boundary phi = 0, the current pulse (uint8 RGB)."""


def depth_row(depth_m, height: int, depth_range_m: float) -> np.ndarray:
    """Fractional pixel row of depth ``depth_m`` below the pristine surface (module docstring)."""
    return PAD + np.asarray(depth_m, dtype=float) / depth_range_m * (height - 1 - PAD)


def _line(image: np.ndarray, rows: np.ndarray, colour) -> None:
    """Draw a polyline through one (fractional) row per column: each column spans to its neighbours' midpoints."""
    finite = np.isfinite(rows)
    ints = np.round(np.clip(np.where(finite, rows, 0.0), 0, image.shape[0] - 1)).astype(int)
    low, high = ints.copy(), ints.copy()
    for shift in (1, -1):
        neighbour = np.roll(ints, shift)
        both = finite & np.roll(finite, shift)
        both[0 if shift == 1 else -1] = False
        mid = (ints + neighbour) // 2
        low = np.where(both, np.minimum(low, mid), low)
        high = np.where(both, np.maximum(high, mid), high)
    span = np.arange(image.shape[0])[:, None]
    image[(span >= low) & (span <= high) & finite] = colour


def section_inset(
    x_m,
    surface_depth_m,
    boundary_depth_m,
    *,
    depth_range_m: float,
    size: tuple[int, int] = (112, 256),
    pulse_x_m: float | None = None,
) -> np.ndarray:
    """The cross-section as an RGB image.

    Args:
        x_m: (n,) increasing positions along the section, m (n >= 2).
        surface_depth_m: (n,) cut depth of the surface below the pristine surface, m.
        boundary_depth_m: (n,) depth of the boundary below the pristine surface, m (NaN: none).
        depth_range_m: Depth at the inset's bottom row, m (> 0).
        size: Inset (height, width), pixels.
        pulse_x_m: Where to mark the current pulse, m; None: no mark.

    Returns:
        (height, width, 3) uint8.
    """
    x = np.asarray(x_m, dtype=float)
    surface, boundary = np.asarray(surface_depth_m, dtype=float), np.asarray(boundary_depth_m, dtype=float)
    height, width = (int(v) for v in size)
    if x.ndim != 1 or x.size < 2 or surface.shape != x.shape or boundary.shape != x.shape or np.any(np.diff(x) <= 0):
        raise ParameterError("x_m must be increasing (n >= 2) with surface and boundary depths of its shape")
    if not 0 < depth_range_m < np.inf or height <= PAD + 2 or width < 2:
        raise ParameterError(f"bad inset: depth_range_m {depth_range_m}, size {size}")
    columns = np.linspace(x[0], x[-1], width)
    surface_row = depth_row(np.interp(columns, x, surface), height, depth_range_m)
    known = np.isfinite(boundary)
    boundary_row = np.full(width, np.nan)
    if known.any():
        inside = (columns >= x[known][0]) & (columns <= x[known][-1])
        interpolated = depth_row(np.interp(columns, x[known], boundary[known]), height, depth_range_m)
        boundary_row[inside] = interpolated[inside]
    rows = np.arange(height)[:, None]
    below_boundary = rows >= np.where(np.isnan(boundary_row), np.inf, boundary_row)
    in_tissue = rows >= surface_row
    image = np.empty((height, width, 3), np.uint8)
    image[...] = AIR
    image[in_tissue] = TARGET
    image[in_tissue & below_boundary] = HEALTHY
    image[~in_tissue & below_boundary] = np.round(np.asarray(OVERCUT_RGB) * 255).astype(np.uint8)
    _line(image, surface_row, SURFACE_LINE)
    _line(image, boundary_row, BOUNDARY_LINE)
    if pulse_x_m is not None and x[0] <= pulse_x_m <= x[-1]:
        column = int(round((pulse_x_m - x[0]) / (x[-1] - x[0]) * (width - 1)))
        image[: max(1, int(surface_row[column])), column] = PULSE_LINE
    return image


def paste(frame: np.ndarray, inset: np.ndarray, top: int, left: int, border=(200, 200, 200)) -> None:
    """Put ``inset`` into ``frame`` (in place) at (top, left), inside a one-pixel ``border``."""
    height, width = inset.shape[:2]
    if top < 1 or left < 1 or top + height + 1 > frame.shape[0] or left + width + 1 > frame.shape[1]:
        raise ParameterError(f"an inset of {inset.shape[:2]} at ({top}, {left}) does not fit a {frame.shape[:2]} frame")
    frame[top - 1 : top + height + 1, left - 1 : left + width + 1] = border
    frame[top : top + height, left : left + width] = inset
