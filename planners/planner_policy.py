"""The paper's orientation planner as a policy: the angle that minimises the contour cost of the next pulse."""

from __future__ import annotations

from typing import Any

import numpy as np

from lasersim.planners.plan import plan
from lasersim.policy import PulseCommand, SurgeryView


class PlannerPolicy:
    """Plans :math:`\\theta` on the current surface around the next centre (:func:`lasersim.planners.plan`).

    Starts at :math:`\\theta = 0`, inside the view's box, with the episode's planner options
    (``view.planner_options``) unless ``options`` are given here. Fires at the raster's
    next centre with the beam's own amplitude.

    Args:
        **options: :func:`lasersim.planners.plan` options (``method``, ``step``, ...).
    """

    name = "planner"

    def __init__(self, **options: Any) -> None:
        self.options = options

    def reset(self, seed: int | None = None) -> None:
        """Deterministic: nothing to seed."""

    def act(self, view: SurgeryView) -> PulseCommand:
        options = self.options or dict(view.planner_options)
        result = plan(view.objective(), np.zeros(3), view.theta_lower, view.theta_upper, **options)
        return PulseCommand(np.asarray(result.theta, dtype=np.float64))
