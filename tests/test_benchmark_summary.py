"""Tests of the benchmark's ordering, medians/IQRs and table (lasersim.envs.benchmark_summary)."""

from __future__ import annotations

import random

import pytest

from lasersim.envs.benchmark_summary import benchmark_table, sorted_results, summarize
from lasersim.envs.benchmark_tasks import EPISODE_KEYS, benchmark_tasks


def _episode(policy, lesion, seed, value, critical=0.0):
    return {"policy": policy, "lesion": lesion, "seed": seed, "status": "ok",
            **dict.fromkeys(EPISODE_KEYS, float(value)), "critical_mm3": critical}


def test_sorted_results_restores_task_order_from_any_completion_order():
    tasks = benchmark_tasks(["q", "p"], ["b", "a"], 3, "train", False)
    results = [{"policy": t.policy, "lesion": t.lesion, "seed": t.seed} for t in tasks]
    shuffled = results[:]
    random.Random(0).shuffle(shuffled)
    assert sorted_results(shuffled, tasks) == results


def test_summary_quartiles_failures_and_critical_counts_by_hand():
    episodes = [_episode("p", "l", k, v, critical=c) for k, (v, c) in enumerate([(4, 0.0), (1, 0.2), (3, 0.0), (2, 0.0)])]
    episodes.append({"policy": "p", "lesion": "l", "seed": 4, "status": "error",
                     "error": {"type": "RuntimeError", "message": "x"}})
    episodes.append({"policy": "q", "lesion": "l", "seed": 0, "status": "error",
                     "error": {"type": "RuntimeError", "message": "y"}})
    summary = summarize(episodes, ["p", "q"])
    p = summary["p"]
    assert (p["episodes"], p["failed"], p["critical_failures"]) == (5, 1, 1)
    # values 1, 2, 3, 4: median 2.5, linear quartiles 1.75 and 3.25
    assert p["metrics"]["completeness"] == pytest.approx({"median": 2.5, "q25": 1.75, "q75": 3.25, "iqr": 1.5})
    assert p["metrics"]["critical_mm3"]["median"] == pytest.approx(0.0)
    assert summary["q"]["failed"] == 1 and summary["q"]["metrics"]["completeness"]["median"] is None
    table = benchmark_table(summary, "test", True, 3, 8).splitlines()
    assert "test split, randomisation on" in table[0] and "8 lesions x 3 seeds" in table[0]
    rows = [line for line in table if line.startswith("| `")]
    assert len(rows) == 2
    cells = [c.strip() for c in rows[0].strip("|").split("|")]
    assert cells == ["`p`", "2.500", "2.50", "2.50", "2.500", "2.500", "2", "2.5", "1 / 4", "2.5", "1 / 5"]
    assert [c.strip() for c in rows[1].strip("|").split("|")][1] == "-"
    assert "randomisation off" in benchmark_table(summary, "train", False, 1, 2)
