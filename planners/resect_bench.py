"""``lasersim bench resect``: the resect planner's time per pulse, against the pulse's carving in the same run.

Train lesion 4 (a blob, 40 mm3) on a 0.1 mm tissue grid (the resection env's); the planner is
set up from the pristine surface and the lesion's sampled field, then pulses are planned
(:meth:`~lasersim.planners.resection_planner.ResectionPlanner.next_pulse`, timed) until it is
finished (at most :data:`N_PULSES`), each carved along its direction into a
:class:`~lasersim.tissue.TissueState` (the reference, timed). Reported: the set-up (window,
column table, first plan), the median planning time per pulse (all pulses, the clean-up
pass's alone and the budget pass's alone), the median carve and their ratio (the figure to quote on a shared machine).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from lasersim.benchmarking import print_report
from lasersim.lesion_splits import train_lesion
from lasersim.parameters import default_beam
from lasersim.planners.resection_planner import ResectionPlanner, ResectSettings
from lasersim.tissue import TissueState
from lasersim.units import M_PER_MM

GRID_PITCH = 0.1 * M_PER_MM
HALF_WIDTH = 12 * M_PER_MM
N_PULSES = 400
LESION_SEED = 4


def run(args: argparse.Namespace) -> int:
    """Time the set-up, the planning per pulse and the carving per pulse; print the figures."""
    axis = np.arange(-HALF_WIDTH, HALF_WIDTH + GRID_PITCH / 2, GRID_PITCH)
    pristine = np.zeros((len(axis), len(axis)))
    lesion = train_lesion(LESION_SEED)
    field = lesion.field([-HALF_WIDTH, -HALF_WIDTH, -6 * M_PER_MM], [HALF_WIDTH, HALF_WIDTH, M_PER_MM],
                         0.2 * M_PER_MM)
    tissue = TissueState(axis, axis, pristine, field)
    beam = default_beam()
    planner = ResectionPlanner(ResectSettings())
    start = time.perf_counter()
    planner.setup(tissue.heights, axis, axis, field, None, beam)
    setup_s = time.perf_counter() - start
    plan_s, carve_s, cleanup_s, budget_s = [], [], [], []
    for _ in range(N_PULSES):
        start = time.perf_counter()
        pulse = planner.next_pulse(tissue.heights[planner.window])
        plan_s.append(time.perf_counter() - start)
        if planner.budget_pass is not None:
            budget_s.append(plan_s[-1])
        elif planner.cleanup is not None:
            cleanup_s.append(plan_s[-1])
        if pulse is None:
            break
        start = time.perf_counter()
        tissue.apply_pulse(np.array([*pulse.center, tissue.height_at(pulse.center)]), pulse.direction,
                           beam.with_amplitude(pulse.amplitude))
        carve_s.append(time.perf_counter() - start)
    print_report("resect", {
        "lesion": f"train_{LESION_SEED} ({type(lesion).__name__})",
        "lattice": "x".join(map(str, planner.plan.shape)),
        "pulses": len(carve_s),
        "setup_s": setup_s,
        "plan_median_ms": 1e3 * float(np.median(plan_s)),
        "plan_p90_ms": 1e3 * float(np.quantile(plan_s, 0.9)),
        "cleanup_pulses": len(cleanup_s),
        "cleanup_plan_median_ms": 1e3 * float(np.median(cleanup_s)) if cleanup_s else 0.0,
        "budget_pulses": len(budget_s),
        "budget_plan_median_ms": 1e3 * float(np.median(budget_s)) if budget_s else 0.0,
        "carve_median_ms": 1e3 * float(np.median(carve_s)),
        "plan_per_carve": float(np.median(plan_s) / np.median(carve_s)),
    }, as_json=args.json)
    return 0
