"""``lasersim soak``: the report's figures, its NaN/inf counters (which must see injected NaNs) and bad input."""

import json

import numpy as np
import pytest

from lasersim.cli import main
from lasersim.envs import soak as soak_module
from lasersim.envs.gym_env import LaserAblationEnv


def test_a_short_soak_reports_finite_figures_and_resets(capsys):
    assert main(["soak", "--steps", "60", "--seed", "3", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["steps"] == 60 and report["arm"] == "kinematic" and report["seed"] == 3
    assert report["resets"] >= 2  # the default raster has 36 pulses: at least one episode ended
    assert report["nonfinite_observations"] == report["nonfinite_rewards"] == report["nonfinite_heights"] == 0
    assert report["steps_per_s"] > 0 and report["rss_mb_end"] > 0
    assert np.isfinite(report["rss_slope_mb_per_1000_steps"])


@pytest.mark.filterwarnings("ignore::UserWarning")  # gymnasium's env checker sees the injected NaNs too
def test_the_counters_see_non_finite_values(monkeypatch, capsys):
    step = LaserAblationEnv.step
    corrupt_heights = []

    def poisoned(self, action):
        observation, reward, terminated, truncated, info = step(self, action)
        observation["progress"] = np.full_like(observation["progress"], np.nan)
        if corrupt_heights:  # behind the read-only view; the next pulse could not carve it
            self.surgery.tissue._heights[0, :2] = np.inf
        return observation, float("nan"), terminated, truncated, info

    monkeypatch.setattr(LaserAblationEnv, "step", poisoned)
    report = soak_module.soak(5, seed=0)
    assert report["nonfinite_rewards"] == 5 and report["nonfinite_observations"] == 5
    assert report["nonfinite_heights"] == 0
    corrupt_heights.append(True)
    assert soak_module.soak(1, seed=0)["nonfinite_heights"] == 2
    assert main(["soak", "--steps", "1"]) == 1
    assert "non-finite" in capsys.readouterr().out


@pytest.mark.parametrize("argv, needle", [(["--steps", "0"], "--steps"), (["--steps", "5", "--seed", "-2"], "--seed")])
def test_bad_arguments_exit_2(argv, needle, capsys):
    assert main(["soak", *argv]) == 2
    assert needle in capsys.readouterr().err
