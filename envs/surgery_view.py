"""The read-only view of a :class:`~lasersim.envs.surgery.LaserSurgery` that policies act on.

:class:`LaserSurgeryView` is the envs' :class:`lasersim.policy.SurgeryView`: the current
surface, the target field, the next centre, the beam, the planner's box and the pulse
budget, read from the surgery when asked (a view made once stays current). A policy that
acts on the env's observation (PPO) also finds it here: :meth:`LaserSurgeryView.observation`
and :meth:`LaserSurgeryView.decode_action` go through the view's
:class:`~lasersim.envs.ablation_task.AblationTask` (the env's own, or one with the default
task options under ``lasersim episode``).
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

import numpy as np

from lasersim.policy import PulseCommand


def _read_only(array) -> np.ndarray:
    array = np.array(array, dtype=np.float64)
    array.flags.writeable = False
    return array


class LaserSurgeryView:
    """Read-only view of a surgery for :meth:`lasersim.policy.Policy.act` (see the module docstring).

    Args:
        surgery: The :class:`~lasersim.envs.surgery.LaserSurgery`.
        task: The :class:`~lasersim.envs.ablation_task.AblationTask` whose observation and
            action decoding :meth:`observation` and :meth:`decode_action` use (None: one
            with the default options, made when first needed).
    """

    def __init__(self, surgery, task=None) -> None:
        self._surgery = surgery
        self._task = task

    @property
    def heights(self) -> np.ndarray:
        """(nrow, ncol) current surface, m (read-only)."""
        return self._surgery.tissue.heights

    @property
    def grid_x(self) -> np.ndarray:
        """(ncol,) x of the tissue grid's columns, m."""
        return self._surgery.tissue.x

    @property
    def grid_y(self) -> np.ndarray:
        """(nrow,) y of the tissue grid's rows, m."""
        return self._surgery.tissue.y

    @property
    def field(self):
        """The signed target field phi (> 0 target), ``value(points (N, 3)) -> (N,)``, m."""
        return self._surgery.field

    @property
    def beam(self):
        """The episode's nominal beam profile."""
        return self._surgery.beam

    @property
    def next_center(self) -> np.ndarray:
        """(3,) the raster's next centre on the current surface, m."""
        return _read_only(self._surgery.next_center())

    @property
    def theta_lower(self) -> np.ndarray:
        """(3,) lower corner of the planner's box, rad."""
        return _read_only(self._surgery.theta_lower)

    @property
    def theta_upper(self) -> np.ndarray:
        """(3,) upper corner of the planner's box, rad."""
        return _read_only(self._surgery.theta_upper)

    @property
    def pulse_index(self) -> int:
        """Pulses fired so far in the episode."""
        return int(self._surgery.pulse_index)

    @property
    def n_pulses(self) -> int:
        """The episode's pulse budget (its raster)."""
        return int(self._surgery.n_pulses)

    @property
    def planner_options(self) -> Mapping[str, Any]:
        """The episode configuration's planner options (read-only mapping)."""
        return MappingProxyType(self._surgery.config.planner)

    def contour_points(self, center=None) -> np.ndarray:
        """Current surface points around the next centre (or ``center`` (x, y)), the planner's point robots, (N, 3) m."""
        return self._surgery.contour_points(center)

    def objective(self, center=None):
        """The paper's contour objective of the next pulse (at ``center`` (x, y) m if given)."""
        return self._surgery.objective(center)

    # -- the env's observation and action, for policies trained on the env ---------------------
    @property
    def task(self):
        """The :class:`~lasersim.envs.ablation_task.AblationTask` of :meth:`observation` and :meth:`decode_action`."""
        if self._task is None:
            from lasersim.envs.ablation_task import AblationTask

            self._task = AblationTask(self._surgery)
        return self._task

    def observation(self) -> dict[str, np.ndarray]:
        """The env's observation of the current state (``lasersim/LaserAblation-v0``'s Dict)."""
        return self.task.observation()

    def decode_action(self, action) -> PulseCommand:
        """The command an env action stands for (:meth:`AblationTask.decode_action`)."""
        return self.task.decode_action(action)
