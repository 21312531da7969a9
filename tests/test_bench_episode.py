"""Tests of lasersim.envs.bench_episode: the figures exist and are consistent (speed itself is not tested)."""

from __future__ import annotations

import json

from lasersim.cli import main
from lasersim.envs.bench_episode import episode_figures
from lasersim.envs.surgery import EpisodeConfig, LaserSurgery


def test_episode_figures_time_every_stage():
    surgery = LaserSurgery(EpisodeConfig.from_dict({"raster_size": [0.0012, 0.0]}))
    figures = episode_figures(surgery, "perpendicular", repeats=1)
    assert set(figures) == {
        "perpendicular_pulses_per_s", "perpendicular_plan_ms_mean", "perpendicular_ik_ms_mean",
        "perpendicular_settle_ms_mean", "perpendicular_ablate_ms_mean", "perpendicular_settle_steps_mean",
    }
    assert all(value >= 0 for value in figures.values()) and figures["perpendicular_pulses_per_s"] > 0
    # the stages add up to less than the whole pulse
    stages = sum(figures[f"perpendicular_{s}_ms_mean"] for s in ("plan", "ik", "settle", "ablate"))
    assert stages <= 1e3 / figures["perpendicular_pulses_per_s"]


def test_bench_episode_prints_one_json_object(capsys):
    assert main(["bench", "episode", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["benchmark"] == "episode" and report["n_pulses"] == 36
    assert report["planner_pulses_per_s"] > 0 and report["render_640x480_fps"] > 0
    ratio = report["render_640x480_fps"] / report["render_twin_0.3mm_640x480_fps"]
    assert report["render_vs_twin_0.3mm_ratio"] == ratio and report["render_full_grid_640x480_fps"] > 0
    cpu = report["render_640x480_cpu_ms"] / report["render_twin_0.3mm_640x480_cpu_ms"]
    assert report["render_cpu_vs_twin_0.3mm_ratio"] == cpu and report["render_full_grid_640x480_cpu_ms"] > 0
    lists = report["render_640x480_cpu_ms"] / report["render_mujoco_lists_640x480_cpu_ms"]
    assert report["render_cpu_vs_mujoco_lists_ratio"] == lists
    upload = report["video_pulse_upload_ms"] / report["video_pulse_upload_mujoco_lists_ms"]
    assert report["video_pulse_upload_vs_mujoco_lists_ratio"] == upload and report["video_pulse_upload_ms"] > 0
