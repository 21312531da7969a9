r"""``lasersim bench sdf``: the signed field of a 256^3 mask, ``edt`` against the scipy reference, in one run.

The mask is a ball (radius 0.35 of the grid's side, in voxels) on :data:`MASK_SIZE`\ ^3 voxels, on
an isotropic grid (:data:`MASK_SPACING`) and an OCT-like anisotropic one
(:data:`MASK_ANISOTROPIC_SPACING`, where the half-voxel offset depends on the field's direction).
For each grid, :meth:`~lasersim.sdf.SignedDistanceField.from_mask` runs with ``transform="edt"``
(the default) and ``transform="scipy"`` (the reference) back to back in each of :data:`REPEATS`
rounds; each figure is the least wall time of its transform, beside its least CPU time (every
thread's, ``_cpu_s``: less sensitive to the machine's load). Also reported: the largest
difference of the two fields (metres, and voxels of the smallest spacing) and the machine's
1-minute load average at the start and the end: on a shared machine quote the ratios.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from lasersim.benchmarking import print_report
from lasersim.sdf import SignedDistanceField
from lasersim.units import M_PER_MM

MASK_SIZE = 256
MASK_SPACING = 1e-4
"""Voxel pitch of the isotropic grid, m (0.1 mm)."""
MASK_ANISOTROPIC_SPACING = (5e-5, 5e-5, 2e-4)
"""Voxel pitch of the anisotropic grid along x, y, z, m (0.05 x 0.05 x 0.2 mm)."""
REPEATS = 2


def ball_mask(size: int) -> np.ndarray:
    """Return a (size, size, size) bool mask, True inside the centred ball of radius 0.35 ``size`` voxels."""
    axis = np.arange(size) - (size - 1) / 2
    x, y, z = np.meshgrid(axis, axis, axis, indexing="ij", sparse=True)
    return x**2 + y**2 + z**2 < (0.35 * size) ** 2


def _timed(mask: np.ndarray, spacing, transform: str) -> tuple[float, float, SignedDistanceField]:
    """Wall and CPU time (every thread of the process) of one :meth:`SignedDistanceField.from_mask` build, s."""
    start, cpu = time.perf_counter(), time.process_time()
    field = SignedDistanceField.from_mask(mask, spacing, transform=transform)
    return time.perf_counter() - start, time.process_time() - cpu, field


def mask_figures() -> dict:
    """Time both transforms on both grids and compare their fields; keys as printed by :func:`run`."""
    mask = ball_mask(MASK_SIZE)
    figures = {"mask_voxels": int(mask.size), "load_average_1min": [round(os.getloadavg()[0], 2)]}
    for grid, spacing in (("", MASK_SPACING), ("_anisotropic", MASK_ANISOTROPIC_SPACING)):
        seconds = {"edt": np.inf, "scipy": np.inf}
        cpu = dict(seconds)
        difference = 0.0
        for _ in range(REPEATS):
            fields = {}
            for transform in seconds:
                elapsed, used, fields[transform] = _timed(mask, spacing, transform)
                seconds[transform] = min(seconds[transform], elapsed)
                cpu[transform] = min(cpu[transform], used)
            difference = max(difference, float(np.abs(fields["edt"].values - fields["scipy"].values).max()))
        figures[f"spacing{grid}_mm"] = (np.broadcast_to(spacing, (3,)) / M_PER_MM).tolist()
        figures[f"sdf_from_mask_256{grid}_s"] = seconds["edt"]
        figures[f"sdf_from_mask_256{grid}_scipy_s"] = seconds["scipy"]
        figures[f"sdf_from_mask_256{grid}_speedup"] = seconds["scipy"] / seconds["edt"]
        figures[f"sdf_from_mask_256{grid}_cpu_s"] = cpu["edt"]
        figures[f"sdf_from_mask_256{grid}_scipy_cpu_s"] = cpu["scipy"]
        figures[f"sdf_edt_vs_scipy{grid}_max_abs_diff_m"] = difference
        figures[f"sdf_edt_vs_scipy{grid}_max_abs_diff_voxels"] = difference / float(np.min(spacing))
    figures["load_average_1min"].append(round(os.getloadavg()[0], 2))
    return figures


def run(args: argparse.Namespace) -> int:
    """Run the mask-to-field benchmark and print the figures (``args.json``: one JSON object)."""
    print_report("sdf", mask_figures(), as_json=args.json)
    return 0
