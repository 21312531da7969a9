"""``lasersim resect``: one resection episode of a policy on a lesion, written whole or not at all.

``lasersim resect --lesion NAME|FILE.npz --policy P [--seed N] [--randomize on|off] [--video] --out DIR
[--json]`` runs :class:`~lasersim.envs.resection_task.ResectionTask` (the env's task; the arm is
kinematic, randomisation off by default) until it terminates or the budget is spent, and writes
into DIR: ``metrics.json`` (the resection metrics of :mod:`lasersim.resection_metrics`, the
lesion, policy, seed, budget and the episode's reward), ``pulses.csv`` (one row per carved pulse),
``resection.png`` (cross-section through the lesion's middle before and after against the
boundary; residual target and over-cut maps) and, with ``--video``, ``video.mp4``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
from pathlib import Path

import numpy as np

from lasersim.envs.film import FRAME_SIZE, EpisodeFilm
from lasersim.envs.procedure_time import joint_speed_limits, procedure_time_s
from lasersim.envs.pulses_csv import write_pulses_csv
from lasersim.envs.resection_task import ResectionTask
from lasersim.envs.surgery import LaserSurgery
from lasersim.output_folder import staged_output_folder
from lasersim.policy_registry import make_policy
from lasersim.resection_metrics import METRIC_KEYS
from lasersim.units import MM_PER_M

RESECT_OUTPUTS = ("metrics.json", "pulses.csv", "resection.png", "video.mp4")
"""The files ``lasersim resect`` writes (an existing ``--out`` holding anything else is refused)."""


def run_resection(task: ResectionTask, policy, seed: int, lesion, film=None) -> tuple[dict, list]:
    """Run one episode of ``policy`` on ``lesion``; return (summary, the carved pulses' records)."""
    task.reset(seed, lesion)
    policy.reset(seed=seed)
    records, total = [], 0.0
    surgery = task.surgery
    joints = [surgery.data.qpos[surgery.scene.qpos_adr]]  # the arm's joints, in robot.joints order
    while True:
        if film is not None:
            film(False)
        record, previous = task.fire(task.command(policy.act(task.view())))
        total += task.reward(previous)[0]
        if record is not None:
            records.append(record)
        joints.append(surgery.data.qpos[surgery.scene.qpos_adr])
        if film is not None:
            film(True)
        if task.terminated or task.truncated or getattr(policy, "finished", False):
            break
    summary = {
        "lesion": task.target.name, "policy": policy.name, "seed": seed, "randomized": task.randomized,
        "budget": task.target.budget, "terminated": task.terminated, "truncated": task.truncated,
        "reward_mm3": total, **{key: task.metrics[key] for key in (*METRIC_KEYS, "n_pulses", "wall_s")},
        "procedure_s": procedure_time_s(joints, joint_speed_limits(surgery.scene.robot), task.metrics["n_pulses"]),
    }
    return summary, records


def plot_resection(path: Path, task: ResectionTask) -> None:
    """Cross-section (pristine, final, boundary) through the middle row; residual and over-cut maps (tissue frame)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    target, tissue = task.target, task.surgery.tissue
    rows, cols = target.window
    centre = target.top  # plotted in the tissue frame
    x, y = (tissue.x[cols] - centre[0]) * MM_PER_M, (tissue.y[rows] - centre[1]) * MM_PER_M
    pristine, heights = tissue.pristine[rows, cols], tissue.heights[rows, cols]
    boundary = pristine - target.grid.reach
    residual = np.maximum(heights - boundary, 0.0) * target.grid.footprint
    overcut = tissue.overcut_depth[rows, cols]
    middle = len(y) // 2
    top = centre[2]
    figure, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    section = axes[0]
    section.plot(x, (pristine[middle] - top) * MM_PER_M, color="0.5", label="before (pristine)")
    section.plot(x, (boundary[middle] - top) * MM_PER_M, "k--", label="boundary (reachable target)")
    section.plot(x, (heights[middle] - top) * MM_PER_M, color="tab:red", label="after")
    section.set(xlabel="x (mm)", ylabel="z (mm)", title=f"cross-section at y = {y[middle]:.2f} mm")
    section.legend(fontsize=8)
    extent = (x[0], x[-1], y[0], y[-1])
    for ax, values, title, cmap in ((axes[1], residual, "residual target (mm)", "viridis"),
                                    (axes[2], overcut, "over-cut depth (mm)", "magma")):
        image = ax.imshow(values * MM_PER_M, origin="lower", extent=extent, cmap=cmap)
        ax.set(xlabel="x (mm)", ylabel="y (mm)", title=title)
        figure.colorbar(image, ax=ax)
    metrics = task.metrics
    figure.suptitle(f"{target.name}: completeness {metrics['completeness']:.3f}, over-cut "
                    f"{metrics['overcut_mm3']:.3f} mm3, critical {metrics['critical_mm3']:.3f} mm3, "
                    f"{metrics['n_pulses']} pulses")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def resect_command(args: argparse.Namespace) -> int:
    """The ``lasersim resect`` command (arguments in :mod:`lasersim.cli`); returns the exit code."""
    policy = make_policy(args.policy)
    randomize = args.randomize == "on"
    out = Path(args.out)
    with staged_output_folder(out, RESECT_OUTPUTS) as staging:
        surgery = LaserSurgery(arm="kinematic", render=FRAME_SIZE if args.video else False)
        try:
            task = ResectionTask(surgery, {"randomize": randomize}, split="test")
            film = None
            if args.video:
                film = EpisodeFilm(surgery, staging / "video.mp4", policy.name,
                                   metrics=lambda: {**task.metrics, "budget": task.target.budget})
            with film.video if film is not None else contextlib.nullcontext():  # closed, or aborted on an error
                summary, records = run_resection(task, policy, args.seed, args.lesion, film)
            (staging / "metrics.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
            write_pulses_csv(staging / "pulses.csv", records)
            plot_resection(staging / "resection.png", task)
        finally:
            surgery.close()
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"{summary['lesion']} / {summary['policy']}: completeness {summary['completeness']:.3f}, over-cut "
              f"{summary['overcut_mm3']:.3f} mm3, critical {summary['critical_mm3']:.3f} mm3, "
              f"{summary['n_pulses']} pulses -> {out}")
    return 0
