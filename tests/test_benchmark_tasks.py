"""Tests of the benchmark's task list, episode seeds and single-task runner (lasersim.envs.benchmark_tasks)."""

from __future__ import annotations

import zlib

import numpy as np
import pytest

from lasersim.envs.benchmark_tasks import (
    BENCHMARK_STREAM,
    EPISODE_KEYS,
    BenchmarkTask,
    benchmark_tasks,
    episode_seed,
    run_task,
)


def test_task_order_and_seeds_depend_on_lesion_and_seed_only():
    tasks = benchmark_tasks(["b", "a"], ["train_3", "train_1"], 2, "train", True, 0.5)
    assert [(t.policy, t.lesion, t.seed) for t in tasks] == [
        (p, lesion, k) for p in ("b", "a") for lesion in ("train_3", "train_1") for k in (0, 1)]
    # common random numbers: every policy meets the same episode seed on a (lesion, seed)
    by_key = {}
    for t in tasks:
        by_key.setdefault((t.lesion, t.seed), set()).add(t.episode_seed)
    assert all(len(seeds) == 1 for seeds in by_key.values())
    assert len({seeds.pop() for seeds in by_key.values()}) == 4  # lesions and seeds decorrelated
    # the documented SeedSequence, recomputed by hand
    words = [BENCHMARK_STREAM, zlib.crc32(b"train_3"), 1]
    assert episode_seed("train_3", 1) == int(np.random.SeedSequence(words).generate_state(1)[0])


def test_run_task_is_deterministic_and_carves_only_downwards():
    task = BenchmarkTask("raster_perpendicular", "train_1", 0, "train", True, 0.2)
    first, second = run_task(task), run_task(task)
    assert first["status"] == "ok" and set(EPISODE_KEYS) <= set(first)
    strip = lambda r: {k: v for k, v in r.items() if k != "wall_s"}  # noqa: E731
    assert strip(first) == strip(second)  # bit for bit, fresh env each time
    assert first["episode_seed"] == episode_seed("train_1", 0) and first["n_pulses"] >= 1
    section = first["section"]
    final, pristine, boundary = (np.array(section[k]) for k in ("final_mm", "pristine_mm", "boundary_mm"))
    assert len(section["x_mm"]) == len(final) > 10
    assert np.all(final <= pristine + 1e-12) and np.all(boundary <= pristine + 1e-12)
    assert np.any(final < pristine - 0.1)  # something was cut on the middle row


def test_run_task_reports_an_unknown_policy_as_its_error():
    result = run_task(BenchmarkTask("no_such_policy", "train_1", 0, "train", False, 0.2))
    assert result["status"] == "error" and result["error"]["type"] == "ConfigError"
    assert "no_such_policy" in result["error"]["message"] and "completeness" not in result
