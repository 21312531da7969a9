"""Tests of lasersim.envs.bench_env: the figures exist and count what they say (speed itself is not tested)."""

from __future__ import annotations

import json

import gymnasium
import numpy as np

from lasersim.cli import main
from lasersim.envs import bench_env
from lasersim.envs.gym_env import ENV_ID


def test_stepper_runs_whole_episodes_through_resets():
    env = gymnasium.make(ENV_ID, arm="kinematic", config={"raster_size": [2.4e-3, 1.2e-3]})
    run = bench_env._stepper(env, 2 * env.unwrapped.n_pulses + 1)
    run()  # 2 episodes and one step: needs the reset after each termination (else ResetNeeded)
    assert env.unwrapped.surgery.pulse_index == 1
    env.close()


def test_bench_env_prints_one_json_object(capsys, monkeypatch):
    monkeypatch.setattr(bench_env, "EPISODES", {"physics": 1, "kinematic": 1})
    monkeypatch.setattr(bench_env, "REPEATS", 1)
    assert main(["bench", "env", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report.pop("benchmark") == "env"
    assert sorted(report) == sorted(
        f"{arm}{kind}_steps_per_s" for arm in ("physics", "kinematic") for kind in ("", "_vec2_async")
    )
    assert all(np.isfinite(value) and value > 0 for value in report.values())
