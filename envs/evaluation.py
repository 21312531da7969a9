"""``lasersim evaluate``: compare policies on ``lasersim/LaserAblation-v0``.

A policy is any spec :func:`lasersim.policy_registry.make_policy` takes (a registered
name, ``ppo:PATH``, or ``module.path:ClassName``); it acts on the env's read-only view of
the surgery (``env.unwrapped.view``) and its command is fired as is. Every policy runs
the same ``--episodes K`` episodes, seeded ``seed, seed + 1, ...``
(the env's ``reset(seed=...)`` and the policy's ``reset(seed=...)``), on one
environment with the default configuration and ``arm="physics"``. Per policy it
reports the mean and standard deviation (over episodes, ddof = 0) of the return,
the removed target volume (mm^3), the over-cut volume (mm^3) and the episode wall
time (s): a table, or with ``--json`` one object keyed by policy.

Example::

    lasersim evaluate --policy random --policy perpendicular --policy planner --episodes 5 --json
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import gymnasium
import numpy as np

from lasersim.benchmarking import format_figure
from lasersim.envs.gym_env import ENV_ID
from lasersim.policy import Policy
from lasersim.policy_registry import make_policy
from lasersim.errors import ConfigError, ParameterError

METRICS = ("return", "removed_target_mm3", "overcut_mm3", "wall_s")
"""Per-episode figures of :func:`run_episode`, in the order of the table."""


def run_episode(policy: Policy, env: gymnasium.Env, seed: int) -> dict[str, float]:
    """Run one seeded episode to its end; return its :data:`METRICS` and its pulse count."""
    start = time.perf_counter()
    observation, _ = env.reset(seed=seed)
    policy.reset(seed=seed)
    figures = {"return": 0.0, "removed_target_mm3": 0.0, "overcut_mm3": 0.0, "n_pulses": 0}
    done = False
    view = env.unwrapped.view
    while not done:
        observation, reward, terminated, truncated, info = env.step(policy.act(view))
        figures["return"] += reward
        figures["removed_target_mm3"] += info["removed_target_mm3"]
        figures["overcut_mm3"] += info["overcut_mm3"]
        figures["n_pulses"] += 1
        done = terminated or truncated
    figures["wall_s"] = time.perf_counter() - start
    return figures


def evaluate(policy: Policy, env: gymnasium.Env, episodes: int, seed: int = 0) -> dict[str, object]:
    """Return ``<metric>_mean`` / ``<metric>_std`` over ``episodes`` seeded episodes, and the per-episode lists.

    Raises:
        ParameterError: ``episodes < 1``.
    """
    if episodes < 1:
        raise ParameterError(f"episodes must be >= 1, got {episodes}")
    runs = [run_episode(policy, env, seed + k) for k in range(episodes)]
    summary: dict[str, object] = {"episodes": episodes, "n_pulses": runs[0]["n_pulses"]}
    for metric in METRICS:
        values = np.array([run[metric] for run in runs])
        summary[f"{metric}_mean"] = float(values.mean())
        summary[f"{metric}_std"] = float(values.std())
    summary["per_episode"] = {metric: [float(run[metric]) for run in runs] for metric in METRICS}
    return summary


def compare(specs: Sequence[str | Policy], episodes: int, seed: int = 0, **env_kwargs) -> dict[str, dict[str, object]]:
    """Evaluate each policy (a spec for :func:`~lasersim.policy_registry.make_policy`, or a policy) on one env.

    The results are keyed by the spec (a policy object: by its name).

    Raises:
        ConfigError: an unknown or repeated policy, or a PPO model that cannot be loaded.
        ParameterError: ``episodes < 1``.
    """
    names = [spec if isinstance(spec, str) else str(getattr(spec, "name", type(spec).__name__)) for spec in specs]
    if len(set(names)) != len(names):
        raise ConfigError(f"each --policy may be given once, got {names}")
    if episodes < 1:
        raise ParameterError(f"episodes must be >= 1, got {episodes}")
    policies = {name: make_policy(spec) for name, spec in zip(names, specs)}
    env = gymnasium.make(ENV_ID, **env_kwargs)
    try:
        return {name: evaluate(policy, env, episodes, seed) for name, policy in policies.items()}
    finally:
        env.close()


def format_table(results: dict[str, dict[str, object]]) -> str:
    """Return the comparison as an aligned text table (mean +- std per metric)."""
    header = ["policy", *METRICS]
    rows = [header]
    for spec, summary in results.items():
        cells = [spec]
        for metric in METRICS:
            cells.append(f"{format_figure(summary[f'{metric}_mean'])} +- {format_figure(summary[f'{metric}_std'])}")
        rows.append(cells)
    widths = [max(len(row[i]) for row in rows) for i in range(len(header))]
    return "\n".join("  ".join(cell.ljust(width) for cell, width in zip(row, widths)).rstrip() for row in rows)
