"""Tests of the benchmark's figures (lasersim.envs.benchmark_figures)."""

from __future__ import annotations

from lasersim.envs.benchmark_figures import plot_sections, plot_tradeoff

PNG = b"\x89PNG"


def test_figures_are_written_with_a_failed_episode_among_them(tmp_path):
    episodes = [
        {"policy": "p", "lesion": "a", "seed": 0, "status": "ok", "completeness": 0.9, "overcut_fraction": 1.5},
        {"policy": "q", "lesion": "a", "seed": 0, "status": "error"},
        {"policy": "p", "lesion": "b", "seed": 0, "status": "ok", "completeness": 0.4, "overcut_fraction": 0.0},
    ]
    plot_tradeoff(tmp_path / "t.png", episodes, ["p", "q"], ["a", "b", "c"])
    section = {"x_mm": [-1.0, 0.0, 1.0], "pristine_mm": [0.0, 0.0, 0.0], "boundary_mm": [0.0, -1.0, 0.0],
               "final_mm": [0.0, -0.8, 0.0]}
    plot_sections(tmp_path / "s.png", {("p", "a"): section, ("q", "a"): None}, ["p", "q"], ["a", "b"])
    for name in ("t.png", "s.png"):
        assert (tmp_path / name).read_bytes()[:4] == PNG
