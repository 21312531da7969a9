"""The policies of the envs layer, and every policy by its old import path.

:class:`PPOPolicy` acts with a stable-baselines3 PPO model saved by ``lasersim train ppo``
(optional extra ``pip install 'lasersim[rl]'``; imported lazily) on the env's observation
of the surgery view (:meth:`lasersim.envs.surgery_view.LaserSurgeryView.observation`), or, on
a resection task's view, on the task's observation at the model's map size
(:class:`~lasersim.envs.resection_observer.ResectionObserver`); it is registered as ``ppo:PATH``. The protocol (:class:`~lasersim.policy.Policy`), the registry
(:func:`~lasersim.policy_registry.make_policy`) and the other built-in policies live in
the layer each needs (re-exported here):

- :class:`~lasersim.perpendicular_policy.PerpendicularPolicy`: theta = 0, the beam straight down;
- :class:`~lasersim.random_policy.RandomPolicy`: uniform over the planner's box (seeded);
- :class:`~lasersim.planners.planner_policy.PlannerPolicy`: the paper's orientation planner
  on the current surface.

Example::

    env = LaserAblationEnv(arm="kinematic")
    policy = make_policy("planner")
    observation, _ = env.reset(seed=0)
    policy.reset(seed=0)
    observation, reward, terminated, truncated, info = env.step(policy.act(env.unwrapped.view))
"""

from __future__ import annotations

import math
import os
from types import ModuleType

import numpy as np

from lasersim.envs.resection_observer import ResectionObserver
from lasersim.envs.resection_task import ResectionTask
from lasersim.errors import ConfigError
from lasersim.perpendicular_policy import PerpendicularPolicy
from lasersim.planners.planner_policy import PlannerPolicy
from lasersim.policy import Policy, PulseCommand
from lasersim.policy_registry import make_policy
from lasersim.random_policy import RandomPolicy

__all__ = [
    "PPOPolicy",
    "PerpendicularPolicy",
    "PlannerPolicy",
    "Policy",
    "RandomPolicy",
    "make_policy",
    "require_stable_baselines3",
]


def require_stable_baselines3() -> ModuleType:
    """Return the ``stable_baselines3`` module.

    Raises:
        ConfigError: it is not importable (the optional extra is not installed).
    """
    try:
        import stable_baselines3
    except ImportError as exc:
        raise ConfigError(
            "PPO needs the optional extra: pip install torch==2.13.0 'lasersim[rl]' "
            f"(stable_baselines3 is not importable: {exc})"
        ) from exc
    return stable_baselines3


class PPOPolicy:
    """A stable-baselines3 PPO model acting deterministically (the mean action).

    Args:
        path: the ``model.zip`` written by ``lasersim train ppo`` (or its folder).

    Raises:
        ConfigError: stable-baselines3 is missing, or ``path`` holds no model.
    """

    def __init__(self, path: str | os.PathLike) -> None:
        path = os.fspath(path)
        if os.path.isdir(path):
            path = os.path.join(path, "model.zip")
        if not os.path.isfile(path):
            raise ConfigError(f"no PPO model at {path!r}")
        sb3 = require_stable_baselines3()
        try:
            self.model = sb3.PPO.load(path, device="cpu")
        except Exception as exc:  # a corrupt or foreign zip: sb3 raises many kinds
            raise ConfigError(f"cannot load a PPO model from {path!r}: {exc}") from exc
        self.name = "ppo"
        self.path = path
        self.shapes = {key: tuple(space.shape) for key, space in self.model.observation_space.spaces.items()}
        """The observation the model was trained on, ``key -> shape``."""
        self._observer: ResectionObserver | None = None

    def reset(self, seed: int | None = None) -> None:
        """Deterministic actions: nothing to seed."""

    def observation(self, view) -> dict[str, np.ndarray]:
        """The observation of ``view``'s state the model was trained on.

        On a resection task's view: the task's observation at the model's map size, n from its
        (n^2,) ``surface_depth_mm``; otherwise the view's own (:meth:`LaserSurgeryView.observation`).

        Raises:
            ConfigError: the model was trained on another observation (another env).
        """
        task = getattr(view, "task", None)
        cells = self.shapes.get("surface_depth_mm", (0,))[0]
        size = math.isqrt(cells)
        if isinstance(task, ResectionTask) and size > 0 and size * size == cells:
            if self._observer is None or self._observer.task is not task:
                self._observer = ResectionObserver(task, size)
            observation = self._observer.observation()
        else:
            observation = view.observation()
        shapes = {key: value.shape for key, value in observation.items()}
        if shapes != self.shapes:
            raise ConfigError(f"PPO model {self.path!r} was trained on observations {self.shapes}, "
                              f"this task gives {shapes}: train it on this env (lasersim train ppo --env)")
        return observation

    def act(self, view) -> PulseCommand:
        """The model's mean action on :meth:`observation` of ``view``, decoded by the view's task."""
        action, _ = self.model.predict(self.observation(view), deterministic=True)
        return view.decode_action(np.asarray(action, dtype=np.float32))
