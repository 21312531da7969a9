r"""``raster_planner``: ``raster_perpendicular``'s passes with the paper's orientation planner at each site.

Where and how deep are :class:`~lasersim.raster_policy.RasterPerpendicularPolicy`'s (a lattice
over the footprint walked in passes at full amplitude while the scan has target under a site);
the angle is :func:`lasersim.planners.plan` of the paper's contour objective at the site
(``view.objective(center)``), with the episode's planner options, under the line-of-sight
constraint (:func:`~lasersim.planners.line_of_sight.line_of_sight_clear`): a planned tilt whose
beam would meet tissue before the centre is halved until it reaches it (at worst perpendicular,
which always does on a heightfield).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lasersim.planners.line_of_sight import line_of_sight_clear
from lasersim.planners.plan import plan
from lasersim.policy import PulseCommand, SurgeryView
from lasersim.raster_policy import RasterPerpendicularPolicy
from lasersim.rotation import incident_vector

HALVINGS = 6
"""Times a blocked tilt is halved before the pulse is fired perpendicular."""


def clear_tilt(view: SurgeryView, theta: np.ndarray, center: np.ndarray) -> np.ndarray:
    """``theta`` halved until the beam reaches ``center`` (3,) on the surface before any other tissue."""
    for _ in range(HALVINGS):
        if not np.any(theta[:2]) or line_of_sight_clear(view.heights, view.grid_x, view.grid_y, center,
                                                        incident_vector(theta)):
            return theta
        theta = 0.5 * theta
    return np.zeros(3)


class RasterPlannerPolicy(RasterPerpendicularPolicy):
    """The raster's passes, tilted by the paper's planner (module docstring).

    Args:
        pitch: Lattice pitch, metres.
        **options: :func:`lasersim.planners.plan` options (default: the episode's ``view.planner_options``).
    """

    name = "raster_planner"

    def __init__(self, pitch: float | None = None, **options: Any) -> None:
        super().__init__() if pitch is None else super().__init__(pitch)
        self.options = options

    def act(self, view: SurgeryView) -> PulseCommand:
        command = super().act(view)
        objective = view.objective(command.center)
        options = self.options or dict(view.planner_options)
        theta = np.asarray(plan(objective, np.zeros(3), view.theta_lower, view.theta_upper, **options).theta)
        return PulseCommand(clear_tilt(view, theta, objective.center), command.amplitude, command.center)


__all__ = ["HALVINGS", "RasterPlannerPolicy", "clear_tilt"]
