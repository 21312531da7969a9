"""One entry point for every orientation planner: :func:`plan`."""

from __future__ import annotations

import inspect
import time
from dataclasses import replace
from functools import cache, partial

import numpy as np

from lasersim.beam import GaussianBeam
from lasersim.errors import LasersimError, ParameterError
from lasersim.objective import ContourObjective
from lasersim.planners.baselines import grid_axes, grid_search, lbfgsb
from lasersim.planners.box import DEFAULT_LOWER, DEFAULT_UPPER, check_box
from lasersim.planners.multistart import multistart_descent
from lasersim.planners.projected_gradient import projected_gradient_descent
from lasersim.planners.result import PlanResult
from lasersim.sdf import SignedDistanceField
from lasersim.validation import as_positive

METHODS = {
    "proj_gd_selection": projected_gradient_descent,
    "proj_gd": partial(projected_gradient_descent, selection=None),
    "lbfgsb": lbfgsb,
    "grid": grid_search,
    "multistart": multistart_descent,
}
"""Planner keys: the paper's Proj-GD with data selection, Proj-GD on all points, scipy L-BFGS-B,
exhaustive grid search (ground truth), and this project's multi-start projected BB descent."""


def plan(
    objective: ContourObjective,
    theta0,
    lower=DEFAULT_LOWER,
    upper=DEFAULT_UPPER,
    method: str = "proj_gd_selection",
    **options,
) -> PlanResult:
    """Minimise ``objective`` over the box ``lower <= theta <= upper`` (radians) from ``theta0``.

    Args:
        objective: the contour cost f(theta) and its gradient.
        theta0: (3,) initial incidence angles inside the box, radians.
        lower, upper: (3,) box bounds, radians (default: +-30 degrees about x and y, theta_z = 0).
        method: a key of :data:`METHODS`.
        **options: passed to the method (step sizes, iteration limits, grid resolution...).

    Raises:
        ParameterError: unknown method or option, inverted bounds, ``theta0`` outside the box.
        ShapeError: ``theta0`` or a bound is not a (3,) array of numbers.
        NonFiniteError: NaN or infinity in ``theta0`` or the bounds.
    """
    check_method(method, options)
    start, low, high = check_box(theta0, lower, upper)
    begin = time.perf_counter()
    result = METHODS[method](objective, start, low, high, **options)
    return replace(result, wall_time=time.perf_counter() - begin)


def method_options(method: str) -> tuple[str, ...]:
    """Names of the keyword options planner ``method`` takes (those :func:`plan` passes on)."""
    function = METHODS[method]
    fixed = function.keywords if isinstance(function, partial) else {}
    parameters = inspect.signature(function).parameters.values()
    return tuple(p.name for p in parameters if p.kind is p.KEYWORD_ONLY and p.name not in fixed)


def check_method(method: str, options) -> None:
    """Raise :class:`ParameterError` unless ``method`` is a planner and takes every name in ``options``."""
    if not isinstance(method, str) or method not in METHODS:
        raise ParameterError(f"unknown planner {method!r}; known: {', '.join(METHODS)}")
    unknown = sorted(set(options) - set(method_options(method)))
    if unknown:
        raise ParameterError(
            f"planner {method!r} has no option {', '.join(unknown)}; its options: {', '.join(method_options(method))}"
        )


@cache
def _probe() -> ContourObjective:
    """A one-point objective, zero everywhere (the point lies deep in the target): a planner's dry run."""
    field = SignedDistanceField(np.ones((2, 2, 2)), (-0.01, -0.01, -0.01), 0.02)
    return ContourObjective(GaussianBeam(1e-3, 1e-3), field, np.zeros((1, 3)), np.zeros(3))


def check_options(method: str, options, lower=DEFAULT_LOWER, upper=DEFAULT_UPPER) -> None:
    """Raise :class:`ParameterError` unless :func:`plan` takes ``method`` with these option *values* on the box.

    Every value goes through the method's own checks in a dry run on a one-point objective over
    the degenerate box ``[0, 0]^3`` (instant for every method); the grid's node count on the real
    box ``lower``, ``upper`` is checked against the memory budget (:func:`grid_axes`).
    """
    check_method(method, options)
    if method == "grid" and "resolution" in options:
        _, low, high = check_box(np.clip(np.zeros(3), lower, upper), lower, upper)
        grid_axes(low, high, as_positive(options["resolution"], "resolution"))
    try:
        plan(_probe(), np.zeros(3), np.zeros(3), np.zeros(3), method, **options)
    except LasersimError:
        raise
    except (TypeError, ValueError) as exc:  # a value the method could not use, e.g. a string iteration count
        raise ParameterError(f"planner {method!r}: bad option value ({exc})") from exc
