"""Obstacle cost: the corrected eq. 5, its continuity and its derivative."""

import numpy as np
import pytest

from lasersim import NonFiniteError, ParameterError, ShapeError
from lasersim.obstacle_cost import PAPER_THRESHOLD, ObstacleCost

EPS = PAPER_THRESHOLD


def _piecewise(phi, eps=EPS):
    """The corrected eq. 5, branch by branch as DESIGN.md writes it."""
    return np.array([-p + eps / 2 if p < 0 else (p - eps) ** 2 / (2 * eps) if p <= eps else 0.0 for p in phi])


def test_matches_the_piecewise_definition():
    phi = np.linspace(-3 * EPS, 3 * EPS, 2001)
    np.testing.assert_allclose(ObstacleCost(EPS).value(phi), _piecewise(phi), rtol=1e-13, atol=1e-18)


@pytest.mark.parametrize("knot", [0.0, EPS])
def test_value_and_derivative_are_continuous_at_the_knots(knot):
    cost = ObstacleCost(EPS)
    for delta in (1e-9, 1e-12):
        left, right = cost.value_and_derivative(np.array([knot - delta, knot + delta]))
        assert abs(left[0] - left[1]) < 2 * delta
        assert abs(right[0] - right[1]) < 2 * delta / EPS
    value, slope = cost.value_and_derivative(np.array([0.0, EPS]))
    np.testing.assert_allclose(value, [EPS / 2, 0.0])
    np.testing.assert_allclose(slope, [-1.0, 0.0])


def test_derivative_matches_central_differences():
    cost = ObstacleCost(EPS)
    phi = np.random.default_rng(3).uniform(-2 * EPS, 2 * EPS, 500)
    step = 1e-9
    central = (cost.value(phi + step) - cost.value(phi - step)) / (2 * step)
    np.testing.assert_allclose(cost.derivative(phi), central, rtol=0, atol=1e-6)
    assert (cost.derivative(phi) <= 0).all() and (cost.derivative(phi) >= -1).all()


def test_bad_input_raises():
    with pytest.raises(ParameterError, match="eps"):
        ObstacleCost(0.0)
    with pytest.raises(NonFiniteError, match="eps"):
        ObstacleCost(np.nan)
    with pytest.raises(NonFiniteError, match="phi"):
        ObstacleCost().value([0.0, np.nan])
    with pytest.raises(ShapeError, match="phi"):
        ObstacleCost().value(np.zeros((2, 2)))
