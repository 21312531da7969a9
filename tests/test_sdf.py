"""Signed distance fields: mask and analytic builders, trilinear lookup, outside-grid policy."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.ndimage import map_coordinates

from lasersim import DegenerateDataError, EmptyInputError, NonFiniteError, ParameterError, ShapeError
from lasersim.sdf import SignedDistanceField

H = 1e-4  # 0.1 mm voxels
N = 41
ORIGIN = np.full(3, -20 * H)
DIAGONAL = np.sqrt(3.0) * H


def _nodes() -> np.ndarray:
    axis = ORIGIN[0] + H * np.arange(N)
    return np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1)


def _sphere_distance(points, radius=1.2e-3, centre=(1e-5, -3e-5, 2e-5)):
    return radius - np.linalg.norm(np.asarray(points) - centre, axis=-1)


def _plane_distance(points, normal=(0.3, -0.5, 0.8), offset=1e-4):
    unit = np.asarray(normal) / np.linalg.norm(normal)
    return offset - np.asarray(points) @ unit  # target on the side against the normal


@pytest.fixture
def rng():
    return np.random.default_rng(7)


@pytest.fixture(scope="module")
def sphere_field():
    return SignedDistanceField.from_mask(_sphere_distance(_nodes()) > 0, H, ORIGIN)


@pytest.fixture(scope="module")
def plane_field():
    return SignedDistanceField.from_mask(_plane_distance(_nodes()) > 0, H, ORIGIN)


@pytest.mark.parametrize("name", ["sphere", "plane"])
def test_mask_field_matches_analytic_distance_within_voxel_diagonal(name, sphere_field, plane_field, rng):
    field, exact = {"sphere": (sphere_field, _sphere_distance), "plane": (plane_field, _plane_distance)}[name]
    nodes = _nodes()
    assert np.abs(field.values - exact(nodes)).max() < DIAGONAL
    points = rng.uniform(ORIGIN, -ORIGIN, (5000, 3))
    assert np.abs(field.value(points) - exact(points)).max() < DIAGONAL


def test_grid_aligned_plane_is_exact_at_nodes():
    mask = np.zeros((6, 5, 7), bool)
    mask[:, :, :3] = True  # boundary half-way between z index 2 and 3
    spacing = (2e-4, 3e-4, 1e-4)
    field = SignedDistanceField.from_mask(mask, spacing, (0.0, 0.0, 0.0))
    z = np.arange(7) * 1e-4
    np.testing.assert_allclose(field.values[2, 3], 2.5e-4 - z, atol=1e-15)


@pytest.mark.parametrize("name", ["sphere", "plane"])
def test_sign_is_correct_everywhere(name, sphere_field, plane_field, rng):
    field, exact = {"sphere": (sphere_field, _sphere_distance), "plane": (plane_field, _plane_distance)}[name]
    mask = exact(_nodes()) > 0
    assert (np.sign(field.values) == np.where(mask, 1.0, -1.0)).all()  # |phi| >= h/2 at every node
    points = rng.uniform(ORIGIN, -ORIGIN, (20000, 3))
    clear = np.abs(exact(points)) > DIAGONAL
    assert (np.sign(field.value(points[clear])) == np.sign(exact(points[clear]))).all()


def test_trilinear_value_matches_scipy_map_coordinates(sphere_field, rng):
    points = rng.uniform(ORIGIN, -ORIGIN, (3000, 3))
    reference = map_coordinates(sphere_field.values, ((points - ORIGIN) / H).T, order=1)
    np.testing.assert_allclose(sphere_field.value(points), reference, rtol=0, atol=1e-15)


def _away_from_faces(points, field):
    """Move points to the interior of their cells so that a finite difference does not cross a face."""
    index = (points - field.origin) / field.spacing
    cell = np.floor(index)
    return field.origin + (cell + np.clip(index - cell, 0.05, 0.95)) * field.spacing


def _central_difference(field, points, step=1e-9):
    return np.stack(
        [(field.value(points + step * e) - field.value(points - step * e)) / (2 * step) for e in np.eye(3)], axis=1
    )


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), spread=st.floats(0.5, 3.0))
def test_gradient_matches_finite_differences_inside_and_outside(sphere_field, seed, spread):
    rng = np.random.default_rng(seed)
    points = _away_from_faces(rng.uniform(spread * ORIGIN, -spread * ORIGIN, (200, 3)), sphere_field)
    value, grad = sphere_field.value_and_gradient(points)
    np.testing.assert_array_equal(value, sphere_field.value(points))
    np.testing.assert_allclose(grad, _central_difference(sphere_field, points), rtol=0, atol=1e-5)


def test_outside_policy_is_clamped_value_minus_distance(sphere_field, rng):
    inside = rng.uniform(ORIGIN, -ORIGIN, (500, 3))
    direction = rng.normal(size=(500, 3))
    far = inside + 5e-3 * direction
    clamped = np.clip(far, ORIGIN, -ORIGIN)
    expected = sphere_field.value(clamped) - np.linalg.norm(far - clamped, axis=1)
    np.testing.assert_allclose(sphere_field.value(far), expected, rtol=0, atol=1e-15)
    # conservative: never more target-like than the true (1-Lipschitz) distance allows
    assert (sphere_field.value(far) <= _sphere_distance(far) + DIAGONAL).all()
    # continuous across the box faces
    face = np.array([-ORIGIN[0], 1e-4, -2e-4])
    for eps in (1e-9, 1e-12):
        assert abs(sphere_field.value([face + [eps, 0, 0]])[0] - sphere_field.value([face - [eps, 0, 0]])[0]) < 2e-8


def test_outside_gradient_points_back_into_the_grid(sphere_field):
    value, grad = sphere_field.value_and_gradient([[0.0, 0.0, 9e-3]])  # straight above the box
    np.testing.assert_allclose(grad[0, :2], sphere_field.value_and_gradient([[0.0, 0.0, -ORIGIN[2]]])[1][0, :2])
    assert grad[0, 2] == pytest.approx(-1.0)
    assert value[0] == pytest.approx(sphere_field.value([[0.0, 0.0, -ORIGIN[2]]])[0] - (9e-3 + ORIGIN[2]))


def test_from_function_samples_the_analytic_field():
    field = SignedDistanceField.from_function(_sphere_distance, ORIGIN, -ORIGIN, H)
    assert field.values.shape == (N, N, N)
    np.testing.assert_allclose(field.upper, -ORIGIN, atol=1e-15)
    np.testing.assert_allclose(field.values, _sphere_distance(_nodes()), atol=1e-15)


def test_bad_masks_and_parameters_raise_clear_errors():
    mask = np.zeros((4, 4, 4), bool)
    with pytest.raises(DegenerateDataError, match="no target"):
        SignedDistanceField.from_mask(mask, H)
    with pytest.raises(DegenerateDataError, match="no healthy"):
        SignedDistanceField.from_mask(~mask, H)
    mask[1, 1, 1] = True
    with pytest.raises(NonFiniteError, match="spacing"):
        SignedDistanceField.from_mask(mask, (H, np.nan, H))
    with pytest.raises(NonFiniteError, match="spacing"):
        SignedDistanceField.from_mask(mask, np.inf)
    with pytest.raises(ParameterError, match="spacing"):
        SignedDistanceField.from_mask(mask, (H, 0.0, H))
    with pytest.raises(ShapeError, match="boolean"):
        SignedDistanceField.from_mask(mask.astype(int), H)
    with pytest.raises(ShapeError, match="3D"):
        SignedDistanceField.from_mask(mask[0], H)
    with pytest.raises(NonFiniteError, match="values"):
        SignedDistanceField(np.full((2, 2, 2), np.nan), (0, 0, 0), H)
    with pytest.raises(ShapeError, match="values"):
        SignedDistanceField(np.zeros((2, 1, 2)), (0, 0, 0), H)
    with pytest.raises(ParameterError, match="upper"):
        SignedDistanceField.from_function(_sphere_distance, -ORIGIN, ORIGIN, H)
    with pytest.raises(ShapeError, match="function"):
        SignedDistanceField.from_function(lambda p: p, ORIGIN, -ORIGIN, H)


@pytest.mark.parametrize("n", [1, 2, (1 << 14) + 1])
def test_lookup_leaves_the_points_untouched(sphere_field, n):
    points = np.random.default_rng(n).uniform(2 * ORIGIN, -2 * ORIGIN, (n, 3))
    before = points.copy()
    value, grad = sphere_field.value_and_gradient(points)
    np.testing.assert_array_equal(points, before)
    np.testing.assert_array_equal(sphere_field.value(points), value)
    np.testing.assert_array_equal(points, before)


def test_bad_points_raise_clear_errors(sphere_field):
    with pytest.raises(NonFiniteError, match="points"):
        sphere_field.value([[0.0, np.nan, 0.0]])
    with pytest.raises(EmptyInputError, match="points"):
        sphere_field.value_and_gradient(np.zeros((0, 3)))
    with pytest.raises(ShapeError, match="points"):
        sphere_field.value(np.zeros((4, 2)))
