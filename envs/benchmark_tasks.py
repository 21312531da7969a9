r"""The tasks of ``lasersim benchmark``: one (policy, lesion, seed) episode each, from plain data to plain data.

:func:`benchmark_tasks` lists every (policy, lesion, seed) of a run in a fixed order (policies as
given, lesions in split order, seeds ascending); :func:`run_task` runs one, in whatever process
a backend puts it, by building its own surgery and resection task from the
:class:`BenchmarkTask`'s fields. Nothing depends on the worker, the process or the order of
execution, so every backend and worker count gives the same episodes.

The episode seed is :func:`episode_seed`: :math:`s = \mathrm{SeedSequence}([S_B,
\mathrm{crc32}(\mathrm{lesion}), k])` for seed index :math:`k` (:math:`S_B` =
:data:`BENCHMARK_STREAM`). It leaves the policy out on purpose: every policy meets the same
randomised tissue, registration error and pulse noise on a given (lesion, k), so the policies are
compared on common random numbers (closed loop against open loop on the same draws); the lesion
name decorrelates the draws of different lesions.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np

from lasersim.resection_metrics import METRIC_KEYS
from lasersim.signals import raise_if_interrupted
from lasersim.units import MM_PER_M

BENCHMARK_STREAM = 12
"""First SeedSequence entropy word of the benchmark's episode seeds."""
EPISODE_KEYS = (*METRIC_KEYS, "n_pulses", "procedure_s", "wall_s")
"""The metrics each episode reports (the resection metrics, pulses fired, the procedure time of
:mod:`lasersim.envs.procedure_time` and the episode's wall time, s)."""


@dataclass(frozen=True)
class BenchmarkTask:
    """One episode of the benchmark, as plain data (picklable, sent to any worker).

    Attributes:
        policy: The policy spec (:func:`~lasersim.policy_registry.make_policy`).
        lesion: The lesion name (a test-manifest name or ``train_SEED``).
        seed: The seed index k (0 .. K-1).
        split: ``"train"`` or ``"test"``.
        randomize: Domain randomisation of the resection task on or off.
        budget_factor: The task's ``budget_factor`` (pulse budget scale), or None for its default.
    """

    policy: str
    lesion: str
    seed: int
    split: str
    randomize: bool
    budget_factor: float | None = None

    @property
    def episode_seed(self) -> int:
        """The reset seed of this episode (:func:`episode_seed`)."""
        return episode_seed(self.lesion, self.seed)


def episode_seed(lesion: str, seed: int) -> int:
    """Return the episode seed of ``(lesion, seed)`` (module docstring), a 32-bit integer."""
    sequence = np.random.SeedSequence([BENCHMARK_STREAM, zlib.crc32(lesion.encode("utf-8")), int(seed)])
    return int(sequence.generate_state(1)[0])


def benchmark_tasks(policies, lesions, seeds: int, split: str, randomize: bool,
                    budget_factor: float | None = None) -> list[BenchmarkTask]:
    """Return every (policy, lesion, seed) task in the run's order (policies, then lesions, then seeds)."""
    return [BenchmarkTask(policy, lesion, k, split, randomize, budget_factor)
            for policy in policies for lesion in lesions for k in range(seeds)]


def task_key(task: BenchmarkTask) -> dict:
    """The fields that identify a task's episode (and its seed) in results.json."""
    return {"policy": task.policy, "lesion": task.lesion, "seed": task.seed, "episode_seed": task.episode_seed}


def run_task(task: BenchmarkTask) -> dict:
    """Run one episode; return plain data: the task's key, ``status`` and the metrics or the error.

    ``{"status": "ok", <EPISODE_KEYS>, "section": ...}`` on success (``section``: the final
    cross-section through the lesion's middle row, mm, for the figures), or ``{"status":
    "error", "error": {"type", "message"}}`` when the episode raised: one failing
    episode never loses the others.
    """
    from lasersim.envs.resect_command import run_resection
    from lasersim.envs.resection_task import ResectionTask
    from lasersim.envs.surgery import LaserSurgery
    from lasersim.policy_registry import make_policy

    result = task_key(task)
    config = {"randomize": task.randomize}
    if task.budget_factor is not None:
        config["budget_factor"] = task.budget_factor
    try:
        surgery = LaserSurgery(arm="kinematic", render=False)
        try:
            resection = ResectionTask(surgery, config, split=task.split)
            summary, _ = run_resection(resection, make_policy(task.policy), task.episode_seed, task.lesion)
            section = cross_section(resection)
        finally:
            surgery.close()
    except Exception as exc:  # reported with the episode, the other episodes carry on
        raise_if_interrupted()  # unless it is a signal's exception come out wrapped: the run stops now
        return {**result, "status": "error",
                "error": {"type": type(exc).__name__, "message": str(exc)}}
    return {**result, "status": "ok", **{key: summary[key] for key in EPISODE_KEYS}, "section": section}


def cross_section(task) -> dict[str, list[float]]:
    """The middle row of a resection task's metrics window: x, and pristine, boundary, final z, mm (tissue frame)."""
    target, tissue = task.target, task.surgery.tissue
    rows, cols = target.window
    middle = rows.start + (rows.stop - rows.start) // 2
    top = target.top
    pristine = tissue.pristine[middle, cols]
    boundary = pristine - target.grid.reach[(rows.stop - rows.start) // 2]
    return {
        "y_mm": float((tissue.y[middle] - top[1]) * MM_PER_M),
        "x_mm": ((tissue.x[cols] - top[0]) * MM_PER_M).tolist(),
        "pristine_mm": ((pristine - top[2]) * MM_PER_M).tolist(),
        "boundary_mm": ((boundary - top[2]) * MM_PER_M).tolist(),
        "final_mm": ((tissue.heights[middle, cols] - top[2]) * MM_PER_M).tolist(),
    }


__all__ = ["BENCHMARK_STREAM", "EPISODE_KEYS", "BenchmarkTask", "benchmark_tasks", "episode_seed", "run_task",
           "task_key"]
