r"""``lasersim train ppo``: train stable-baselines3 PPO on ``lasersim/LaserAblation-v0`` or ``LaserResection-v0``.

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

On the resection env, :data:`RESECTION_SETTINGS` change the training only (the env, its
action and reward are the same): with a plain Gaussian a mean amplitude below the box's -1 is a
dead zone (every sample clipped to -1 fires a pulse that cuts nothing, the same reward: no
gradient brings it back; a model trained so learnt to fire nothing). So the actions are
squashed, :math:`a = \tanh(u)`, :math:`u` Gaussian with state-dependent noise
(stable-baselines3's gSDE, ``log_std_init``), which has no flat region, and ``PPO.predict``
returns the squashed mean, so ``ppo:PATH`` needs no mapping of its own; the mean amplitude
starts at the fraction ``amplitude_init`` of the nominal depth (:func:`set_mean_action`:
shallow first pulses, whose over-cut costs little); rewards are scaled by a running estimate
of the return's spread (``VecNormalize``, rewards only: the observations, and so the saved
model, are the env's own); ``gamma`` is short, a pulse's reward being mostly its own.

Output, written whole or not at all (into a temporary folder beside ``--out``, then
moved into place): ``DIR/model.zip`` (``PPO.load``-able, and ``--policy ppo:DIR/model.zip``)
and ``DIR/summary.json`` (algorithm, timesteps, seed, env id, its options and the resolved
task config, hyper-parameters and settings, wall time, episodes finished, the mean return of the
first and of the last 10 training episodes and the return curve (:func:`return_curve`; stochastic
actions, the env's unscaled reward), library versions).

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
from lasersim.envs.resection_task import ResectionTask
from lasersim.errors import ConfigError, ParameterError

N_STEPS = 256
"""Pulses per PPO rollout (PPO's ``n_steps``)."""
HYPERPARAMETERS = {"n_steps": N_STEPS, "batch_size": 64, "n_epochs": 10, "learning_rate": 3e-4, "gamma": 0.99}
"""PPO options (the rest are stable-baselines3's defaults)."""
RESECTION_SETTINGS = {"hyperparameters": {"gamma": 0.5}, "use_sde": True, "squash_output": True, "log_std_init": -2.5, "amplitude_init": 0.05,
                      "normalize_reward": True}
"""PPO settings on the resection env, beyond :data:`HYPERPARAMETERS` (the module docstring says why)."""
ENV_KWARGS = {
    ENV_ID: {"arm": "kinematic"},
    RESECTION_ENV_ID: {"arm": "none", "split": "train", "map_size": 16},
}
"""Environment options used for training, per env id (the module docstring says why)."""
TORCH_THREADS = 1
"""torch's intra-op threads while training."""
CURVE_POINTS = 10
"""Windows of the summary's training return curve."""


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
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    kwargs = {**ENV_KWARGS[env_id], **env_kwargs}
    settings, hyperparameters = ppo_settings(env_id)
    torch.set_num_threads(TORCH_THREADS)
    monitor = Monitor(gymnasium.make(env_id, **kwargs))
    monitor.reset(seed=seed)
    env = monitor
    if settings.get("normalize_reward"):  # rewards only: the model sees the env's own observations
        env = VecNormalize(DummyVecEnv([lambda: monitor]), norm_obs=False, norm_reward=True,
                           gamma=hyperparameters["gamma"])
    start = time.perf_counter()
    try:
        model = build_model(env, env_id, seed)
        model.learn(total_timesteps=timesteps)
    finally:
        env.close()
    returns, lengths = monitor.get_episode_rewards(), monitor.get_episode_lengths()
    summary = {
        "algorithm": "ppo",
        "env_id": env_id,
        "env_kwargs": kwargs,
        "task_config": monitor.unwrapped.task.config.to_dict(),
        "randomized": getattr(monitor.unwrapped.task, "randomized", None),
        "timesteps": int(model.num_timesteps),
        "timesteps_requested": int(timesteps),
        "seed": int(seed),
        "hyperparameters": hyperparameters,
        "settings": settings,
        "torch_threads": TORCH_THREADS,
        "wall_s": time.perf_counter() - start,
        "episodes_finished": len(returns),
        "episode_return_first10_mean": float(np.mean(returns[:10])) if returns else None,
        "episode_return_last10_mean": float(np.mean(returns[-10:])) if returns else None,
        "return_curve": return_curve(returns, lengths),
        "stable_baselines3_version": sb3.__version__,
        "torch_version": torch.__version__,
    }
    return model, summary


def ppo_settings(env_id: str) -> tuple[dict, dict]:
    """Return ``(settings, hyperparameters)`` of PPO on ``env_id``: :data:`RESECTION_SETTINGS` or none, and
    :data:`HYPERPARAMETERS` with the settings' overrides."""
    settings = RESECTION_SETTINGS if env_id == RESECTION_ENV_ID else {}
    return settings, {**HYPERPARAMETERS, **settings.get("hyperparameters", {})}


def build_model(env, env_id: str, seed: int = 0):
    """Return the untrained PPO model :func:`train` trains on ``env`` (the settings of ``env_id`` applied)."""
    sb3 = require_stable_baselines3()
    settings, options = ppo_settings(env_id)
    if settings.get("use_sde"):
        options["use_sde"] = True
        options["policy_kwargs"] = {"squash_output": settings["squash_output"], "log_std_init": settings["log_std_init"]}
    model = sb3.PPO("MultiInputPolicy", env, seed=seed, device="cpu", verbose=0, **options)
    if "amplitude_init" in settings:
        set_mean_action(model, ResectionTask.action_dim - 1, 2.0 * settings["amplitude_init"] - 1.0)
    return model


def set_mean_action(model, index: int, action: float) -> None:
    r"""Set the bias of the policy's mean-action layer so that action ``index`` starts near ``action`` in (-1, 1).

    With a squashed output the mean action is :math:`\tanh(W z + b)`; the bias is set to
    :math:`\operatorname{atanh}(a)` and the row of W scaled down 100 x, so the initial mean is
    ``action`` up to 1 % of the untrained layer's spread, whatever the features z.
    """
    import torch

    layer = model.policy.action_net
    with torch.no_grad():
        layer.weight[index] *= 0.01
        layer.bias[index] = float(np.arctanh(action)) if model.policy.squash_output else action


def return_curve(returns: list[float], lengths: list[int], points: int = CURVE_POINTS) -> list[dict[str, float]]:
    """The training return curve: ``points`` windows of consecutive episodes, each its last timestep and mean return."""
    if not returns:
        return []
    ends = np.cumsum(lengths)
    return [{"timesteps": int(ends[window[-1]]), "episodes": int(window.size),
             "mean_return": float(np.mean(np.asarray(returns)[window]))}
            for window in np.array_split(np.arange(len(returns)), min(points, len(returns)))]
