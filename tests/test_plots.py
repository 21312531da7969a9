"""Tests of lasersim.envs.plots: the boundary depth against its closed form, figures written whole."""

from __future__ import annotations

import imageio.v2 as imageio
import numpy as np
import pytest

from lasersim.envs.episode import run_episode
from lasersim.envs.plots import boundary_depth, plot_cavity, plot_comparison, plot_pulses
from lasersim.envs.surgery import EpisodeConfig, LaserSurgery


@pytest.fixture(scope="module")
def runs():
    # a small raster near the thin side, so that the field's grid also covers the surface line and beyond
    config = EpisodeConfig.from_dict({"raster_size": [0.0024, 0.0012], "raster_center": [-0.002, 0.0]})
    surgery = LaserSurgery(config, arm="kinematic")
    return surgery, run_episode(surgery, "planner"), run_episode(surgery, "perpendicular")


def test_boundary_depth_of_the_sloped_margin_matches_its_closed_form(runs):
    surgery = runs[0]
    boundary = surgery.config.boundary  # 0.5 mm layer, plane meeting the surface 6 mm left, 30 deg slope
    x0 = surgery.scene.config.tissue_center[0] + boundary["offset"]
    x = x0 + np.linspace(-2e-3, 10e-3, 25)
    y = np.array([surgery.scene.config.tissue_center[1]])
    expected = np.maximum(boundary["floor"], (x - x0) * np.tan(boundary["slope"]))
    expected[expected > surgery.scene.config.max_depth] = np.nan  # deeper than the columns sampled
    np.testing.assert_allclose(boundary_depth(surgery, x, y)[0], expected, atol=2e-6)


def test_figures_are_written_whole(runs, tmp_path):
    surgery, planner, perpendicular = runs
    plot_cavity(tmp_path / "cavity.png", surgery, planner)
    plot_pulses(tmp_path / "pulses.png", planner)
    plot_comparison(tmp_path / "comparison.png", surgery, planner, perpendicular)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cavity.png", "comparison.png", "pulses.png"]
    for path in tmp_path.iterdir():
        image = imageio.imread(path)
        assert image.shape[0] > 300 and image.shape[1] > 600 and image.std() > 10
