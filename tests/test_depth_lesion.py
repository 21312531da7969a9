"""DepthLesion: phi = (z + d) / sqrt(1 + |grad d|^2): exact on planes, exact sign and zero set, a distance near them."""

from dataclasses import dataclass

import numpy as np
import pytest

from lasersim.depth_lesion import DepthLesion, rim_window, smooth_step
from lasersim.errors import NonFiniteError
from lasersim.lesion import Lesion
from lasersim.sdf import SignedDistanceField
from lasersim.lesion_generators import generate

MM = 1e-3


@dataclass(frozen=True)
class Wedge(DepthLesion):
    slope: float

    def boundary_depth(self, xy):
        return self.slope * np.asarray(xy)[:, 0] + 1 * MM


def test_phi_is_the_exact_distance_to_a_plane():
    lesion = Wedge(0.5)
    points = np.random.default_rng(0).uniform(-1 * MM, 1 * MM, (100, 3))
    normal = np.array([0.5, 0.0, 1.0]) / np.sqrt(1.25)
    np.testing.assert_allclose(lesion.signed_distance(points), (points @ normal) + 1 * MM / np.sqrt(1.25), atol=1e-12)


def test_sign_and_zero_set_follow_the_boundary_depth():
    lesion = generate("blob", 3)
    rng = np.random.default_rng(1)
    xy = rng.uniform(-5 * MM, 5 * MM, (2000, 2))
    depth = lesion.boundary_depth(xy)
    z = -depth + rng.uniform(-0.5 * MM, 0.5 * MM, len(xy))
    phi = lesion.signed_distance(np.column_stack((xy, z)))
    np.testing.assert_array_equal(phi > 0, z > -depth)
    np.testing.assert_allclose(lesion.signed_distance(np.column_stack((xy, -depth))), 0.0, atol=1e-12)
    assert (np.abs(phi) <= np.abs(z + depth) + 1e-15).all()  # never more than the vertical distance


def test_tapers():
    np.testing.assert_allclose(smooth_step([-1.0, 0.0, 0.5, 1.0, 2.0]), [0.0, 0.0, 0.5, 1.0, 1.0])
    np.testing.assert_allclose(rim_window([-1 * MM, 0.25 * MM, 1 * MM], 0.5 * MM), [0.0, 0.5, 1.0])


def test_runs_of_equal_xy_give_the_same_phi_as_any_order():
    lesion = generate("terraced", 1)
    rng = np.random.default_rng(4)
    xy = np.repeat(rng.uniform(-4 * MM, 4 * MM, (50, 2)), 7, axis=0)
    points = np.column_stack((xy, rng.uniform(-3 * MM, 0.0, len(xy))))
    order = rng.permutation(len(points))
    np.testing.assert_array_equal(lesion.signed_distance(points)[order], lesion.signed_distance(points[order]))


@pytest.mark.parametrize(("kind", "seed"), [("blob", 3), ("terraced", 1), ("sloped_margin", 2)])
def test_the_target_mask_is_the_sign_of_phi_on_columns_through_the_boundary(kind, seed):
    lesion = generate(kind, seed)
    rng = np.random.default_rng(seed)
    xy = np.repeat(rng.uniform(-6 * MM, 6 * MM, (400, 2)), 6, axis=0)  # columns of 6 points, as the grids sample
    depth = np.repeat(lesion.boundary_depth(xy[::6]), 6)
    z = -depth + rng.choice([-0.3 * MM, -1e-12, 0.0, 1e-12, 0.3 * MM], len(xy))  # on, just off and off the boundary
    points = np.column_stack((xy, z))
    mask = lesion.target_mask(points)
    np.testing.assert_array_equal(mask, lesion.signed_distance(points) > 0.0)
    assert 0 < mask.sum() < len(mask)


@dataclass(frozen=True)
class Ramp(DepthLesion):
    def boundary_depth(self, xy):
        return 2.0 * np.asarray(xy)[:, 0]


def test_the_target_mask_follows_the_quotient_where_it_underflows():
    points = np.array([[0.0, 0.0, 5e-324], [0.0, 0.0, 1e-320]])  # z + d > 0; (z + d) / sqrt(5) is 0, then not
    assert Ramp().target_mask(points).tolist() == (Ramp().signed_distance(points) > 0.0).tolist() == [False, True]


def test_the_target_mask_follows_the_quotient_where_the_stretch_overflows():
    lesion = Wedge(1e200)  # |grad d|^2 overflows: phi = (z + d) / inf = 0 wherever d is finite
    points = np.array([[1e-210, 0.0, 0.5 * MM], [1e-210, 0.0, -2 * MM]])
    with np.errstate(over="ignore"):
        mask, phi = lesion.target_mask(points), lesion.signed_distance(points)
    assert mask.tolist() == (phi > 0.0).tolist() == [False, False]


def test_the_target_mask_of_a_subclass_with_its_own_distance_is_that_distances_sign():
    class Healthy(Wedge):
        def signed_distance(self, points):
            return np.full(len(points), -1.0)

    assert not Healthy(0.5).target_mask(np.zeros((3, 3))).any()  # z + d = 1 mm > 0, but its phi says healthy


@pytest.mark.parametrize(("kind", "seed"), [("blob", 3), ("terraced", 1), ("sloped_margin", 2)])
def test_the_field_from_columns_is_the_points_field_bit_for_bit(kind, seed):
    lesion = generate(kind, seed)
    args = ([-7 * MM, -6 * MM, -5 * MM], [6 * MM, 7 * MM, 0.2 * MM], [0.2 * MM, 0.25 * MM, 0.3 * MM])
    offset = [0.3 * MM, -1.1 * MM, 0.05 * MM]
    field, points_field = lesion.field(*args, offset=offset), Lesion.field(lesion, *args, offset=offset)
    assert field.values.shape == points_field.values.shape
    np.testing.assert_array_equal(field.values.view(np.int64), points_field.values.view(np.int64))
    np.testing.assert_array_equal(field.origin, points_field.origin)
    np.testing.assert_array_equal(field.spacing, points_field.spacing)


def test_the_field_of_a_subclass_with_its_own_distance_samples_that_distance():
    class Below(Wedge):
        def signed_distance(self, points):
            return -np.asarray(points)[:, 2]

    field = Below(0.5).field([-1 * MM] * 3, [1 * MM] * 3, 0.5 * MM)
    np.testing.assert_array_equal(field.values[0, 0], -np.linspace(-1 * MM, 1 * MM, 5))


def test_the_field_samples_no_points(monkeypatch):
    def refused(*args, **kwargs):
        raise AssertionError("the depth lesion's field sampled points")

    expected = Lesion.field(generate("blob", 3), [-2 * MM] * 3, [2 * MM] * 3, 0.5 * MM)
    monkeypatch.setattr(SignedDistanceField, "from_function", refused)
    field = generate("blob", 3).field([-2 * MM] * 3, [2 * MM] * 3, 0.5 * MM)
    np.testing.assert_array_equal(field.values, expected.values)


def test_a_field_whose_shifted_nodes_overflow_is_refused():
    with pytest.raises(NonFiniteError), np.errstate(over="ignore"):
        Ramp().field([-1e308, 0.0, 0.0], [-0.9e308, 1e-3, 1e-3], [5e306, 5e-4, 5e-4], offset=[1e308, 0.0, 0.0])
