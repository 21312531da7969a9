"""Rotation model v = Rx Ry Rz v0: against scipy's intrinsic XYZ rotations and finite differences."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from lasersim import (
    PERPENDICULAR,
    NonFiniteError,
    ParameterError,
    ShapeError,
    angle_between,
    angles_from_direction,
    incident_vector,
    incident_vector_jacobian,
    rotation_matrix,
)

ANGLES = st.lists(st.floats(-np.pi, np.pi), min_size=3, max_size=3).map(np.array)
VECTORS = st.lists(st.floats(-10.0, 10.0), min_size=3, max_size=3).map(np.array).filter(
    lambda v: np.linalg.norm(v) > 1e-3
)


@settings(max_examples=100, deadline=None)
@given(theta=ANGLES, v0=VECTORS)
def test_incident_vector_is_unit_and_equals_intrinsic_xyz_rotation(theta, v0):
    v = incident_vector(theta, v0)
    assert np.linalg.norm(v) == pytest.approx(1.0, abs=1e-14)
    expected = Rotation.from_euler("XYZ", theta).apply(v0 / np.linalg.norm(v0))
    np.testing.assert_allclose(v, expected, atol=1e-14)
    matrix = rotation_matrix(theta)
    np.testing.assert_allclose(matrix @ matrix.T, np.eye(3), atol=1e-14)
    assert np.linalg.det(matrix) == pytest.approx(1.0, abs=1e-14)


@settings(max_examples=60, deadline=None)
@given(theta=ANGLES, v0=VECTORS)
def test_jacobian_equals_central_differences(theta, v0):
    step = 1e-6
    numeric = np.column_stack([
        (incident_vector(theta + step * e, v0) - incident_vector(theta - step * e, v0)) / (2.0 * step)
        for e in np.eye(3)
    ])
    np.testing.assert_allclose(incident_vector_jacobian(theta, v0), numeric, atol=1e-9)


def test_zero_angles_give_v0_and_theta_z_is_inert_for_v0_along_z():
    np.testing.assert_array_equal(incident_vector(np.zeros(3)), PERPENDICULAR)
    np.testing.assert_allclose(incident_vector([0.0, 0.0, 0.0], [0.0, 0.0, -5.0]), PERPENDICULAR)
    theta = np.radians([20.0, -35.0, 0.0])
    np.testing.assert_allclose(incident_vector(theta + [0.0, 0.0, 1.3]), incident_vector(theta), atol=1e-15)
    jacobian = incident_vector_jacobian(theta)
    np.testing.assert_allclose(jacobian[:, 2], 0.0, atol=1e-15)
    assert np.linalg.matrix_rank(jacobian) == 2
    # Every column is orthogonal to v: the angles only turn a unit vector.
    np.testing.assert_allclose(incident_vector(theta) @ jacobian, 0.0, atol=1e-15)
    # The shared default is read-only: no caller can turn every later default pulse.
    with pytest.raises(ValueError):
        PERPENDICULAR[2] = 1.0


@settings(max_examples=60, deadline=None)
@given(tx=st.floats(-1.5, 1.5), ty=st.floats(-1.5, 1.5))
def test_angles_from_direction_inverts_incident_vector(tx, ty):
    v = incident_vector([tx, ty, 0.0])
    theta = angles_from_direction(v)
    assert theta[2] == 0.0
    np.testing.assert_allclose(incident_vector(theta), v, atol=1e-14)
    np.testing.assert_allclose(theta[:2], [tx, ty], atol=1e-9)


@pytest.mark.parametrize(
    ("theta", "v0", "error"),
    [
        ([0.0, 0.0], PERPENDICULAR, ShapeError),
        (np.zeros((3, 1)), PERPENDICULAR, ShapeError),
        ([np.nan, 0.0, 0.0], PERPENDICULAR, NonFiniteError),
        ([0.0, np.inf, 0.0], PERPENDICULAR, NonFiniteError),
        (np.zeros(3), np.zeros(3), ParameterError),
        (np.zeros(3), [0.0, np.nan, 1.0], NonFiniteError),
        (np.zeros(3), [1.0, 2.0], ShapeError),
    ],
)
def test_bad_input_raises_named_errors(theta, v0, error):
    with pytest.raises(error):
        incident_vector(theta, v0)
    with pytest.raises(error):
        incident_vector_jacobian(theta, v0)


def test_angles_from_zero_direction_is_rejected():
    with pytest.raises(ParameterError, match="zero length"):
        angles_from_direction(np.zeros(3))
    with pytest.raises(ShapeError):
        rotation_matrix([1.0])


def test_angle_between_matches_arccos_and_stays_exact_for_tiny_angles():
    rng = np.random.default_rng(5)
    for _ in range(100):
        a, b = rng.normal(size=3), rng.normal(size=3)
        expected = np.arccos(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)))
        assert abs(angle_between(3.0 * a, b) - expected) < 1e-12
    tiny = 1e-9
    assert abs(angle_between([0.0, 0.0, -1.0], [np.sin(tiny), 0.0, -np.cos(tiny)]) - tiny) < 1e-20
    assert angle_between([0.0, 0.0, 1.0], [0.0, 0.0, -2.0]) == np.pi
    with pytest.raises(NonFiniteError):
        angle_between([np.nan, 0.0, 1.0], [0.0, 0.0, 1.0])


def test_angle_between_is_numpys_cross_formula_to_the_bit():
    """The scalar cross product gives np.cross's values: the same angles, bit for bit, at every scale."""
    rng = np.random.default_rng(5)
    a = rng.normal(size=(2000, 3))
    b = a + rng.normal(size=(2000, 3)) * rng.choice([1e-12, 1e-6, 1e-2, 1.0], size=(2000, 1))
    expected = [float(np.arctan2(np.linalg.norm(np.cross(x, y)), x @ y)) for x, y in zip(a, b)]
    assert [angle_between(x, y) for x, y in zip(a, b)] == expected
