"""Policies for :class:`~lasersim.envs.gym_env.LaserAblationEnv` under one interface.

A :class:`Policy` has a ``name``, ``reset(seed)`` (called at the start of each episode)
and ``act(observation, env) -> action``, where ``env`` is the (unwrapped or wrapped)
:class:`~lasersim.envs.gym_env.LaserAblationEnv` the observation came from, so that
policies that need the simulator (the planner) can query its
:class:`~lasersim.envs.surgery.LaserSurgery`.

- :class:`RandomPolicy`: uniform over the action box (seeded).
- :class:`PerpendicularPolicy`: theta = 0, the beam straight down.
- :class:`PlannerPolicy`: the paper's orientation planner on the current surface
  (``LaserSurgery.plan("planner")``).
- :class:`PPOPolicy`: a stable-baselines3 PPO model saved by ``lasersim train ppo``
  (optional extra ``pip install 'lasersim[rl]'``; imported lazily).

:func:`make_policy` parses the CLI's ``random | perpendicular | planner | ppo:PATH``.

Example::

    env = LaserAblationEnv(arm="kinematic")
    policy = make_policy("planner")
    observation, _ = env.reset(seed=0)
    policy.reset(seed=0)
    action = policy.act(observation, env)
"""

from __future__ import annotations

import os
from types import ModuleType
from typing import Protocol, runtime_checkable

import numpy as np

from lasersim.errors import ConfigError
from lasersim.planners.plan import plan

POLICIES = ("perpendicular", "planner")
"""Policies :meth:`LaserSurgery.plan <lasersim.envs.surgery.LaserSurgery.plan>` knows."""


def plan_theta(surgery, policy: str) -> np.ndarray:
    """Incidence angle theta (3,) rad of ``policy`` (``"planner"`` or ``"perpendicular"``) for the surgery's next pulse.

    Raises:
        ConfigError: an unknown policy.
    """
    if policy not in POLICIES:
        raise ConfigError(f"unknown policy {policy!r}; known: {', '.join(POLICIES)}")
    if policy == "perpendicular":
        return np.zeros(3)
    result = plan(surgery.objective(), np.zeros(3), surgery.theta_lower, surgery.theta_upper, **surgery.config.planner)
    return np.asarray(result.theta, dtype=np.float64)


@runtime_checkable
class Policy(Protocol):
    """What :mod:`lasersim.envs.evaluation` runs: ``reset(seed)`` then ``act(observation, env)`` per step."""

    name: str

    def reset(self, seed: int | None = None) -> None:
        """Start an episode; all of the policy's randomness comes from ``seed``."""

    def act(self, observation: dict[str, np.ndarray], env) -> np.ndarray:
        """Return the action (float32, in ``env.action_space``) for ``observation``."""


class RandomPolicy:
    """Uniform actions over the env's action box, from a generator seeded in :meth:`reset`."""

    name = "random"

    def __init__(self) -> None:
        self._rng = np.random.default_rng()

    def reset(self, seed: int | None = None) -> None:
        self._rng = np.random.default_rng(seed)

    def act(self, observation: dict[str, np.ndarray], env) -> np.ndarray:
        space = env.action_space
        return self._rng.uniform(space.low, space.high).astype(np.float32)


class _SurgeryPolicy:
    """Fires the angle ``LaserSurgery.plan(<name>)`` returns, at full amplitude."""

    name = ""

    def reset(self, seed: int | None = None) -> None:
        """Deterministic: nothing to seed."""

    def act(self, observation: dict[str, np.ndarray], env) -> np.ndarray:
        base = env.unwrapped
        return base.task.encode_theta(base.surgery.plan(self.name))


class PerpendicularPolicy(_SurgeryPolicy):
    """Every pulse perpendicular to the tissue block (theta = 0, v = (0, 0, -1))."""

    name = "perpendicular"


class PlannerPolicy(_SurgeryPolicy):
    """The paper's orientation planner on the current surface around the next centre."""

    name = "planner"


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

    def reset(self, seed: int | None = None) -> None:
        """Deterministic actions: nothing to seed."""

    def act(self, observation: dict[str, np.ndarray], env) -> np.ndarray:
        action, _ = self.model.predict(observation, deterministic=True)
        return np.asarray(action, dtype=np.float32)


_BY_NAME = {"random": RandomPolicy, "perpendicular": PerpendicularPolicy, "planner": PlannerPolicy}


def make_policy(spec: str) -> Policy:
    """Return the policy named by ``spec``: ``random``, ``perpendicular``, ``planner`` or ``ppo:PATH``.

    Raises:
        ConfigError: an unknown name, or ``ppo:`` without a loadable model.
    """
    if spec.startswith("ppo:"):
        return PPOPolicy(spec[len("ppo:"):])
    if spec not in _BY_NAME:
        raise ConfigError(f"unknown policy {spec!r}; choose random, perpendicular, planner or ppo:PATH")
    return _BY_NAME[spec]()
