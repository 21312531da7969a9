r"""The random policy: incidence angles drawn uniformly over the planner's box."""

from __future__ import annotations

import numpy as np

from lasersim.policy import PulseCommand, SurgeryView


class RandomPolicy:
    r"""Uniform :math:`(\theta_x, \theta_y)` over the view's box, from a generator seeded in :meth:`reset`.

    :math:`\theta_z` (a roll about the beam's own axis, which changes nothing) is the point
    of the box's third interval nearest 0. The two angles are drawn between the box's
    corners rounded to float32 and rounded to float32 themselves, as the env's float32
    action box does, so that runs match the earlier action-space random policy bit for bit.
    """

    name = "random"

    def __init__(self) -> None:
        self._rng = np.random.default_rng()

    def reset(self, seed: int | None = None) -> None:
        self._rng = np.random.default_rng(seed)

    def act(self, view: SurgeryView) -> PulseCommand:
        lower, upper = np.asarray(view.theta_lower), np.asarray(view.theta_upper)
        draw = self._rng.uniform(lower[:2].astype(np.float32), upper[:2].astype(np.float32)).astype(np.float32)
        return PulseCommand(np.array([draw[0], draw[1], np.clip(0.0, lower[2], upper[2])]))
