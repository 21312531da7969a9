"""Signed distance fields: mask and analytic builders, trilinear lookup, outside-grid policy."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.ndimage import map_coordinates

from lasersim import DegenerateDataError, EmptyInputError, NonFiniteError, ParameterError, ShapeError
from lasersim import sdf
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


ANISOTROPIC = (5e-5, 5e-5, 2e-4)  # 0.05 x 0.05 x 0.2 mm voxels, an OCT-like grid


def _slabs_of(planes, monkeypatch) -> None:
    """Make the edt path fill the field ``planes`` planes along axis 0 at a time (None: one slab)."""
    if planes is not None:
        monkeypatch.setattr(sdf, "_SLAB", 1 if planes == 1 else planes * 25 * 20)  # 25 x 20-voxel planes


@pytest.mark.parametrize("spacing", [(2e-4, 3e-4, 1e-4), ANISOTROPIC, (3e-4, 1e-4, 1e-4), H])
@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("planes", [None, 1])
def test_grid_aligned_plane_is_exact_at_nodes_along_every_axis(axis, spacing, planes, monkeypatch):
    _slabs_of(planes, monkeypatch)
    shape = [6, 5, 7]
    shape[axis] = 9
    index = np.indices(shape)[axis]
    mask = index < 4  # the boundary half-way between index 3 and 4 along ``axis``
    field = SignedDistanceField.from_mask(mask, spacing, (0.0, 0.0, 0.0))
    h = np.broadcast_to(spacing, (3,))[axis]
    np.testing.assert_allclose(field.values, (3.5 - index) * h, rtol=0, atol=1e-15)


def _anisotropic_nodes(shape=(61, 61, 19), spacing=ANISOTROPIC):
    origin = -(np.array(shape) - 1) / 2 * spacing
    axes = [origin[k] + spacing[k] * np.arange(shape[k]) for k in range(3)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1), origin


def test_anisotropic_sphere_is_within_a_voxel_diagonal_and_beats_the_smallest_spacing_offset():
    nodes, origin = _anisotropic_nodes()
    exact = _sphere_distance(nodes, radius=1.1e-3)
    field = SignedDistanceField.from_mask(exact > 0, ANISOTROPIC, origin)
    error = np.abs(field.values - exact)
    assert error.max() < np.linalg.norm(ANISOTROPIC)
    # near the poles the boundary runs across z: the offset is h_z / 2 there, not h_x / 2
    poles = (np.abs(nodes[..., 0]) < 2e-4) & (np.abs(nodes[..., 1]) < 2e-4) & (np.abs(exact) < 6e-4)
    legacy = field.values + np.where(exact > 0, 1.0, -1.0) * (0.5 * np.array(ANISOTROPIC) - 0.5 * min(ANISOTROPIC))[2]
    assert error[poles].mean() < 0.5 * np.abs(legacy - exact)[poles].mean()
    assert (np.sign(field.values) == np.where(exact > 0, 1.0, -1.0)).all()


@pytest.mark.parametrize("spacing", [ANISOTROPIC, (1e-4, 1.37e-4, 2.71e-4), H])
@pytest.mark.parametrize("planes", [None, 1, 3])
def test_edt_transform_agrees_with_the_scipy_reference(spacing, planes, rng, monkeypatch):
    _slabs_of(planes, monkeypatch)
    mask = rng.random((30, 25, 20)) < 0.4
    fast = SignedDistanceField.from_mask(mask, spacing, transform="edt")
    reference = SignedDistanceField.from_mask(mask, spacing, transform="scipy")
    assert fast.values.dtype == np.float64
    # float32 squared distances in units of the smallest spacing: exact for integer ratios
    tolerance = 1e-6 * min(np.broadcast_to(spacing, (3,)))
    np.testing.assert_allclose(fast.values, reference.values, rtol=0, atol=tolerance)


def _edge_masks() -> dict:
    one = np.zeros((9, 8, 7), bool)
    one[4, 3, 2] = True
    border = np.zeros((9, 8, 7), bool)
    border[:, :, 0] = True
    corner = np.zeros((2, 2, 2), bool)
    corner[0, 0, 0] = True
    return {"one target voxel": one, "one healthy voxel": ~one, "a border face": border, "2 x 2 x 2": corner}


@pytest.mark.parametrize("name", list(_edge_masks()))
@pytest.mark.parametrize("spacing", [ANISOTROPIC, (1e-4, 1.37e-4, 2.71e-4)])
def test_edt_agrees_with_the_reference_on_edge_masks(name, spacing):
    mask = _edge_masks()[name]
    fast = SignedDistanceField.from_mask(mask, spacing).values
    reference = SignedDistanceField.from_mask(mask, spacing, transform="scipy").values
    np.testing.assert_allclose(fast, reference, rtol=0, atol=1e-6 * min(spacing))
    assert (np.sign(fast) == np.where(mask, 1.0, -1.0)).all()


@pytest.mark.parametrize("spacing", [ANISOTROPIC, (1e-4, 1.37e-4, 2.71e-4), H])
def test_slabs_and_memory_layout_do_not_change_the_edt_field(spacing, rng, monkeypatch):
    mask = rng.random((30, 25, 20)) < 0.3
    whole = SignedDistanceField.from_mask(mask, spacing).values
    for planes in (1, 2, 7):  # slab faces inside the grid: axis 0's differences read the neighbouring planes
        _slabs_of(planes, monkeypatch)
        np.testing.assert_array_equal(SignedDistanceField.from_mask(mask, spacing).values, whole)
    strided = np.zeros((60, 25, 40), bool)
    strided[::2, :, ::-2] = mask  # its view below: the same mask, not contiguous, axis 2 reversed
    np.testing.assert_array_equal(SignedDistanceField.from_mask(strided[::2, :, ::-2], spacing).values, whole)


@pytest.mark.parametrize("spacing", [ANISOTROPIC, (1e-4, 1.37e-4, 2.71e-4), H])
def test_slab_pass_gives_the_whole_grid_offset_bit_for_bit(spacing, rng, monkeypatch):
    import edt

    _slabs_of(2, monkeypatch)
    mask = rng.random((30, 25, 20)) < 0.5
    step = np.broadcast_to(spacing, (3,)).astype(float)
    labels = mask.astype(np.uint8) + 1  # edt's multi-label transform: distance to the other label
    squared = edt.edtsq(labels, anisotropy=tuple(step / step.min()))
    raw = np.sqrt(squared, dtype=np.float64) * step.min() * np.where(mask, 1.0, -1.0)
    expected = raw - np.where(mask, 1.0, -1.0) * sdf._half_voxel(raw, step)  # np.gradient over the whole grid
    np.testing.assert_array_equal(SignedDistanceField.from_mask(mask, spacing).values, expected)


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
    with pytest.raises(NonFiniteError, match="origin"):
        SignedDistanceField.from_mask(mask, H, (0.0, np.inf, 0.0))
    with pytest.raises(ShapeError, match="origin"):
        SignedDistanceField.from_mask(mask, H, (0.0, 0.0))
    with pytest.raises(ShapeError, match="boolean"):
        SignedDistanceField.from_mask(mask.astype(int), H)
    with pytest.raises(ShapeError, match="3D"):
        SignedDistanceField.from_mask(mask[0], H)
    with pytest.raises(ParameterError, match="transform"):
        SignedDistanceField.from_mask(mask, H, transform="fmm")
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
