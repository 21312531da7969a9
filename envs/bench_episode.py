"""``lasersim bench episode``: pulses per second of the default episode, frames per second of the renderer.

The default episode (:meth:`lasersim.envs.surgery.EpisodeConfig.default`) is fired
headless, without video, with the physics arm, once per policy and repeat; the figure
is the best of the repeats (:func:`lasersim.benchmarking.best_of`), with the mean
per-pulse time of each stage of that policy's pulses: planning (``plan``), beam IK
(``ik``), driving the arm and letting it settle (``settle``), and the ray cast, carving
and heightfield write-back (``ablate``). The renderer figures (:func:`render_figures`)
are :func:`lasersim.envs.rendering.measure_fps`: RGB frames of the close-up camera at
640 x 480 of the tissue the planner's default episode carved (the work patch at the
physics resolution over a 1 mm twin), next to references measured in the same run on
the same carved heights: the scene before the work patch (the 0.3 mm twin everywhere,
the old close-up) and the full 0.1 mm grid drawn whole (both with today's renderer
settings); beside each rate, the process's CPU time per frame (all threads), which a shared
machine inflates less. Aims on the 2-core CPU machine: >= 30 pulses/s, >= 60 frames/s.
"""

from __future__ import annotations

import dataclasses

from lasersim.benchmarking import best_of
from lasersim.envs.episode import run_episode
from lasersim.envs.metrics import episode_metrics
from lasersim.envs.surgery import LaserSurgery

REPEATS = 3


def episode_figures(surgery: LaserSurgery, policy: str, repeats: int = REPEATS) -> dict[str, float]:
    """Pulses per second (best of ``repeats``) and mean per-pulse stage times (ms) of one policy."""
    runs = []
    seconds = best_of(lambda: runs.append(run_episode(surgery, policy)), repeats=repeats, warmup=0)
    metrics = episode_metrics(runs[-1], surgery.config, surgery.tissue.cell_area)
    figures = {f"{policy}_pulses_per_s": metrics["n_pulses"] / seconds}
    for key in ("plan_ms_mean", "ik_ms_mean", "settle_ms_mean", "ablate_ms_mean", "settle_steps_mean"):
        figures[f"{policy}_{key}"] = metrics[key]
    return figures


def render_figures(surgery: LaserSurgery, frames: int = 30) -> dict[str, float]:
    """Close-up frames per second at 640 x 480 of the tissue the planner's episode carves (``surgery``
    is reset and fired) and its CPU time per frame: the episode's scene and two references, and the ratios."""
    from lasersim.envs.heightfield import write_heights
    from lasersim.envs.rendering import frame_cost
    from lasersim.envs.scene import build_scene

    run_episode(surgery, "planner")
    config = surgery.scene.config
    figures = {}
    scenes = (("", surgery.scene, frames), ("_twin_0.3mm", (101, 101), frames),
              ("_full_grid", config.hfield_shape, max(1, frames // 3)))
    for name, scene, count in scenes:
        if isinstance(scene, tuple):
            scene = build_scene(dataclasses.replace(config, work_box=None, visual_shape=scene))
            write_heights(scene.model, scene.hfield_id, surgery.tissue.heights)
        fps, cpu_ms = frame_cost(scene.model, scene.data, frames=count)
        figures[f"render{name}_640x480_fps"], figures[f"render{name}_640x480_cpu_ms"] = fps, cpu_ms
    figures["render_vs_twin_0.3mm_ratio"] = figures["render_640x480_fps"] / figures["render_twin_0.3mm_640x480_fps"]
    figures["render_cpu_vs_twin_0.3mm_ratio"] = (
        figures["render_640x480_cpu_ms"] / figures["render_twin_0.3mm_640x480_cpu_ms"]
    )
    return figures
