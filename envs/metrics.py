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
from lasersim.tissue import PulseVolumes
from lasersim.units import MM_PER_M


def _median(values) -> float:
    return float(np.median(values)) if len(values) else 0.0


def episode_metrics(result: EpisodeResult, config: EpisodeConfig, cell_area_m2: float) -> dict:
    """Summary of an episode: the keys of the module docstring (mm, mm^3, deg, s)."""
    records = result.records
    angle_deg = [np.degrees(r.beam_angle_error_rad) for r in records]
    center_mm = [r.center_error_m * MM_PER_M for r in records]
    tilt_deg = [np.degrees(r.tilt_rad) for r in records]
    timings = {key: [r.timings[key] for r in records] for key in ("plan_s", "ik_s", "settle_s", "ablate_s")}
    volumes = sum((r.volumes for r in records), PulseVolumes(0.0, 0.0, 0.0))
    return {
        "policy": result.policy,
        "seed": result.seed,
        "n_pulses": len(records),
        "beam_angle_error_deg_median": _median(angle_deg),
        "beam_angle_error_deg_max": float(max(angle_deg, default=0.0)),
        "center_error_mm_median": _median(center_mm),
        "center_error_mm_max": float(max(center_mm, default=0.0)),
        "pulses_off_center": sum(error > DELIVERY_POSITION_TOL * MM_PER_M for error in center_mm),
        "removed_mm3": volumes.removed_mm3,
        "removed_target_mm3": volumes.removed_target_mm3,
        "overcut_mm3": volumes.overcut_mm3,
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


def comparison_summary(policy: dict, baseline: dict) -> dict:
    """One policy versus a baseline on the same episode (the planner versus perpendicular): volumes and their ratios.

    Args:
        policy, baseline: :func:`episode_metrics` of the two episodes; keyed by their ``policy``
            names in the summary, the ratios are ``policy / baseline``.
    """
    keys = ("n_pulses", "removed_mm3", "removed_target_mm3", "overcut_mm3", "damaged_area_mm2",
            "beam_angle_error_deg_median", "center_error_mm_median", "pulses_off_center", "ik_failures",
            "tilt_deg_median")
    return {
        policy["policy"]: {key: policy[key] for key in keys},
        baseline["policy"]: {key: baseline[key] for key in keys},
        "overcut_ratio": policy["overcut_mm3"] / baseline["overcut_mm3"]
        if baseline["overcut_mm3"] > 0 else float("inf"),
        "removed_target_ratio": policy["removed_target_mm3"] / baseline["removed_target_mm3"]
        if baseline["removed_target_mm3"] > 0 else float("inf"),
    }


def summary_line(metrics: dict, out: Path) -> str:
    """The one line ``lasersim episode`` prints for an episode written to ``out``."""
    return (
        f"{metrics['policy']}: {metrics['n_pulses']} pulses, removed target {metrics['removed_target_mm3']:.3f} mm^3, "
        f"over-cut {metrics['overcut_mm3']:.4f} mm^3, beam error {metrics['beam_angle_error_deg_median']:.2e} deg, "
        f"centre error {metrics['center_error_mm_median']:.2e} mm, {metrics['ik_failures']} IK failures, "
        f"{metrics['wall_s']:.1f} s -> {out}"
    )
