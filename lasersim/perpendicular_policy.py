"""The perpendicular policy: every pulse straight down, theta = 0, v = (0, 0, -1)."""

from __future__ import annotations

import numpy as np

from lasersim.policy import PulseCommand, SurgeryView


class PerpendicularPolicy:
    """Fires :math:`\\theta = 0` at the raster's next centre with the beam's own amplitude (the paper's baseline)."""

    name = "perpendicular"

    def reset(self, seed: int | None = None) -> None:
        """Deterministic: nothing to seed."""

    def act(self, view: SurgeryView) -> PulseCommand:
        return PulseCommand(np.zeros(3))
