"""``lasersim train ppo``: train stable-baselines3 PPO on ``lasersim/LaserAblation-v0`` or ``LaserResection-v0``.

The environment and its options (:data:`ENV_KWARGS`, per env id):

- ``lasersim/LaserAblation-v0`` (the default): ``arm="kinematic"`` (the IK solution set
  directly: the same tissue result as the physics arm when the IK converges, about ten
  times faster) and the default episode configuration;
- ``lasersim/LaserResection-v0``: ``split="train"`` (a new lesion of the train split drawn
  by every reset's seed), its domain randomisation as configured by default (on for the
  train split: per-episode profile amplitude +-15 % and width +-10 %, the scan's rigid
  registration error 0.1-0.3 mm, per-pulse amplitude 5 % CV and pointing 0.1 mm / 0.2 deg),
  ``arm="none"`` (the planned beam delivered, no IK: the resection env allows it, and the
  tissue result does not depend on the arm when the IK converges) and ``map_size=16`` (3 x 16^2
  map nodes instead of the default 32^2: a four times smaller first layer, so the model stays
  under 2 MB and an update costs less). :class:`~lasersim.envs.policies.PPOPolicy` rebuilds
  that observation from any resection task's view (:mod:`lasersim.envs.resection_observer`).

PPO's ``MultiInputPolicy`` on the Dict observation with rollouts of :data:`N_STEPS` pulses,
torch on one thread (the MLP is small; more threads only take cores from the env). It needs
the optional extra (``pip install torch==2.13.0 'lasersim[rl]'``).

Output, written whole or not at all (into a temporary folder beside ``--out``, then
moved into place): ``DIR/model.zip`` (``PPO.load``-able, and ``--policy ppo:DIR/model.zip``)
and ``DIR/summary.json`` (algorithm, timesteps, seed, env id, its options and the resolved
task config, hyper-parameters, wall time, episodes finished, the mean return of the first
and of the last 10 training episodes (stochastic actions), library versions).

Example::

    lasersim train ppo --timesteps 20000 --out runs/ppo
    lasersim evaluate --policy planner --policy ppo:runs/ppo/model.zip --episodes 5
    lasersim train ppo --env lasersim/LaserResection-v0 --timesteps 50000 --out runs/ppo_resection
    lasersim benchmark --split test --policy ppo:runs/ppo_resection/model.zip --seeds 1 --out runs/b
"""

from __future__ import annotations

import time

import gymnasium
import numpy as np

from lasersim.envs.gym_env import ENV_ID
from lasersim.envs.policies import require_stable_baselines3
from lasersim.envs.resection_env import ENV_ID as RESECTION_ENV_ID
from lasersim.errors import ConfigError, ParameterError

N_STEPS = 256
"""Pulses per PPO rollout (PPO's ``n_steps``)."""
HYPERPARAMETERS = {"n_steps": N_STEPS, "batch_size": 64, "n_epochs": 10, "learning_rate": 3e-4, "gamma": 0.99}
"""PPO options (the rest are stable-baselines3's defaults)."""
ENV_KWARGS = {
    ENV_ID: {"arm": "kinematic"},
    RESECTION_ENV_ID: {"arm": "none", "split": "train", "map_size": 16},
}
"""Environment options used for training, per env id (the module docstring says why)."""
TORCH_THREADS = 1
"""torch's intra-op threads while training."""


def check_env_id(env_id: str) -> str:
    """Return ``env_id`` if PPO trains on it (a key of :data:`ENV_KWARGS`).

    Raises:
        ConfigError: any other id.
    """
    if env_id not in ENV_KWARGS:
        raise ConfigError(f"--env must be one of {', '.join(ENV_KWARGS)}, got {env_id!r}")
    return env_id


def train(timesteps: int, seed: int = 0, env_id: str = ENV_ID, **env_kwargs):
    """Return ``(model, summary)`` after PPO training for ``timesteps`` environment steps on ``env_id``.

    Raises:
        ParameterError: ``timesteps < 1``.
        ConfigError: an env id not in :data:`ENV_KWARGS`, or stable-baselines3 is not installed.
    """
    check_env_id(env_id)
    if timesteps < 1:
        raise ParameterError(f"timesteps must be >= 1, got {timesteps}")
    sb3 = require_stable_baselines3()
    import torch
    from stable_baselines3.common.monitor import Monitor

    kwargs = {**ENV_KWARGS[env_id], **env_kwargs}
    torch.set_num_threads(TORCH_THREADS)
    env = Monitor(gymnasium.make(env_id, **kwargs))
    env.reset(seed=seed)
    start = time.perf_counter()
    try:
        model = sb3.PPO("MultiInputPolicy", env, seed=seed, device="cpu", verbose=0, **HYPERPARAMETERS)
        model.learn(total_timesteps=timesteps)
    finally:
        env.close()
    returns = env.get_episode_rewards()
    summary = {
        "algorithm": "ppo",
        "env_id": env_id,
        "env_kwargs": kwargs,
        "task_config": env.unwrapped.task.config.to_dict(),
        "randomized": getattr(env.unwrapped.task, "randomized", None),
        "timesteps": int(model.num_timesteps),
        "timesteps_requested": int(timesteps),
        "seed": int(seed),
        "hyperparameters": HYPERPARAMETERS,
        "torch_threads": TORCH_THREADS,
        "wall_s": time.perf_counter() - start,
        "episodes_finished": len(returns),
        "episode_return_first10_mean": float(np.mean(returns[:10])) if returns else None,
        "episode_return_last10_mean": float(np.mean(returns[-10:])) if returns else None,
        "stable_baselines3_version": sb3.__version__,
        "torch_version": torch.__version__,
    }
    return model, summary
