"""``lasersim bench env``: steps per second of ``lasersim/LaserAblation-v0``.

For ``arm="physics"`` and ``arm="kinematic"``: one environment, and a 2-environment
``gymnasium.make_vec`` vector env (``async``: one worker process per env, i.e. per core
here; ``AutoresetMode.SAME_STEP`` so that every step fires a pulse), stepped with the
perpendicular action (theta = 0: the figure is the env's own cost, i.e. IK, arm, ray
cast, carving, contour cost and observation, without a planner). A timed run is
:data:`EPISODES` whole episodes of the default raster per env (resets included, so every
run holds the same mix of long first moves and short raster steps); each figure is the
best of :data:`REPEATS` runs (``lasersim.benchmarking.best_of``) and counts the steps of
all envs. Aims on the 2-core machine: >= 30 steps/s with physics, >= 300 kinematic.
"""

from __future__ import annotations

import gymnasium
import numpy as np

from lasersim.benchmarking import best_of
from lasersim.envs.gym_env import ENV_ID

EPISODES = {"physics": 2, "kinematic": 4}
"""Whole episodes per env in one timed run, per arm mode."""
REPEATS = 3
"""Timed runs per figure (the best counts)."""


def _stepper(env, n_steps: int):
    """Return a callable that steps ``env`` (single or vector) ``n_steps`` times, resetting at episode ends."""
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    vector = isinstance(env, gymnasium.vector.VectorEnv)
    env.reset(seed=0)

    def run() -> None:
        for _ in range(n_steps):
            _, _, terminated, truncated, _ = env.step(action)
            if not vector and (terminated or truncated):
                env.reset()

    return run


def steps_per_second(arm: str, num_envs: int = 1) -> float:
    """Return env steps per second (all envs counted) for ``arm`` with ``num_envs`` envs."""
    if num_envs == 1:
        env = gymnasium.make(ENV_ID, arm=arm)
        n_pulses = env.unwrapped.surgery.n_pulses
    else:
        env = gymnasium.make_vec(
            ENV_ID,
            num_envs=num_envs,
            vectorization_mode="async",
            vector_kwargs={"autoreset_mode": gymnasium.vector.AutoresetMode.SAME_STEP},
            arm=arm,
        )
        n_pulses = env.get_attr("n_pulses")[0]
    try:
        n_steps = EPISODES[arm] * n_pulses
        seconds = best_of(_stepper(env, n_steps), repeats=REPEATS, warmup=1)
    finally:
        env.close()
    return n_steps * num_envs / seconds
