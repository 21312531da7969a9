r"""Test 1 (paper section III.B): point robots follow fixed 3D reference vectors.

Each reference vector :math:`v_R` (horizontal angle uniform in [-180, 180] deg,
vertical in [-80, 80] deg) defines a linear field. A point robot cannot be steered
vertically (it stays on the cavity surface its pulse cuts; the paper says so), so
the field is the horizontal part, :math:`\phi_R(x) = v_H \cdot x` with
:math:`v_H = (v_{R,x}, v_{R,y}, 0)`. Every point robot :math:`Q_i(\theta)` climbs it
alone from the perpendicular pulse by normalised gradient ascent,
:math:`\theta^{k+1} = \theta^k + \delta\, g / \lVert g\rVert`,
:math:`g = \nabla_\theta\, v_H \cdot Q_i(\theta^k)` (the analytic vector-Jacobian
product; no box: the test checks the Jacobian, not the constraints), 1.5 degrees per
step, 15 steps. The orientation error is the angle in the xy plane between each step
:math:`Q^{k+1} - Q^k` and :math:`v_R`. 54 reference vectors (as many as Test 2-3
cases), 49 point robots each.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from lasersim.planners.protocol import MM, Protocol

STEPS = 15
STEP = np.radians(1.5)


def reference_vectors(count: int, seed: int) -> np.ndarray:
    """Return ``count`` unit reference vectors (count, 3) with seeded horizontal and vertical angles."""
    rng = np.random.default_rng([seed, 1])
    horizontal = rng.uniform(-np.pi, np.pi, count)
    vertical = rng.uniform(np.radians(-80.0), np.radians(80.0), count)
    return np.column_stack(
        (np.cos(vertical) * np.cos(horizontal), np.cos(vertical) * np.sin(horizontal), np.sin(vertical))
    )


def _trajectory(protocol: Protocol, point: np.ndarray, theta: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Return the point robot's positions (STEPS + 1, 3) under normalised gradient ascent on v_R . Q."""
    positions = []
    for _ in range(STEPS + 1):
        ablated, pullback = protocol.beam.ablate_vjp(point, protocol.center, theta)
        positions.append(ablated[0])
        grad = pullback(reference[None, :])
        theta = theta + STEP * grad / max(np.linalg.norm(grad), 1e-300)
    return np.array(positions)


def _errors(trajectory: np.ndarray, reference: np.ndarray) -> np.ndarray:
    steps = np.diff(trajectory[:, :2], axis=0)
    target = reference[:2] / np.linalg.norm(reference[:2])
    cosine = steps @ target / np.linalg.norm(steps, axis=1)
    return np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0)))


def run_test1(protocol: Protocol) -> tuple[dict, dict, dict[str, Figure]]:
    """Run Test 1; return the JSON summary, the full results and the figures."""
    references = reference_vectors(protocol.initial_angles[..., 0].size, protocol.seed)
    trajectories = np.empty((len(references), len(protocol.points), STEPS + 1, 3))
    errors = np.empty((len(references), len(protocol.points), STEPS))
    for case, reference in enumerate(references):
        horizontal = np.array([reference[0], reference[1], 0.0])
        for index, point in enumerate(protocol.points):
            trajectories[case, index] = _trajectory(protocol, point[None, :], np.zeros(3), horizontal)
            errors[case, index] = _errors(trajectories[case, index], reference)
    summary = {
        "test": "test1",
        "n_cases": int(errors.shape[0] * errors.shape[1]),
        "n_reference_vectors": len(references),
        "n_steps": int(errors.size),
        "orientation_error_deg_median": float(np.median(errors)),
        "orientation_error_deg_p95": float(np.percentile(errors, 95)),
        "orientation_error_deg_max": float(errors.max()),
    }
    results = {
        **summary,
        "step_deg": float(np.degrees(STEP)),
        "reference_vectors": references.tolist(),
        "orientation_error_deg_per_case_mean": errors.mean(axis=2).tolist(),
    }
    figures = {"orientation_error_histogram": _histogram(errors), "trajectories_3d": _paths(trajectories, references)}
    return summary, results, figures


def _histogram(errors: np.ndarray) -> Figure:
    figure = Figure(figsize=(6, 4), layout="constrained")
    axes = figure.add_subplot()
    axes.hist(errors.ravel(), bins=60, color="tab:blue")
    axes.axvline(np.median(errors), color="k", ls="--", label=f"median {np.median(errors):.2f} deg")
    axes.axvline(np.percentile(errors, 95), color="tab:red", ls=":", label=f"95 % {np.percentile(errors, 95):.2f} deg")
    axes.set(xlabel="orientation error in the xy plane (deg)", ylabel="steps",
             title="Test 1: following reference vectors")
    axes.legend()
    return figure


def _paths(trajectories: np.ndarray, references: np.ndarray) -> Figure:
    figure = Figure(figsize=(10, 8), layout="constrained")
    for panel in range(4):
        axes = figure.add_subplot(2, 2, panel + 1, projection="3d")
        for path in trajectories[panel] / MM:
            axes.plot(path[:, 0], path[:, 1], path[:, 2], lw=0.8)
            axes.scatter(*path[-1], s=4, color="k")
        start = trajectories[panel, :, 0].mean(axis=0) / MM
        axes.quiver(*start, *references[panel], length=0.6, color="tab:red", lw=2)
        axes.set(xlabel="x (mm)", ylabel="y (mm)", zlabel="z (mm)", title=f"reference vector {panel}")
    return figure
