"""The result type every orientation planner returns."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lasersim.rotation import incident_vector


@dataclass(frozen=True)
class PlanResult:
    """Outcome of one orientation plan.

    Attributes:
        method: planner key (``proj_gd_selection``, ``proj_gd``, ``lbfgsb``, ``grid``, ``multistart``).
        theta: (3,) planned incidence angles, radians.
        v: (3,) planned unit incident vector v(theta).
        cost: f(theta), the summed obstacle cost of the contour, metres.
        initial_cost: f(theta0), metres.
        cost_history: f after each iteration, starting with f(theta0), metres.
        theta_history: (K + 1, 3) angles after each iteration, starting with theta0, radians.
        iterations: iterations of the method (grid: angles evaluated).
        evaluations: objective evaluations (value, or value and gradient).
        selected: how many points' gradients each iteration used (empty for gradient-free methods).
        wall_time: seconds spent in :func:`~lasersim.planners.plan.plan`.
    """

    method: str
    theta: np.ndarray
    v: np.ndarray
    cost: float
    initial_cost: float
    cost_history: tuple[float, ...]
    theta_history: np.ndarray
    iterations: int
    evaluations: int
    selected: tuple[int, ...]
    wall_time: float

    @classmethod
    def of(
        cls,
        method: str,
        objective,
        theta: np.ndarray,
        cost: float,
        history: Sequence[float],
        thetas: Sequence[np.ndarray],
        iterations: int,
        evaluations: int,
        selected: Sequence[int] = (),
    ) -> PlanResult:
        """Assemble a result (``wall_time`` 0: :func:`~lasersim.planners.plan.plan` fills it in)."""
        return cls(
            method=method,
            theta=np.array(theta, dtype=np.float64),
            v=incident_vector(theta, objective.v0),
            cost=float(cost),
            initial_cost=float(history[0]),
            cost_history=tuple(float(c) for c in history),
            theta_history=np.array(thetas, dtype=np.float64).reshape(-1, 3),
            iterations=int(iterations),
            evaluations=int(evaluations),
            selected=tuple(int(n) for n in selected),
            wall_time=0.0,
        )
