"""``lasersim train ppo``: train stable-baselines3 PPO on ``lasersim/LaserAblation-v0``.

Training uses ``arm="kinematic"`` (the IK solution set directly: the same tissue
result as the physics arm when the IK converges, about ten times faster), the
default episode configuration, and PPO's ``MultiInputPolicy`` on the Dict
observation with rollouts of :data:`N_STEPS` pulses. It needs the optional extra
(``pip install torch==2.13.0 'lasersim[rl]'``).

Output, written whole or not at all (into a temporary folder beside ``--out``, then
moved into place): ``DIR/model.zip`` (``PPO.load``-able, and ``lasersim evaluate
--policy ppo:DIR/model.zip``) and ``DIR/summary.json`` (algorithm, timesteps, seed,
env id and options, hyper-parameters, wall time, episodes finished, the mean return of
the first and of the last 10 training episodes (stochastic actions), library versions).

Example::

    lasersim train ppo --timesteps 20000 --out runs/ppo
    lasersim evaluate --policy planner --policy ppo:runs/ppo/model.zip --episodes 5
"""

from __future__ import annotations

import time

import gymnasium
import numpy as np

from lasersim.envs.gym_env import ENV_ID
from lasersim.envs.policies import require_stable_baselines3
from lasersim.errors import ParameterError

N_STEPS = 256
"""Pulses per PPO rollout (PPO's ``n_steps``)."""
HYPERPARAMETERS = {"n_steps": N_STEPS, "batch_size": 64, "n_epochs": 10, "learning_rate": 3e-4, "gamma": 0.99}
"""PPO options (the rest are stable-baselines3's defaults)."""
ENV_KWARGS = {"arm": "kinematic"}
"""Environment options used for training."""


def train(timesteps: int, seed: int = 0, **env_kwargs):
    """Return ``(model, summary)`` after PPO training for ``timesteps`` environment steps.

    Raises:
        ParameterError: ``timesteps < 1``.
        ConfigError: stable-baselines3 is not installed.
    """
    if timesteps < 1:
        raise ParameterError(f"timesteps must be >= 1, got {timesteps}")
    sb3 = require_stable_baselines3()
    import torch
    from stable_baselines3.common.monitor import Monitor

    kwargs = {**ENV_KWARGS, **env_kwargs}
    env = Monitor(gymnasium.make(ENV_ID, **kwargs))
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
        "env_id": ENV_ID,
        "env_kwargs": kwargs,
        "timesteps": int(model.num_timesteps),
        "timesteps_requested": int(timesteps),
        "seed": int(seed),
        "hyperparameters": HYPERPARAMETERS,
        "wall_s": time.perf_counter() - start,
        "episodes_finished": len(returns),
        "episode_return_first10_mean": float(np.mean(returns[:10])) if returns else None,
        "episode_return_last10_mean": float(np.mean(returns[-10:])) if returns else None,
        "stable_baselines3_version": sb3.__version__,
        "torch_version": torch.__version__,
    }
    return model, summary
