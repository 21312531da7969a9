r"""At what angle (constraint): the beam from the tool must reach the centre without entering tissue first.

The surface is the bilinear interpolant of the heightfield (as
:meth:`lasersim.tissue.TissueState.height_at`). The beam is the ray
:math:`p(t) = c - (t_0 - t)\,v`, :math:`t \in [0, t_0]`, arriving at the centre :math:`c`
(on the surface) along the unit direction :math:`v` (:math:`v_z < 0`) from a start
:math:`t_0` back, above the highest node. Inside one grid cell the surface along the ray's
horizontal track is a quadratic in :math:`t` and the ray is linear, so the gap
:math:`g(t) = z(t) - h(x(t), y(t))` is a quadratic per cell: :func:`first_hit` splits the track
at the grid lines and returns the first :math:`t` with :math:`g \le 0` exactly (endpoints and
roots), without marching.
"""

from __future__ import annotations

import numpy as np

from lasersim.errors import ParameterError
from lasersim.validation import as_array

CLEARANCE_GUARD = 2e-5
"""Distance before the centre, m, from which a touch counts as arriving (the centre lies on the surface)."""


def _track(grid: np.ndarray, start: float, slope: float, t_end: float) -> np.ndarray:
    """The t in (0, t_end) where start + slope t crosses a grid line."""
    if slope == 0.0:
        return np.empty(0)
    t = (grid - start) / slope
    return t[(t > 0.0) & (t < t_end)]


def first_hit(heights, grid_x, grid_y, center, direction, *, lift: float = 1e-3) -> float:
    """How far before the centre the ray first meets the surface, m.

    Returns :math:`t_0 - t_{hit}`, 0 when nothing on the grid is met before the centre (the ray
    ends there). The ray starts ``lift`` above the highest node.

    Raises:
        ShapeError, NonFiniteError: bad arrays; ``direction`` must point down (v_z < 0).
    """
    heights = np.asarray(heights, dtype=np.float64)
    gx, gy = np.asarray(grid_x, dtype=np.float64), np.asarray(grid_y, dtype=np.float64)
    c = as_array(center, "center", (3,))
    v = as_array(direction, "direction", (3,))
    v = v / np.linalg.norm(v)
    if not v[2] < 0.0:
        raise ParameterError(f"direction must point down (v_z < 0), got {v.tolist()}")
    t0 = max((heights.max() + lift - c[2]) / -v[2], 0.0)
    p0 = c - t0 * v
    cuts = np.sort(np.concatenate(([0.0, t0], _track(gx, p0[0], v[0], t0), _track(gy, p0[1], v[1], t0))))
    a, b = cuts[:-1], cuts[1:]
    keep = b > a
    a, b = a[keep], b[keep]
    mid = p0[:2] + np.outer(0.5 * (a + b), v[:2])
    inside = (mid[:, 0] >= gx[0]) & (mid[:, 0] <= gx[-1]) & (mid[:, 1] >= gy[0]) & (mid[:, 1] <= gy[-1])
    a, b, mid = a[inside], b[inside], mid[inside]
    i = np.clip(np.searchsorted(gx, mid[:, 0]) - 1, 0, len(gx) - 2)
    j = np.clip(np.searchsorted(gy, mid[:, 1]) - 1, 0, len(gy) - 2)
    dx, dy = gx[i + 1] - gx[i], gy[j + 1] - gy[j]
    h00, h10, h01, h11 = heights[j, i], heights[j, i + 1], heights[j + 1, i], heights[j + 1, i + 1]
    # local coordinates u = u0 + u1 t, w = w0 + w1 t in the cell; h = h00 + e1 u + e2 w + e3 u w
    u0, u1 = (p0[0] - gx[i]) / dx, v[0] / dx
    w0, w1 = (p0[1] - gy[j]) / dy, v[1] / dy
    e1, e2, e3 = h10 - h00, h01 - h00, h11 - h10 - h01 + h00
    # gap g(t) = q0 + q1 t + q2 t^2
    q0 = p0[2] - (h00 + e1 * u0 + e2 * w0 + e3 * u0 * w0)
    q1 = v[2] - (e1 * u1 + e2 * w1 + e3 * (u0 * w1 + u1 * w0))
    q2 = -e3 * u1 * w1
    hits = np.full(len(a), np.inf)
    for t_check in (a, b):
        gap = q0 + q1 * t_check + q2 * t_check**2
        hits = np.where(gap <= 0.0, np.minimum(hits, t_check), hits)
    disc = q1**2 - 4.0 * q0 * q2
    quadratic = np.abs(q2) > 1e-300
    root = np.sqrt(np.maximum(disc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        roots = [np.where(quadratic, (-q1 - root) / (2 * q2), -q0 / q1),
                 np.where(quadratic, (-q1 + root) / (2 * q2), np.inf)]
    for r in roots:
        ok = (disc >= 0.0) & (r >= a) & (r <= b)
        hits = np.where(ok, np.minimum(hits, r), hits)
    return max(t0 - float(hits.min(initial=t0)), 0.0)


def line_of_sight_clear(heights, grid_x, grid_y, center, direction, *, guard: float = CLEARANCE_GUARD) -> bool:
    """Whether the beam along ``direction`` reaches ``center`` (on the surface) before any other tissue."""
    return first_hit(heights, grid_x, grid_y, center, direction) <= guard


__all__ = ["CLEARANCE_GUARD", "first_hit", "line_of_sight_clear"]
