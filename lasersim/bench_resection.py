"""``lasersim bench resection``: the resection metrics per pulse on a 301 x 301 window, against the pulse itself.

Train lesion 0 (a ``near_critical`` lesion) on a 301 x 301 grid at 0.05 mm; 20 seeded
perpendicular pulses of the default beam carve a :class:`~lasersim.tissue.TissueState`
(the reference, timed per pulse) and after each one :meth:`ResectionGrid.metrics` scores the
surface with the pulse's changed window. Reported: the table's build time, one full split,
the median windowed update and the median pulse, and their ratio (the figure to quote on a
shared machine).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from lasersim.benchmarking import best_of, print_report
from lasersim.lesion_splits import train_lesion
from lasersim.parameters import default_beam
from lasersim.resection_metrics import ResectionGrid
from lasersim.tissue import TissueState
from lasersim.units import M_PER_MM

GRID_NODES = 301
GRID_PITCH = 0.05 * M_PER_MM
N_PULSES = 20


def run(args: argparse.Namespace) -> int:
    """Time the table, a full split, the windowed update and the pulse; print the figures."""
    axis = (np.arange(GRID_NODES) - GRID_NODES // 2) * GRID_PITCH
    pristine = np.zeros((GRID_NODES, GRID_NODES))
    lesion = train_lesion(0)
    start = time.perf_counter()
    grid = ResectionGrid(axis, axis, pristine, lesion)
    build_s = time.perf_counter() - start
    full_s = best_of(lambda: grid.metrics(pristine), repeats=3)
    half = axis[-1] + 2 * GRID_PITCH
    tissue = TissueState(axis, axis, pristine, lesion.field([-half, -half, -6 * M_PER_MM], [half, half, M_PER_MM],
                                                            0.1 * M_PER_MM))
    beam, rng = default_beam(), np.random.default_rng(0)
    pulse_s, update_s = [], []
    for _ in range(N_PULSES):
        xy = rng.uniform(-3 * M_PER_MM, 3 * M_PER_MM, 2)
        start = time.perf_counter()
        pulse = tissue.apply_pulse(np.array([*xy, tissue.height_at(xy)]), np.array([0.0, 0.0, -1.0]), beam)
        pulse_s.append(time.perf_counter() - start)
        start = time.perf_counter()
        metrics = grid.metrics(tissue.heights, pulse.window)
        update_s.append(time.perf_counter() - start)
    print_report("resection", {
        "grid_nodes": f"{GRID_NODES} x {GRID_NODES}",
        "lesion": type(lesion).__name__,
        "table_build_s": build_s,
        "full_split_ms": 1e3 * full_s,
        "window_update_median_ms": 1e3 * float(np.median(update_s)),
        "pulse_median_ms": 1e3 * float(np.median(pulse_s)),
        "update_per_pulse": float(np.median(update_s) / np.median(pulse_s)),
        "removed_mm3": metrics["removed_mm3"],
        "tissue_removed_mm3": tissue.totals.removed_mm3,
    }, as_json=args.json)
    return 0
