"""``lasersim bench episode``: pulses per second of the default episode, frames per second of the renderer.

The default episode (:meth:`lasersim.envs.surgery.EpisodeConfig.default`) is fired
headless, without video, with the physics arm, once per policy and repeat; the figure
is the best of the repeats (:func:`lasersim.benchmarking.best_of`), with the mean
per-pulse time of each stage of that policy's pulses: planning (``plan``), beam IK
(``ik``), driving the arm and letting it settle (``settle``), and the ray cast, carving
and heightfield write-back (``ablate``). The renderer figure is
:func:`lasersim.envs.rendering.measure_fps`: RGB frames of the close-up camera at
640 x 480. Aims on the 2-core CPU machine: >= 30 pulses/s, >= 60 frames/s.
"""

from __future__ import annotations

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
