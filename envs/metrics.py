"""The summary of an episode (``metrics.json``) and of a comparison of two policies (``comparison.json``).

:func:`episode_metrics` holds ``n_pulses``, ``beam_angle_error_deg_median``,
``center_error_mm_median`` (delivered versus planned beam, medians over the pulses),
``removed_mm3``, ``removed_target_mm3``, ``overcut_mm3``, ``ik_failures``, ``wall_s``,
timings, ``policy``, ``seed`` and the full ``config``. ``pulses_off_center`` counts pulses
delivered more than 0.1 mm from their planned centre: a steeply tilted beam can meet a
crater ridge before the centre (what is carved is what was delivered). ``ik_failures``
counts pulses whose IK stopped short of its tight tolerance but within the delivery
tolerance (:data:`lasersim.envs.episode.DELIVERY_POSITION_TOL`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lasersim.envs.episode import DELIVERY_POSITION_TOL, EpisodeResult
from lasersim.envs.episode_config import EpisodeConfig
from lasersim.units import MM3_PER_M3, MM_PER_M


def _median(values) -> float:
    return float(np.median(values)) if len(values) else 0.0


def episode_metrics(result: EpisodeResult, config: EpisodeConfig, cell_area_m2: float) -> dict:
    """Summary of an episode: the keys of the module docstring (mm, mm^3, deg, s)."""
    records = result.records
    angle_deg = [np.degrees(r.beam_angle_error_rad) for r in records]
    center_mm = [r.center_error_m * MM_PER_M for r in records]
    tilt_deg = [np.degrees(r.tilt_rad) for r in records]
    timings = {key: [r.timings[key] for r in records] for key in ("plan_s", "ik_s", "settle_s", "ablate_s")}
    return {
        "policy": result.policy,
        "seed": result.seed,
        "n_pulses": len(records),
        "beam_angle_error_deg_median": _median(angle_deg),
        "beam_angle_error_deg_max": float(max(angle_deg, default=0.0)),
        "center_error_mm_median": _median(center_mm),
        "center_error_mm_max": float(max(center_mm, default=0.0)),
        "pulses_off_center": sum(error > DELIVERY_POSITION_TOL * MM_PER_M for error in center_mm),
        "removed_mm3": sum(r.removed_m3 for r in records) * MM3_PER_M3,
        "removed_target_mm3": sum(r.removed_target_m3 for r in records) * MM3_PER_M3,
        "overcut_mm3": sum(r.overcut_m3 for r in records) * MM3_PER_M3,
        "damaged_area_mm2": float(result.damaged.sum() * cell_area_m2 * MM_PER_M**2),
        "max_depth_mm": float((result.pristine - result.heights).max() * MM_PER_M),
        "tilt_deg_median": _median(tilt_deg),
        "tilt_deg_max": float(max(tilt_deg, default=0.0)),
        "contour_cost_mm_mean": float(np.mean([r.contour_cost_m for r in records]) * MM_PER_M) if records else 0.0,
        "ik_failures": sum(not r.ik.converged for r in records),
        "ik_iterations_mean": float(np.mean([r.ik.iterations for r in records])) if records else 0.0,
        "settle_steps_mean": float(np.mean([r.settle_steps for r in records])) if records else 0.0,
        "unsettled_moves": sum(not r.settled for r in records),
        **{f"{key[:-2]}_ms_mean": float(np.mean(values) * 1e3) if values else 0.0 for key, values in timings.items()},
        "pulses_per_s": len(records) / result.wall_s if result.wall_s > 0 else 0.0,
        "wall_s": result.wall_s,
        "video_frames": result.frames,
        "config": config.to_dict(),
    }


def comparison_summary(planner: dict, perpendicular: dict) -> dict:
    """Planner versus perpendicular on the same episode: volumes and their ratios."""
    keys = ("n_pulses", "removed_mm3", "removed_target_mm3", "overcut_mm3", "damaged_area_mm2",
            "beam_angle_error_deg_median", "center_error_mm_median", "pulses_off_center", "ik_failures",
            "tilt_deg_median")
    return {
        "planner": {key: planner[key] for key in keys},
        "perpendicular": {key: perpendicular[key] for key in keys},
        "overcut_ratio": planner["overcut_mm3"] / perpendicular["overcut_mm3"]
        if perpendicular["overcut_mm3"] > 0 else float("inf"),
        "removed_target_ratio": planner["removed_target_mm3"] / perpendicular["removed_target_mm3"]
        if perpendicular["removed_target_mm3"] > 0 else float("inf"),
    }


def summary_line(metrics: dict, out: Path) -> str:
    """The one line ``lasersim episode`` prints for an episode written to ``out``."""
    return (
        f"{metrics['policy']}: {metrics['n_pulses']} pulses, removed target {metrics['removed_target_mm3']:.3f} mm^3, "
        f"over-cut {metrics['overcut_mm3']:.4f} mm^3, beam error {metrics['beam_angle_error_deg_median']:.2e} deg, "
        f"centre error {metrics['center_error_mm_median']:.2e} mm, {metrics['ik_failures']} IK failures, "
        f"{metrics['wall_s']:.1f} s -> {out}"
    )
