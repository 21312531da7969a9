r"""``raster_perpendicular``: full-amplitude perpendicular pulses on a lattice over the lesion, in passes.

At the first pulse of an episode the policy finds the footprint on the view's grid, the columns
with target just under the surface (:math:`\phi(x, y, h - d_f) > 0` of the view's field, the
pre-operative scan, :math:`d_f` = :data:`~lasersim.lesion_generators.FOOTPRINT_DEPTH`), and puts
a square lattice at ``pitch`` (default :data:`RASTER_PITCH`, the default episode's raster
spacing) over it, rows alternating. Each pulse goes to the next lattice site, in order, whose
current surface is still more than ``min_depth`` above the boundary (:math:`\phi` there: the
predicted target left under the centre); a site without is skipped, and
the lattice is walked again in passes. When no site has target left the site with the largest
:math:`\phi` is fired (the protocol has no "stop": the env ends the episode). Every pulse is
perpendicular (:math:`\theta = 0`) at the beam's full amplitude: issue 12's comparator.
"""

from __future__ import annotations

import numpy as np

from lasersim.lesion_generators import FOOTPRINT_DEPTH
from lasersim.policy import PulseCommand, SurgeryView

RASTER_PITCH = 1.2e-3
"""Default lattice pitch, m (``EpisodeConfig.raster_spacing``'s default: today's raster)."""


class RasterPerpendicularPolicy:
    """The lattice raster of the module docstring.

    Args:
        pitch: Lattice pitch, metres.
        min_depth: Target left under a site's surface for it to be fired, metres (default 0).
    """

    name = "raster_perpendicular"

    def __init__(self, pitch: float = RASTER_PITCH, min_depth: float = 0.0) -> None:
        self.pitch, self.min_depth = float(pitch), float(min_depth)
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        """Forget the lattice (deterministic: nothing to seed)."""
        self._sites: np.ndarray | None = None
        self._next = 0

    def _lattice(self, view: SurgeryView) -> np.ndarray:
        gx, gy = np.meshgrid(view.grid_x, view.grid_y)
        surface = np.column_stack((gx.ravel(), gy.ravel(), np.asarray(view.heights).ravel() - FOOTPRINT_DEPTH))
        inside = (np.asarray(view.field.value(surface)) > 0.0).reshape(gx.shape)
        if not inside.any():
            return np.array([view.next_center[:2]])
        pitch = self.pitch
        low = np.array([gx[inside].min(), gy[inside].min()])
        high = np.array([gx[inside].max(), gy[inside].max()])
        xs, ys = (np.arange(low[k], high[k] + 0.5 * pitch, pitch) for k in (0, 1))
        dx, dy = view.grid_x[1] - view.grid_x[0], view.grid_y[1] - view.grid_y[0]
        sites = []
        for j, y in enumerate(ys):
            row = int(round((y - view.grid_y[0]) / dy))
            for x in xs if j % 2 == 0 else xs[::-1]:
                if inside[row, int(round((x - view.grid_x[0]) / dx))]:
                    sites.append((x, y))
        return np.array(sites)

    def _left(self, view: SurgeryView) -> np.ndarray:
        """phi just under the current surface at each site (nearest grid node), metres."""
        cols = np.rint((self._sites[:, 0] - view.grid_x[0]) / (view.grid_x[1] - view.grid_x[0])).astype(int)
        rows = np.rint((self._sites[:, 1] - view.grid_y[0]) / (view.grid_y[1] - view.grid_y[0])).astype(int)
        z = np.asarray(view.heights)[rows, cols] - FOOTPRINT_DEPTH
        return np.asarray(view.field.value(np.column_stack((self._sites, z))))

    def act(self, view: SurgeryView) -> PulseCommand:
        if self._sites is None:
            self._sites = self._lattice(view)
        left = self._left(view)
        order = (self._next + np.arange(len(self._sites))) % len(self._sites)
        ready = order[left[order] > self.min_depth]
        site = int(ready[0]) if len(ready) else int(np.argmax(left))
        self._next = site + 1
        return PulseCommand(np.zeros(3), float(view.beam.amplitude), self._sites[site])
