"""Contour objective: value, per-point costs and the VJP gradient against finite differences."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lasersim import EmptyInputError, NonFiniteError, ShapeError, default_beam
from lasersim.boundaries import project_bowls
from lasersim.objective import ContourObjective, contour_cost
from lasersim.obstacle_cost import PAPER_THRESHOLD, ObstacleCost
from lasersim.rotation import incident_vector

MM = 1e-3
BEAM = default_beam()
GRID = 1e-3 * np.linspace(-1.0, 1.0, 7)
POINTS = np.stack(np.meshgrid(GRID, GRID, [0.0], indexing="ij"), axis=-1).reshape(-1, 3)
# grid nodes off the round numbers of the points, so that finite differences do not straddle cell faces
LOWER = np.array([-2.5137, -2.4871, -3.0213]) * MM
FIELDS = [bowl.field(LOWER, LOWER + 5.5 * MM, 0.1 * MM) for bowl in project_bowls()]


def _objective(index, center=(0.0, 0.0, 0.0)):
    return ContourObjective(BEAM, FIELDS[index], POINTS, center, PAPER_THRESHOLD)


def test_value_is_the_sum_of_costs_of_the_ablated_points():
    objective = _objective(2)
    theta = np.array([0.2, -0.1, 0.0])
    v = np.array([-np.sin(-0.1), np.sin(0.2) * np.cos(-0.1), -np.cos(0.2) * np.cos(-0.1)])  # Rx Ry (0, 0, -1)
    ablated = BEAM.ablate(POINTS, np.zeros(3), v)
    expected = ObstacleCost(PAPER_THRESHOLD).value(FIELDS[2].value(ablated))
    np.testing.assert_allclose(objective.point_costs(theta), expected, rtol=1e-12)
    assert objective.value(theta) == pytest.approx(expected.sum(), rel=1e-12)
    thetas = np.array([theta, [0.0, 0.3, 0.0], [-0.4, 0.1, 0.2]])
    np.testing.assert_allclose(objective.values(thetas), [objective.value(t) for t in thetas], rtol=1e-12)


def test_contour_cost_is_the_piecewise_cost_summed_over_the_ablated_points():
    v = np.array([0.1, -0.2, -1.0]) / np.linalg.norm([0.1, -0.2, -1.0])
    center = np.array([1e-4, -2e-4, 0.0])
    phi = FIELDS[1].value(BEAM.ablate(POINTS, center, v))
    eps = PAPER_THRESHOLD
    piecewise = np.where(phi < 0.0, -phi + eps / 2, np.where(phi <= eps, (phi - eps) ** 2 / (2 * eps), 0.0))
    assert (phi < 0.0).any() and (phi > eps).any()  # all three cases are summed
    cost = contour_cost(BEAM, FIELDS[1].value, POINTS, center, v, ObstacleCost(eps))
    assert cost == pytest.approx(piecewise.sum(), rel=1e-12, abs=1e-18)
    theta = np.array([0.3, 0.1, 0.0])  # the objective's value is this function of its own incident vector
    objective = ContourObjective(BEAM, FIELDS[1], POINTS, center)
    assert objective.value(theta) == contour_cost(BEAM, FIELDS[1].value, POINTS, center, incident_vector(theta),
                                                  ObstacleCost(eps))


@settings(max_examples=40, deadline=None)
@given(
    index=st.integers(0, 5),
    tx=st.floats(-0.6, 0.6),
    ty=st.floats(-0.6, 0.6),
    tz=st.floats(-np.pi, np.pi),
    cx=st.floats(-0.5e-3, 0.5e-3),
    cy=st.floats(-0.5e-3, 0.5e-3),
)
def test_gradient_matches_central_differences(index, tx, ty, tz, cx, cy):
    objective = _objective(index, (cx, cy, 0.0))
    theta = np.array([tx, ty, tz])
    value, grad = objective.value_and_grad(theta)
    assert value == pytest.approx(objective.value(theta), rel=1e-12)
    step = 1e-7
    forward = np.array([(objective.value(theta + step * e) - value) / step for e in np.eye(3)])
    backward = np.array([(value - objective.value(theta - step * e)) / step for e in np.eye(3)])
    central = 0.5 * (forward + backward)
    scale = max(np.abs(central).max(), 1e-6)
    # The trilinear field has kinks on its cell faces; where one lies within the step the one-sided
    # differences disagree and no difference quotient is the derivative: compare the smooth components.
    smooth = np.abs(forward - backward) <= 1e-4 * scale
    np.testing.assert_allclose(grad[smooth], central[smooth], rtol=0, atol=1e-4 * scale)


def test_weighted_gradient_matches_the_explicit_jacobian_contraction():
    objective = _objective(1, (0.2e-3, 0.0, 0.0))
    theta = np.array([0.15, -0.25, 0.05])
    costs, gradient = objective.evaluate(theta)
    weights = (np.arange(len(costs)) % 3 == 0).astype(float)  # a data selection
    ablated = objective.ablated(theta)
    phi, grad_phi = FIELDS[1].value_and_gradient(ablated)
    slope = ObstacleCost(PAPER_THRESHOLD).derivative(phi)
    jacobian = BEAM.jacobian(POINTS, objective.center, theta)
    expected = np.einsum("i,ij,ijk->k", weights * slope, grad_phi, jacobian)
    np.testing.assert_allclose(gradient(weights), expected, rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(costs, objective.point_costs(theta), rtol=1e-12)


def test_bad_input_raises():
    with pytest.raises(EmptyInputError, match="points"):
        ContourObjective(BEAM, FIELDS[0], np.zeros((0, 3)), np.zeros(3))
    with pytest.raises(NonFiniteError, match="center"):
        ContourObjective(BEAM, FIELDS[0], POINTS, [0.0, np.nan, 0.0])
    objective = _objective(0)
    with pytest.raises(NonFiniteError, match="theta"):
        objective.value_and_grad([np.nan, 0.0, 0.0])
    with pytest.raises(ShapeError, match="weights"):
        objective.evaluate(np.zeros(3))[1](np.ones(3))
    with pytest.raises(ShapeError, match="thetas"):
        objective.values(np.zeros((2, 2)))
