"""Baseline planners on the same box: scipy's L-BFGS-B, and an exhaustive grid search (ground truth)."""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize

from lasersim.budget import check_budget
from lasersim.objective import ContourObjective
from lasersim.planners.result import PlanResult
from lasersim.validation import as_count, as_positive

_MM = 1e-3


def lbfgsb(
    objective: ContourObjective,
    theta0: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    *,
    max_iterations: int = 100,
) -> PlanResult:
    """Minimise f with ``scipy.optimize.minimize(method="L-BFGS-B")`` and the analytic gradient.

    f is handed over in millimetres so that scipy's absolute gradient tolerance
    is meaningful; the result is reported in metres.
    """
    max_iterations = as_count(max_iterations, "max_iterations")
    history, thetas = [objective.value(theta0)], [theta0]
    evaluations = [0]

    def fun(theta: np.ndarray) -> tuple[float, np.ndarray]:
        evaluations[0] += 1
        value, grad = objective.value_and_grad(theta)
        return value / _MM, grad / _MM

    def callback(intermediate_result) -> None:  # scipy passes the OptimizeResult under this name
        history.append(float(intermediate_result.fun) * _MM)
        thetas.append(np.array(intermediate_result.x))

    solution = minimize(
        fun,
        theta0,
        jac=True,
        method="L-BFGS-B",
        bounds=list(zip(lower, upper)),
        callback=callback,
        options={"maxiter": max_iterations, "ftol": 1e-12, "gtol": 1e-9},
    )
    theta, cost = solution.x, float(solution.fun) * _MM
    if cost > history[0]:  # never hand back worse than the start
        theta, cost = theta0, history[0]
    selected = [objective.n_points] * (len(history) - 1)
    return PlanResult.of("lbfgsb", objective, theta, cost, history, thetas, solution.nit, evaluations[0] + 1, selected)


def grid_axes(lower: np.ndarray, upper: np.ndarray, resolution: float) -> list[np.ndarray]:
    """Return per-axis samples from ``lower`` to ``upper`` at most ``resolution`` apart (one where they meet).

    Raises:
        ConfigError: the grid's nodes (M, 3) would exceed :data:`lasersim.budget.ARRAY_BUDGET_BYTES`.
    """
    spans = np.ceil((upper - lower) / resolution - 1e-9) + 1
    check_budget("resolution", float(resolution), spans, item_bytes=24)
    counts = spans.astype(int)
    return [np.linspace(lo, hi, count) for lo, hi, count in zip(lower, upper, counts)]


def grid_nodes(theta0: np.ndarray, axes: list[np.ndarray]) -> np.ndarray:
    """Return ``theta0`` then every node of the grid of per-axis samples ``axes`` (first axis slowest), (M, 3)."""
    return np.vstack((theta0, np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)))


def grid_search(
    objective: ContourObjective,
    theta0: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    *,
    resolution: float = np.radians(1.0),
    batch: int = 512,
) -> PlanResult:
    """Evaluate f on every node of a grid over the box (``resolution`` radians apart) and keep the best.

    ``theta0`` is evaluated too, so the plan never ends above its start.
    """
    resolution, batch = as_positive(resolution, "resolution"), as_count(batch, "batch")
    thetas = grid_nodes(theta0, grid_axes(lower, upper, resolution))
    costs = np.concatenate([objective.values(thetas[i : i + batch]) for i in range(0, len(thetas), batch)])
    best = int(np.argmin(costs))
    history = [float(costs[0]), float(costs[best])]
    path = [theta0, thetas[best]]
    return PlanResult.of("grid", objective, thetas[best], costs[best], history, path, len(thetas), len(thetas))
