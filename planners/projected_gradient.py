r"""The paper's projected gradient descent with data selection (section II.E, eqs. 9-11).

One iteration, with step :math:`\alpha` (rad^2/m) and the selected points :math:`S_k`:

.. math::

    \theta^{k+1} = \operatorname{clip}\Big(\theta^k - \frac{\alpha}{|S_k|}
        \sum_{i \in S_k} \nabla_\theta C_i(\theta^k),\ \theta_1, \theta_2\Big).

Data selection (eq. 11): after the step, each point's gain
:math:`C_i(\theta^{k+1}) - C_i(\theta^k)` is ranked in increasing order (largest
reduction first) and the top ``fraction`` of the points make :math:`S_{k+1}`;
:math:`S_0` is every point. Without selection every iteration uses every point.
The gradient is averaged over :math:`S_k` so that one step size serves any
number of points. The plan stops when the step moves theta less than
``tolerance`` (radians), the cost is zero, the best mean cost per point has not
improved by ``cost_tolerance`` (metres) in ``patience`` iterations, or after
``max_iterations``; it returns the best iterate seen (the fixed step may
overshoot), with every iterate's cost in the history.
"""

from __future__ import annotations

import math

import numpy as np

from lasersim.errors import ParameterError
from lasersim.objective import ContourObjective
from lasersim.planners.box import project
from lasersim.planners.result import PlanResult
from lasersim.validation import as_count, as_positive

DEFAULT_STEP = 150.0
"""Step alpha on the mean cost gradient, rad^2 per metre: about 8.6 degrees per step at 1 mm/rad."""
DEFAULT_FRACTION = 0.3
"""The paper's share of points kept by data selection (top-N, N = 30 %)."""


def projected_gradient_descent(
    objective: ContourObjective,
    theta0: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    *,
    selection: float | None = DEFAULT_FRACTION,
    step: float = DEFAULT_STEP,
    max_iterations: int = 60,
    tolerance: float = 1e-6,
    cost_tolerance: float = 1e-7,
    patience: int = 5,
) -> PlanResult:
    """Run Proj-GD from ``theta0`` in the box; ``selection`` = share of points kept, or None for all."""
    step = as_positive(step, "step")
    tolerance = as_positive(tolerance, "tolerance")
    max_iterations, patience = as_count(max_iterations, "max_iterations"), as_count(patience, "patience")
    n = objective.n_points
    if selection is not None:
        fraction = as_positive(selection, "selection")
        if fraction > 1.0:
            raise ParameterError(f"selection must be a share in (0, 1], got {fraction}")
        keep = max(1, math.ceil(fraction * n))
    theta = theta0
    costs, gradient = objective.evaluate(theta)
    weights = np.ones(n)
    history, thetas, selected = [float(costs.sum())], [theta], []
    best_cost, best_theta = history[0], theta
    iterations = stalled = 0
    while iterations < max_iterations and history[-1] > 0.0 and stalled < patience:
        direction = gradient(weights) / weights.sum()
        candidate = project(theta - step * direction, lower, upper)
        if np.abs(candidate - theta).max() < tolerance:
            break
        new_costs, gradient = objective.evaluate(candidate)
        iterations += 1
        selected.append(int(weights.sum()))
        if selection is not None:
            order = np.argsort(new_costs - costs, kind="stable")  # most reduced first
            weights = np.zeros(n)
            weights[order[:keep]] = 1.0
        theta, costs = candidate, new_costs
        history.append(float(costs.sum()))
        thetas.append(theta)
        stalled = 0 if history[-1] < best_cost - cost_tolerance * n else stalled + 1
        if history[-1] < best_cost:
            best_cost, best_theta = history[-1], theta
    method = "proj_gd" if selection is None else "proj_gd_selection"
    evaluations = iterations + 1
    return PlanResult.of(method, objective, best_theta, best_cost, history, thetas, iterations, evaluations, selected)
