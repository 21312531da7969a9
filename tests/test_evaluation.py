"""Tests of lasersim.envs.evaluation: ``lasersim evaluate`` and its comparison table."""

from __future__ import annotations

import json

import pytest

from lasersim.cli import main
from lasersim.envs.evaluation import METRICS, compare, format_table

SHORT = {"raster_size": [2.4e-3, 1.2e-3]}


def test_compare_summarises_seeded_episodes():
    results = compare(["perpendicular", "random"], episodes=2, seed=3, config=SHORT, arm="kinematic")
    assert list(results) == ["perpendicular", "random"]
    for summary in results.values():
        assert summary["episodes"] == 2 and summary["n_pulses"] == 6
        for metric in METRICS:
            values = summary["per_episode"][metric]
            assert len(values) == 2
            assert summary[f"{metric}_mean"] == pytest.approx(sum(values) / 2)
            assert summary[f"{metric}_std"] == pytest.approx(abs(values[0] - values[1]) / 2)
        for ret, target, overcut in zip(*(summary["per_episode"][m] for m in METRICS[:3])):
            assert ret == pytest.approx(target - 5.0 * overcut)  # the env's default over-cut weight
    # a deterministic policy on an unjittered raster: every episode is the same
    assert results["perpendicular"]["return_std"] == 0.0
    assert results["random"]["return_std"] > 0.0
    table = format_table(results)
    assert table.splitlines()[0].split() == ["policy", *METRICS]
    assert "perpendicular" in table and "+-" in table


def test_cli_json_is_keyed_by_policy(capsys):
    assert main(["evaluate", "--policy", "perpendicular", "--episodes", "1", "--json"]) == 0
    results = json.loads(capsys.readouterr().out)
    assert list(results) == ["perpendicular"]
    assert results["perpendicular"]["removed_target_mm3_mean"] > 0.0
    assert results["perpendicular"]["overcut_mm3_mean"] > 0.0  # the default boundary is hit head-on


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--policy", "greedy"], "unknown policy"),
        (["--policy", "random", "--policy", "random"], "once"),
        (["--policy", "random", "--episodes", "0"], "episodes"),
        (["--policy", "ppo:/nonexistent.zip"], "no PPO model"),
    ],
)
def test_cli_bad_input_is_one_line_and_exit_2(capsys, argv, message):
    assert main(["evaluate", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
