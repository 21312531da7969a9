"""Gaussian bowls: height, target region, and the signed distance against dense sampling."""

import numpy as np
import pytest

from lasersim import NonFiniteError, ParameterError, ShapeError, default_beam
from lasersim.boundaries import PROJECT_BOWL_WIDTHS, GaussianBowl, SlopedMargin, project_bowls
from lasersim.critical_lesion import NearCritical

MM = 1e-3


def _dense_distance(bowl, points):
    """Distance to the surface by brute force over a dense sampling of the whole (x, y) plane's meridians."""
    rho0 = np.hypot(points[:, 0] - bowl.center_xy[0], points[:, 1] - bowl.center_xy[1])
    rho = np.linspace(0.0, 12 * MM, 48001)
    xy = np.column_stack((bowl.center_xy[0] + rho, np.full_like(rho, bowl.center_xy[1])))
    z = bowl.height(xy)
    return np.array([np.sqrt(((rho - r) ** 2 + (z - h) ** 2).min()) for r, h in zip(rho0, points[:, 2])])


@pytest.mark.parametrize("bowl", project_bowls() + (GaussianBowl(3 * MM, 0.2 * MM, (-0.4 * MM, 1 * MM), 0.7 * MM),))
def test_signed_distance_is_the_euclidean_distance_with_the_right_sign(bowl):
    rng = np.random.default_rng(11)
    points = rng.uniform([-3 * MM, -3 * MM, -3.5 * MM], [3 * MM, 3 * MM, 1 * MM], (600, 3))
    points[:, :2] += bowl.center_xy
    points[:, 2] += bowl.surface_z
    distance = bowl.signed_distance(points)
    np.testing.assert_allclose(np.abs(distance), _dense_distance(bowl, points), rtol=0, atol=1e-6)
    above = points[:, 2] > bowl.height(points[:, :2])
    assert (np.sign(distance) == np.where(above, 1.0, -1.0)).all()
    # a point on the surface has distance zero
    on = np.column_stack((points[:, :2], bowl.height(points[:, :2])))
    np.testing.assert_allclose(bowl.signed_distance(on), 0.0, atol=1e-12)


def _points_near(bowl, count, seed):
    """Random points around ``bowl``, a tenth on its axis and a tenth on its surface."""
    points = np.random.default_rng(seed).uniform([-6 * MM, -6 * MM, -5 * MM], [6 * MM, 6 * MM, 1 * MM], (count, 3))
    points[:, :2] += bowl.center_xy
    points[: count // 10, :2] = bowl.center_xy
    surface = slice(count // 10, count // 5)
    points[surface, 2] = bowl.height(points[surface, :2])
    return points


@pytest.mark.parametrize("bowl", project_bowls()[::2] + (GaussianBowl(3 * MM, 0.2 * MM, (-0.4 * MM, 1 * MM),
                                                                  0.7 * MM),))
def test_target_mask_is_the_sign_of_the_distance(bowl):
    points = _points_near(bowl, 4000, 5)
    np.testing.assert_array_equal(bowl.target_mask(points), bowl.signed_distance(points) > 0.0)
    tubed = NearCritical({"kind": "gaussian_bowl", "depth": bowl.depth, "width": bowl.width,
                          "center_xy": list(bowl.center_xy), "surface_z": bowl.surface_z},
                         (0.0, -5 * MM, -4 * MM), (0.0, 5 * MM, -4 * MM), 0.5 * MM)
    np.testing.assert_array_equal(tubed.target_mask(points), bowl.signed_distance(points) > 0.0)


def test_target_mask_follows_a_subclass_distance_and_huge_coordinates():
    """A subclass with a distance of its own, and points whose distance overflows to NaN, take the distance's sign."""

    class MarginBowl(GaussianBowl):  # the bowl's distance less a 0.3 mm margin
        def signed_distance(self, points, compiled: bool = True):
            return super().signed_distance(points, compiled) - 0.3 * MM

    bowl = MarginBowl(2 * MM, 1 * MM)
    above_apex = [[0.0, 0.0, -1.8 * MM]]  # 0.2 mm above the bowl, inside the margin
    assert not bowl.target_mask(above_apex)[0] and GaussianBowl(2 * MM, 1 * MM).target_mask(above_apex)[0]
    tubed = type("Tubed", (NearCritical,), {"signed_distance": lambda self, points: -np.ones(len(points))})(
        {"kind": "gaussian_bowl", "depth": 2 * MM, "width": 1 * MM}, (0.0, -1.0, -0.01), (0.0, 1.0, -0.01), 1 * MM)
    assert not tubed.target_mask(above_apex).any()
    huge = np.array([[0.0, -1.7e308, 1.7e308], [1e308, 1e308, 1e308], [0.0, 0.0, 1e99]])
    plain = GaussianBowl(2 * MM, 1 * MM)
    with np.errstate(over="ignore", invalid="ignore"):  # the distance's arithmetic overflows there
        np.testing.assert_array_equal(plain.target_mask(huge), plain.signed_distance(huge) > 0.0)


@pytest.mark.parametrize("bowl", project_bowls() + (GaussianBowl(3 * MM, 0.2 * MM, (-0.4 * MM, 1 * MM), 0.7 * MM),))
def test_the_compiled_distance_is_the_numpy_reference_bit_for_bit(bowl):
    """Far and near, on the axis, on the surface, at the apex, and across the kernel's blocks."""
    points = _points_near(bowl, 20000, 8)
    points[-50:] = [*bowl.center_xy, bowl.surface_z - bowl.depth]  # the apex: vertical 0
    np.testing.assert_array_equal(bowl.signed_distance(points), bowl.signed_distance(points, compiled=False))
    far = np.random.default_rng(9).uniform(-1.0, 1.0, (500, 3))  # a metre away: wide brackets, no curved part
    np.testing.assert_array_equal(bowl.signed_distance(far), bowl.signed_distance(far, compiled=False))


def test_height_contains_and_field():
    bowl = GaussianBowl(2 * MM, 1 * MM, (0.5 * MM, 0.0), 0.0)
    assert bowl.height([[0.5 * MM, 0.0]])[0] == pytest.approx(-2 * MM)
    assert bowl.height([[1.5 * MM, 0.0]])[0] == pytest.approx(-2 * MM * np.exp(-0.5))
    inside = bowl.contains([[0.5 * MM, 0.0, -1.9 * MM], [0.5 * MM, 0.0, -2.1 * MM], [0.5 * MM, 0.0, 0.1 * MM]])
    assert inside.tolist() == [True, False, False]
    field = bowl.field((-1 * MM, -1.5 * MM, -3 * MM), (2 * MM, 1.5 * MM, 0.5 * MM), 0.05 * MM)
    points = np.random.default_rng(2).uniform((-1 * MM, -1.5 * MM, -3 * MM), (2 * MM, 1.5 * MM, 0.5 * MM), (300, 3))
    np.testing.assert_allclose(field.value(points), bowl.signed_distance(points), atol=0.05 * MM)


def test_project_bowls_range_from_narrower_than_the_beam_to_much_wider():
    sigma = default_beam().sigma
    widths = [bowl.width for bowl in project_bowls()]
    assert widths == sorted(widths) and widths == list(PROJECT_BOWL_WIDTHS) and len(widths) == 6
    assert widths[0] < sigma and widths[-1] > 3.5 * sigma


def test_bad_parameters_raise():
    with pytest.raises(ParameterError, match="width"):
        GaussianBowl(1 * MM, 0.0)
    with pytest.raises(NonFiniteError, match="depth"):
        GaussianBowl(np.nan, 1 * MM)
    with pytest.raises(ShapeError, match="center_xy"):
        GaussianBowl(1 * MM, 1 * MM, (0.0, 0.0, 0.0))
    with pytest.raises(NonFiniteError, match="points"):
        GaussianBowl(1 * MM, 1 * MM).signed_distance([[0.0, 0.0, np.inf]])


def _distance_to_plane(points, anchor, normal):
    """Signed distance to the plane through ``anchor`` with unit ``normal`` (second formulation)."""
    return (points - anchor) @ normal


@pytest.mark.parametrize("slope, azimuth", [(0.5236, 0.0), (1.2, 2.0), (0.1, -0.7)])
def test_sloped_margin_is_the_plane_distance_and_the_floor_a_union(slope, azimuth):
    origin, surface = np.array([0.01, -0.02]), 0.8
    margin = SlopedMargin(slope, azimuth, -0.006, 0.0, tuple(origin), surface)
    floored = SlopedMargin(slope, azimuth, -0.006, 5e-4, tuple(origin), surface)
    rng = np.random.default_rng(3)
    points = np.column_stack((origin + rng.uniform(-0.01, 0.01, (500, 2)), surface - rng.uniform(0, 0.006, 500)))
    # The plane holds the surface line o along a and the direction of descent (a cos, -sin): its normal.
    a = np.array([np.cos(azimuth), np.sin(azimuth), 0.0])
    anchor = np.array([*origin, surface]) - 0.006 * a
    normal = np.cross(np.cross(a, [0.0, 0.0, 1.0]), np.cos(slope) * a - [0.0, 0.0, np.sin(slope)])
    normal *= np.sign(normal[2]) / np.linalg.norm(normal)
    plane = _distance_to_plane(points, anchor, normal)
    np.testing.assert_allclose(margin.signed_distance(points), plane, atol=1e-15)
    layer = points[:, 2] - (surface - 5e-4)
    np.testing.assert_allclose(floored.signed_distance(points), np.maximum(plane, layer), atol=1e-15)
    assert (floored.signed_distance(points) >= margin.signed_distance(points)).all()


def test_sloped_margin_rejects_bad_parameters():
    with pytest.raises(ParameterError, match="slope"):
        SlopedMargin(0.0)
    with pytest.raises(ParameterError, match="floor"):
        SlopedMargin(0.5, floor=-1e-3)
    with pytest.raises(NonFiniteError):
        SlopedMargin(0.5, offset=float("nan"))
