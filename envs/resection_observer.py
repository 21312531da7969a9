"""The resection task's observation at another map size: what a PPO model trained at ``map_size`` n sees on any task.

``lasersim train ppo --env lasersim/LaserResection-v0`` trains at ``map_size=16``
(:data:`lasersim.envs.training.ENV_KWARGS`); ``lasersim benchmark`` and ``lasersim resect`` run
their tasks at the default 32. :class:`ResectionObserver` gives the observation of the task's
current state at the model's size by running the task's own code
(:meth:`~lasersim.envs.resection_task.ResectionTask.observation` and the per-episode maps of
the scan as registered) on a config that differs only in ``map_size``, every other attribute
(the surgery and its tissue, the lesion, the episode's draw, the pulse count) read live from
the task. So it equals, bit for bit, the observation an env built with that ``map_size``
returns in the same state, and it never changes the task.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from lasersim.envs.resection_task import ResectionTask


class ResectionObserver(ResectionTask):
    """The observation of ``task``'s state on an ``map_size x map_size`` lattice (module docstring).

    Args:
        task: The :class:`~lasersim.envs.resection_task.ResectionTask` observed (read only).
        map_size: Nodes per side of the maps, as :class:`~lasersim.envs.resection_config.ResectionConfig`'s.

    Raises:
        ParameterError: a bad ``map_size``.
    """

    def __init__(self, task: ResectionTask, map_size: int) -> None:  # the task's state is not copied: read live
        self.task = task
        self.config = dataclasses.replace(task.config, map_size=map_size)
        self._episode = None

    def __getattr__(self, name: str):
        """Any attribute the observer does not hold (the surgery, target, draw, steps, ...): the task's."""
        if name == "task":  # not set yet: no recursion
            raise AttributeError(name)
        return getattr(self.task, name)

    def observation(self) -> dict[str, np.ndarray]:
        """The task's observation at this map size (the maps of the scan rebuilt when the task starts an episode)."""
        if self._episode is not self.task.draw:  # a reset draws anew
            self._observed_maps()
            self._episode = self.task.draw
        return super().observation()


__all__ = ["ResectionObserver"]
