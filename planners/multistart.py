r"""Multi-start projected Barzilai-Borwein descent: this project's planner (method key ``multistart``).

The contour cost is non-convex over the box (narrow boundaries give several
basins, and the optimum often sits on the box's edge), so a single fixed-step
descent from the initial angle, as in the paper, can stall in the wrong basin or
crawl. This planner

1. evaluates f on a coarse grid over the box (``seeds`` nodes per free axis,
   corners included) and at ``theta0``, in one batched field lookup;
2. from the ``starts`` best of those (default: the best one) runs projected gradient descent with a
   Barzilai-Borwein step :math:`\alpha = s^\top s / s^\top y` and Armijo backtracking
   along the projection arc, :math:`f(P(\theta - \alpha g)) \le f(\theta) + c\, g^\top (P(\theta - \alpha g) - \theta)`,
   which makes every accepted step a descent step;
3. returns the best end point, never worse than ``theta0``.

Its cost history is f(theta0), then the refined seed's descent (its first entry the seed's cost).
"""

from __future__ import annotations

import numpy as np

from lasersim.budget import check_budget
from lasersim.objective import ContourObjective
from lasersim.planners.baselines import grid_nodes
from lasersim.planners.box import project
from lasersim.planners.result import PlanResult
from lasersim.validation import as_count

_ARMIJO = 1e-4
_BACKTRACKS = 20


def _descend(
    objective: ContourObjective,
    theta: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    max_iterations: int,
    tolerance: float,
    first_step: float,
) -> tuple[np.ndarray, float, list[float], list[np.ndarray], int, int]:
    """Projected BB descent with Armijo backtracking; returns theta, f, histories, iterations, evaluations."""
    value, grad = objective.value_and_grad(theta)
    history, thetas, evaluations, iterations = [value], [theta], 1, 0
    alpha = first_step / max(np.abs(grad).max(), 1e-12)
    while iterations < max_iterations and value > 0.0:
        for _ in range(_BACKTRACKS):
            candidate = project(theta - alpha * grad, lower, upper)
            step = candidate - theta
            if np.abs(step).max() < tolerance:
                return theta, value, history, thetas, iterations, evaluations
            new_value, new_grad = objective.value_and_grad(candidate)
            evaluations += 1
            if new_value <= value + _ARMIJO * float(grad @ step):
                break
            alpha *= 0.5
        else:
            break
        change = new_grad - grad
        curvature = float(step @ change)
        alpha = float(step @ step) / curvature if curvature > 0.0 else 2.0 * alpha
        theta, value, grad = candidate, new_value, new_grad
        history.append(value)
        thetas.append(theta)
        iterations += 1
    return theta, value, history, thetas, iterations, evaluations


def multistart_descent(
    objective: ContourObjective,
    theta0: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    *,
    seeds: int = 5,
    starts: int = 1,
    max_iterations: int = 25,
    tolerance: float = 1e-6,
    first_step: float = 0.05,
) -> PlanResult:
    """Plan from the best coarse-grid seeds with projected BB descent (see the module docstring).

    Args:
        seeds: grid nodes per free axis of the box (>= 2).
        starts: number of best seeds refined (>= 1).
        max_iterations: descent iterations per start.
        tolerance: stop when a step moves theta less than this, radians.
        first_step: largest angle change of the first step, radians.
    """
    seeds, starts = as_count(seeds, "seeds", 2), as_count(starts, "starts")
    max_iterations = as_count(max_iterations, "max_iterations")
    check_budget("seeds", seeds, (seeds, seeds), item_bytes=24)  # the seed grid over two free axes
    axes = [np.linspace(lo, hi, seeds if hi > lo else 1) for lo, hi in zip(lower, upper)]
    candidates = grid_nodes(theta0, axes)
    seed_costs = objective.values(candidates)
    evaluations, iterations = len(candidates), 0
    best = None
    for index in np.argsort(seed_costs, kind="stable")[:starts]:
        theta, value, history, path, steps, count = _descend(
            objective, candidates[index], lower, upper, max_iterations, tolerance, first_step
        )
        evaluations += count
        iterations += steps
        if best is None or value < best[1]:
            best = (theta, value, history, path)
    theta, value, history, path = best
    if value > seed_costs[0]:
        theta, value = theta0, float(seed_costs[0])
    history, path = [float(seed_costs[0]), *history], [theta0, *path]
    selected = [objective.n_points] * (len(history) - 1)
    return PlanResult.of("multistart", objective, theta, value, history, path, iterations, evaluations, selected)
