"""``lasersim soak``: run the gym env for many steps and watch speed, memory and finiteness.

``lasersim soak --steps N [--arm kinematic|physics] [--seed S] [--json]`` steps one
``lasersim/LaserAblation-v0`` for ``N`` steps with seeded random actions (the action space's
own sampler), resetting when an episode ends and also at random (probability
:data:`RESET_PROBABILITY` per step), with reset seeds drawn from the same generator. It reports

* ``steps_per_s``: steps (resets included) per wall second;
* ``rss_mb_start``, ``rss_mb_end``: resident memory after the first reset and at the end, MB;
* ``rss_slope_mb_per_1000_steps``: least-squares slope of the resident memory sampled every
  :data:`RSS_EVERY` steps (after the first sample, i.e. past the warm-up), MB per 1000 steps;
* ``nonfinite_observations``, ``nonfinite_rewards``, ``nonfinite_heights``: counts of NaN or
  infinite values in the observations, the rewards and the tissue heightfield, all 0 in a sound
  run (the exit code is 1 otherwise).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import time

import gymnasium
import numpy as np

from lasersim.envs.gym_env import ENV_ID
from lasersim.errors import ParameterError

RESET_PROBABILITY = 0.01
"""Chance of a reset in mid-episode after each step."""

RSS_EVERY = 250
"""Steps between resident-memory samples."""


def resident_mb() -> float:
    """Resident memory of this process, MB (``/proc/self/statm``; the peak from ``getrusage`` elsewhere)."""
    try:
        with open("/proc/self/statm") as handle:
            return int(handle.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6
    except OSError:
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3


def _nonfinite(observation: dict) -> int:
    return int(sum(np.size(value) - np.isfinite(value).sum() for value in observation.values()))


def soak(steps: int, arm: str = "kinematic", seed: int = 0) -> dict:
    """Run the soak of the module docstring; return its report.

    Raises:
        ParameterError: ``steps < 1``.
        ConfigError: an unknown ``arm``.
    """
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
        raise ParameterError(f"--steps must be an integer >= 1, got {steps!r}")
    rng = np.random.default_rng(seed)
    env = gymnasium.make(ENV_ID, arm=arm)
    try:
        env.action_space.seed(int(rng.integers(2**31 - 1)))
        surgery = env.unwrapped.surgery
        observation, _ = env.reset(seed=int(rng.integers(2**31 - 1)))
        counts = {"observations": _nonfinite(observation), "rewards": 0, "heights": 0}
        samples, resets = [(0, resident_mb())], 1
        start = time.perf_counter()
        for step in range(1, steps + 1):
            observation, reward, terminated, truncated, _ = env.step(env.action_space.sample())
            counts["observations"] += _nonfinite(observation)
            counts["rewards"] += int(not np.isfinite(reward))
            counts["heights"] += int(np.size(surgery.tissue.heights) - np.isfinite(surgery.tissue.heights).sum())
            if terminated or truncated or rng.random() < RESET_PROBABILITY:
                observation, _ = env.reset(seed=int(rng.integers(2**31 - 1)))
                counts["observations"] += _nonfinite(observation)
                resets += 1
            if step % RSS_EVERY == 0 or step == steps:
                samples.append((step, resident_mb()))
        wall = time.perf_counter() - start
    finally:
        env.close()
    at, rss = np.array(samples).T
    slope = float(np.polyfit(at[1:], rss[1:], 1)[0] * 1000) if len(samples) > 2 else 0.0
    return {
        "arm": arm,
        "seed": seed,
        "steps": steps,
        "resets": resets,
        "wall_s": wall,
        "steps_per_s": steps / wall,
        "rss_mb_start": float(rss[0]),
        "rss_mb_end": float(rss[-1]),
        "rss_slope_mb_per_1000_steps": slope,
        **{f"nonfinite_{key}": value for key, value in counts.items()},
    }


def run(args: argparse.Namespace) -> int:
    """``lasersim soak``: print the report (one JSON object with ``--json``); exit 1 on any non-finite value."""
    report = soak(args.steps, args.arm, args.seed)
    if args.json:
        print(json.dumps(report))
    else:
        print(f"lasersim soak: {report['steps']} steps ({report['arm']} arm, {report['resets']} resets) at "
              f"{report['steps_per_s']:.0f} steps/s; RSS {report['rss_mb_start']:.0f} -> {report['rss_mb_end']:.0f} MB "
              f"({report['rss_slope_mb_per_1000_steps']:+.2f} MB per 1000 steps); non-finite observations "
              f"{report['nonfinite_observations']}, rewards {report['nonfinite_rewards']}, "
              f"heights {report['nonfinite_heights']}")
    bad = report["nonfinite_observations"] + report["nonfinite_rewards"] + report["nonfinite_heights"]
    return 1 if bad else 0
