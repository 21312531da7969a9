"""``pulses.csv``: one row per pulse of an episode (planned and delivered beam, errors, volumes, timings)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from lasersim.envs.pulse_record import PulseRecord
from lasersim.units import MM_PER_M

_CSV_COLUMNS = (
    "index", "planned_x_mm", "planned_y_mm", "planned_z_mm", "theta_x_deg", "theta_y_deg", "theta_z_deg",
    "tilt_deg", "delivered_x_mm", "delivered_y_mm", "delivered_z_mm", "beam_angle_error_deg", "center_error_mm",
    "ik_converged", "ik_iterations", "ik_position_error_mm", "ik_angle_error_deg", "settle_steps",
    "removed_mm3", "removed_target_mm3", "overcut_mm3", "contour_cost_mm", "plan_ms", "ik_ms", "settle_ms",
    "ablate_ms",
)


def write_pulses_csv(path: Path, records: list[PulseRecord]) -> None:
    """One row per pulse, the columns of :data:`_CSV_COLUMNS` (mm, mm^3, deg, ms)."""
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(_CSV_COLUMNS)
        for r in records:
            theta = np.degrees(r.planned_theta)
            writer.writerow([
                r.index, *(r.planned_center * MM_PER_M), *theta,
                np.degrees(r.tilt_rad),
                *(r.delivered_center * MM_PER_M), np.degrees(r.beam_angle_error_rad), r.center_error_m * MM_PER_M,
                int(r.ik.converged), r.ik.iterations, r.ik.position_error_mm, r.ik.angle_error_deg, r.settle_steps,
                r.volumes.removed_mm3, r.volumes.removed_target_mm3, r.volumes.overcut_mm3,
                r.contour_cost_m * MM_PER_M,
                *(r.timings[key] * 1e3 for key in ("plan_s", "ik_s", "settle_s", "ablate_s")),
            ])
