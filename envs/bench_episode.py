"""``lasersim bench episode``: pulses per second of the default episode, frames per second of the renderer.

The default episode (:meth:`lasersim.envs.surgery.EpisodeConfig.default`) is fired
headless, without video, with the physics arm, once per policy and repeat; the figure
is the best of the repeats (:func:`lasersim.benchmarking.best_of`), with the mean
per-pulse time of each stage of that policy's pulses: planning (``plan``), beam IK
(``ik``), driving the arm and letting it settle (``settle``), and the ray cast, carving
and heightfield write-back (``ablate``). The renderer figures (:func:`render_figures`)
are :func:`lasersim.envs.rendering.frame_cost` (rate and CPU time): RGB frames of the close-up camera at
640 x 480 of the tissue the planner's default episode carved (the work patch at the
physics resolution over a 1 mm twin), next to references measured in the same run on
the same carved heights: the same scene with the work patch in MuJoCo's own display list
(``mjr_uploadHField``) instead of tiles (:mod:`lasersim.envs.heightfield_tiles`), the scene
before the work patch (the 0.3 mm twin everywhere, the old close-up) and the full 0.1 mm grid
drawn whole (all with today's renderer settings); beside each rate, the process's CPU time per
frame (all threads), which a shared machine inflates less. :func:`upload_figures`: what the
video adds to each pulse (upload and repaint), tiles against MuJoCo's whole lists.
Aims on the 2-core CPU machine: >= 30 pulses/s, >= 60 frames/s.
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
    scenes = (("", surgery.scene, frames, True), ("_mujoco_lists", surgery.scene, frames, False),
              ("_twin_0.3mm", (101, 101), frames, True), ("_full_grid", config.hfield_shape, max(1, frames // 3), True))
    for name, scene, count, tiles in scenes:
        if isinstance(scene, tuple):
            scene = build_scene(dataclasses.replace(config, work_box=None, visual_shape=scene))
            write_heights(scene.model, scene.hfield_id, surgery.tissue.heights)
        fps, cpu_ms = frame_cost(scene.model, scene.data, frames=count, tiles=tiles)
        figures[f"render{name}_640x480_fps"], figures[f"render{name}_640x480_cpu_ms"] = fps, cpu_ms
    figures["render_vs_twin_0.3mm_ratio"] = figures["render_640x480_fps"] / figures["render_twin_0.3mm_640x480_fps"]
    figures["render_cpu_vs_twin_0.3mm_ratio"] = (
        figures["render_640x480_cpu_ms"] / figures["render_twin_0.3mm_640x480_cpu_ms"]
    )
    figures["render_cpu_vs_mujoco_lists_ratio"] = (
        figures["render_640x480_cpu_ms"] / figures["render_mujoco_lists_640x480_cpu_ms"]
    )
    return figures


def upload_figures(config=None, policy: str = "planner") -> dict[str, float]:
    """Per-pulse time the video adds to a pulse, ms: the heightfield's upload and the windowed repaint.

    The episode (``config``; None: the default) is fired three times with the kinematic arm: without
    a renderer, with the 640 x 480 renderer drawing the work patch in tiles, and with MuJoCo's whole
    lists (``mjr_uploadHField``: the reference); each figure is the mean of the pulses' ``write_s``
    (commit, write-back, upload, repaint) less the run without a renderer's.
    """
    from lasersim.envs.rendering import OffscreenRenderer

    means = {}
    for name, tiles in (("none", None), ("tiles", True), ("mujoco_lists", False)):
        surgery = LaserSurgery(config, arm="kinematic", render=(640, 480) if tiles is not None else False)
        try:
            if tiles is False:
                surgery.renderer.close()
                surgery.renderer = OffscreenRenderer(surgery.model, 640, 480, tiles=False)
            records = run_episode(surgery, policy).records
        finally:
            surgery.close()
        means[name] = 1e3 * sum(r.timings["write_s"] for r in records) / len(records)
    figures = {f"video_pulse_upload{'' if name == 'tiles' else '_' + name}_ms": means[name] - means["none"]
               for name in ("tiles", "mujoco_lists")}
    figures["video_pulse_upload_vs_mujoco_lists_ratio"] = (
        figures["video_pulse_upload_ms"] / figures["video_pulse_upload_mujoco_lists_ms"]
    )
    return figures
