r"""``lasersim bench planner``: objective throughput, plan latency, experiment time.

1. The contour objective plus its gradient, field lookup included
   (:meth:`~lasersim.objective.ContourObjective.value_and_grad`), at N = 10^6 points
   under a tilted pulse, beside a reference written the straightforward way:
   ``scipy.ndimage.map_coordinates`` four times (phi and the three components of a
   central-difference gradient grid) and the explicit (N, 3, 3) Jacobians of
   :meth:`~lasersim.beam.GaussianBeam.jacobian` contracted point by point.
2. Median wall time of one Test 3 plan (49 points) per planner, over the 54 cases
   (the grid search over the first initial angle of each boundary: 6 cases).
3. Wall time of ``lasersim experiment all`` (written to a temporary folder, then removed).

The mask-to-field time, item 4 here before, is ``lasersim bench sdf`` (:mod:`lasersim.bench_sdf`).

The lookup is numpy code on one core; BLAS products are small (run with
``OPENBLAS_NUM_THREADS=1`` for a strict one-core figure; the value in effect is printed).
"""

from __future__ import annotations

import argparse
import os
import tempfile

import numpy as np
from scipy.ndimage import map_coordinates

from lasersim.benchmarking import best_of, print_report
from lasersim.objective import ContourObjective
from lasersim.planners.experiments import TESTS, run_experiments
from lasersim.planners.plan import METHODS, plan
from lasersim.planners.protocol import project_protocol
from lasersim.rotation import incident_vector

N_POINTS = 1_000_000
THETA = np.radians([12.0, -18.0, 0.0])
GRID_ANGLES_PER_BOUNDARY = 1


def reference_value_and_grad(
    objective: ContourObjective, gradients: list[np.ndarray], theta
) -> tuple[float, np.ndarray]:
    """f and its gradient with four ``map_coordinates`` lookups and explicit per-point Jacobians."""
    field = objective.field
    ablated = objective.beam.ablate(objective.points, objective.center, incident_vector(theta, objective.v0))
    coordinates = ((ablated - field.origin) / field.spacing).T
    phi = map_coordinates(field.values, coordinates, order=1, mode="nearest")
    grad_phi = np.column_stack([map_coordinates(g, coordinates, order=1, mode="nearest") for g in gradients])
    cost, slope = objective.cost.value_and_derivative(phi)
    jacobians = objective.beam.jacobian(objective.points, objective.center, theta, objective.v0)
    return float(cost.sum()), np.einsum("i,ij,ijk->k", slope, grad_phi, jacobians)


def _objective_figures(protocol) -> dict:
    rng = np.random.default_rng(0)
    half = 1.5e-3
    points = np.column_stack((rng.uniform(-half, half, (N_POINTS, 2)), np.zeros(N_POINTS)))
    objective = protocol.objective(2, points)
    fast_s = best_of(lambda: objective.value_and_grad(THETA), repeats=5)
    field = objective.field
    ablated = objective.ablated(THETA)
    lookup_s = best_of(lambda: field.value_and_gradient(ablated), repeats=5)
    gradients = list(np.gradient(field.values, *field.spacing))
    reference_s = best_of(lambda: reference_value_and_grad(objective, gradients, THETA), repeats=3)
    value, grad = objective.value_and_grad(THETA)
    ref_value, ref_grad = reference_value_and_grad(objective, gradients, THETA)
    return {
        "n_points": N_POINTS,
        "openblas_num_threads": os.environ.get("OPENBLAS_NUM_THREADS", "default"),
        "objective_grad_ms": 1e3 * fast_s,
        "objective_grad_points_per_s": N_POINTS / fast_s,
        "field_lookup_value_grad_points_per_s": N_POINTS / lookup_s,
        "reference_map_coordinates_ms": 1e3 * reference_s,
        "reference_points_per_s": N_POINTS / reference_s,
        "speedup": reference_s / fast_s,
        "reference_value_rel_diff": abs(value - ref_value) / abs(ref_value),
        "reference_grad_rel_diff": float(np.linalg.norm(grad - ref_grad) / np.linalg.norm(ref_grad)),
    }


def _plan_figures(protocol) -> dict:
    figures = {}
    for name in METHODS:
        times = []
        for b in range(len(protocol.fields)):
            objective = protocol.objective(b)
            angles = protocol.initial_angles[b]
            for theta0 in angles[:GRID_ANGLES_PER_BOUNDARY] if name == "grid" else angles:
                times.append(plan(objective, theta0, protocol.lower, protocol.upper, method=name).wall_time)
        figures[f"plan_ms_median_{name}"] = 1e3 * float(np.median(times))
    return figures


def run(args: argparse.Namespace) -> int:
    """Run the planner benchmarks and print the figures (``args.json``: one JSON object)."""
    protocol = project_protocol(0)
    figures = {**_objective_figures(protocol), **_plan_figures(protocol)}
    with tempfile.TemporaryDirectory() as folder:
        out = os.path.join(folder, "out")
        figures["experiment_all_s"] = best_of(lambda: run_experiments(list(TESTS), out, seed=0), repeats=1, warmup=0)
    print_report("planner", figures, as_json=args.json)
    return 0
