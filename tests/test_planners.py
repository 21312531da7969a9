"""Orientation planners: one interface, each method's contract, validation, and the Test-3 comparison."""

import math

import numpy as np
import pytest

from lasersim import NonFiniteError, ParameterError, incident_vector
from lasersim.planners.box import DEFAULT_LOWER, DEFAULT_UPPER
from lasersim.planners.plan import METHODS, plan
from lasersim.planners.projected_gradient import DEFAULT_STEP
from lasersim.planners.protocol import project_protocol


@pytest.fixture(scope="module")
def protocol():
    return project_protocol(0)


@pytest.mark.parametrize("method", list(METHODS))
@pytest.mark.parametrize("boundary", [0, 2, 5])
def test_every_method_reduces_or_keeps_zero_cost_and_reports_consistently(protocol, method, boundary):
    objective = protocol.objective(boundary)
    theta0 = protocol.initial_angles[boundary, 0]
    result = plan(objective, theta0, method=method)
    assert result.method == method
    assert result.initial_cost == pytest.approx(objective.value(theta0), rel=1e-12, abs=1e-18)
    assert result.cost == pytest.approx(objective.value(result.theta), rel=1e-9, abs=1e-15)
    assert result.cost < result.initial_cost or result.initial_cost == result.cost == 0.0
    assert ((result.theta >= DEFAULT_LOWER) & (result.theta <= DEFAULT_UPPER)).all()
    np.testing.assert_allclose(result.v, incident_vector(result.theta), atol=1e-15)
    assert len(result.theta_history) == len(result.cost_history)
    np.testing.assert_array_equal(result.theta_history[0], theta0)
    assert result.wall_time > 0 and result.evaluations >= 1


def test_first_projected_gradient_step_is_the_clipped_mean_gradient_step(protocol):
    objective = protocol.objective(1)
    theta0 = protocol.initial_angles[1, 3]
    result = plan(objective, theta0, method="proj_gd", max_iterations=1)
    _, grad = objective.value_and_grad(theta0)
    expected = np.clip(theta0 - DEFAULT_STEP * grad / objective.n_points, DEFAULT_LOWER, DEFAULT_UPPER)
    np.testing.assert_allclose(result.theta_history[1], expected, rtol=1e-12, atol=1e-15)


def test_data_selection_keeps_the_top_30_percent_after_the_first_iteration(protocol):
    objective = protocol.objective(1)
    result = plan(objective, protocol.initial_angles[1, 2], method="proj_gd_selection", max_iterations=8, patience=8)
    keep = math.ceil(0.3 * objective.n_points)
    assert result.selected[0] == objective.n_points
    assert set(result.selected[1:]) == {keep}
    # the second step uses the gradient of the points whose cost fell most in the first step
    first, second = result.theta_history[:2]
    gain = objective.point_costs(second) - objective.point_costs(first)
    weights = np.zeros(objective.n_points)
    weights[np.argsort(gain, kind="stable")[:keep]] = 1.0
    direction = objective.evaluate(second)[1](weights) / keep
    expected = np.clip(second - DEFAULT_STEP * direction, DEFAULT_LOWER, DEFAULT_UPPER)
    np.testing.assert_allclose(result.theta_history[2], expected, rtol=1e-12, atol=1e-15)


def test_grid_search_returns_the_best_node_of_its_lattice(protocol):
    objective = protocol.objective(2)
    result = plan(objective, np.zeros(3), method="grid", resolution=np.radians(5.0))
    axis = np.radians(np.arange(-30.0, 30.1, 5.0))
    brute = min(objective.value([x, y, 0.0]) for x in axis for y in axis)
    assert result.cost == pytest.approx(brute, rel=1e-12)
    assert result.iterations == 13 * 13 + 1


def test_multistart_matches_the_grid_optimum_on_every_boundary(protocol):
    """One case per boundary here; all 54 Test-3 cases are checked in test_experiments.py."""
    for boundary in range(len(protocol.fields)):
        objective = protocol.objective(boundary)
        theta0 = protocol.initial_angles[boundary, 4]
        ours = plan(objective, theta0, method="multistart").cost
        grid = plan(objective, theta0, method="grid").cost
        assert ours <= 1.05 * grid + 1e-4 * 1e-3 * objective.n_points


def test_bad_input_raises_clear_errors(protocol):
    objective = protocol.objective(0)
    with pytest.raises(ParameterError, match="inverted"):
        plan(objective, np.zeros(3), DEFAULT_UPPER, DEFAULT_LOWER - 0.1)
    with pytest.raises(NonFiniteError, match="lower"):
        plan(objective, np.zeros(3), [np.nan, 0.0, 0.0], DEFAULT_UPPER)
    with pytest.raises(NonFiniteError, match="upper"):
        plan(objective, np.zeros(3), DEFAULT_LOWER, [np.inf, 0.0, 0.0])
    with pytest.raises(ParameterError, match="outside the box"):
        plan(objective, [0.0, 0.0, 0.1])
    with pytest.raises(NonFiniteError, match="theta0"):
        plan(objective, [np.nan, 0.0, 0.0])
    with pytest.raises(ParameterError, match="unknown planner"):
        plan(objective, np.zeros(3), method="simplex")
    with pytest.raises(ParameterError, match="no option selection"):
        plan(objective, np.zeros(3), method="proj_gd", selection=0.3)
    with pytest.raises(ParameterError, match="no option stepsize"):
        plan(objective, np.zeros(3), method="lbfgsb", stepsize=1.0)
    with pytest.raises(ParameterError, match="selection"):
        plan(objective, np.zeros(3), method="proj_gd_selection", selection=1.5)
    with pytest.raises(ParameterError, match="seeds"):
        plan(objective, np.zeros(3), method="multistart", seeds=1)
