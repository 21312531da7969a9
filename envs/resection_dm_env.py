"""The resection task as a dm_control environment, through the same task object as the gym env.

:class:`ResectionPhysics` is the ablation env's :class:`~lasersim.envs.dm_env_task.SurgeryPhysics`
(the surgery's own MjData, a step is one pulse) whose reset starts a resection episode;
:class:`LaserResectionTask` validates actions, seeds episodes from its ``RandomState`` and ends
an episode with discount 0 when terminated, 1 when the budget truncates it.

Example::

    env = make_resection_dm_env(arm="kinematic", lesion="train_3", random=0)
    timestep = env.reset()
    while not timestep.last():
        timestep = env.step(np.zeros(5))
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import numpy as np
from dm_env import specs

from lasersim.envs.dm_env_task import LaserAblationEnvironment, LaserAblationTask, SurgeryPhysics, random_state
from lasersim.envs.resection_config import resection_config
from lasersim.envs.resection_task import ResectionTask
from lasersim.envs.surgery import EpisodeConfig, LaserSurgery


class ResectionPhysics(SurgeryPhysics):
    """:class:`SurgeryPhysics` whose reset starts a resection episode; ``previous`` holds the metrics before a pulse."""

    task: ResectionTask
    previous: dict | None = None

    def step(self, nstep: int = 1) -> None:
        """Fire ``nstep`` pulses at the current aim."""
        for _ in range(nstep):
            self.outcome, self.previous = self.task.fire(self._aim)

    def reset(self, keyframe_id: int | None = None, seed: int | None = None) -> None:
        """Start an episode seeded ``seed`` (None: nothing; ``initialize_episode`` follows with a seed)."""
        if seed is not None:
            self.task.reset(seed)
        self.outcome = self.previous = None


class LaserResectionTask(LaserAblationTask):
    """One pulse per step of a :class:`ResectionTask` (see it for the maths).

    The ablation env's ``control.Task`` (episode seeds from its ``RandomState``, validated
    actions, the task's observation and its bounded specs) with the resection task's action
    spec, reward and episode end.

    Args:
        task: The shared task.
        random: A ``numpy.random.RandomState``, a seed, or None; episode seeds come from it.
    """

    task: ResectionTask

    def action_spec(self, physics: ResectionPhysics) -> specs.BoundedArray:
        return specs.BoundedArray((ResectionTask.action_dim,), np.float64, -1.0, 1.0, name="action")

    def get_reward(self, physics: ResectionPhysics) -> float:
        return self.task.reward(physics.previous)[0]

    def get_termination(self, physics: ResectionPhysics) -> float | None:
        if self.task.terminated:
            return 0.0
        return 1.0 if self.task.truncated else None


class LaserResectionEnvironment(LaserAblationEnvironment):
    """``control.Environment`` over :class:`LaserResectionTask` whose ``close`` releases the surgery."""


def make_resection_dm_env(
    config: EpisodeConfig | Mapping[str, Any] | str | os.PathLike | None = None,
    *,
    split: str = "train",
    lesion=None,
    arm: str = "physics",
    random: np.random.RandomState | int | None = None,
    **task_options: Any,
) -> LaserResectionEnvironment:
    """Return the dm_control environment of the resection task (arguments as for the gym env).

    Raises:
        ConfigError: a bad episode config, split, lesion or an unknown option.
        ParameterError: a bad option or ``random``.
    """
    options, random = resection_config(**task_options), random_state(random)
    task = ResectionTask(LaserSurgery(config, arm=arm), options, split=split, lesion=lesion)
    return LaserResectionEnvironment(ResectionPhysics.from_task(task), LaserResectionTask(task, random=random))
