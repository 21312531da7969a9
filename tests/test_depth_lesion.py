"""DepthLesion: phi = (z + d) / sqrt(1 + |grad d|^2): exact on planes, exact sign and zero set, a distance near them."""

from dataclasses import dataclass

import numpy as np

from lasersim.depth_lesion import DepthLesion, rim_window, smooth_step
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
