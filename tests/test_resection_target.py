"""A lesion placed on the tissue: its sampled fields read through the compiled kernel, the footprint's mask."""

import numpy as np
import pytest

from lasersim import GaussianBowl, ShapeError
from lasersim.critical_lesion import NearCritical
from lasersim.envs.resection_target import sample_lesion

MM = 1e-3


@pytest.fixture(scope="module")
def sampled():
    bowl = {"kind": "gaussian_bowl", "depth": 1.5 * MM, "width": 0.9 * MM, "center_xy": [0.2 * MM, -0.1 * MM]}
    lesion = NearCritical(bowl, (-3 * MM, 0.0, -2.2 * MM), (3 * MM, 0.4 * MM, -2.0 * MM), 0.5 * MM)
    return sample_lesion(lesion, [-3 * MM, -3 * MM, -4 * MM], [3 * MM, 3 * MM, 0.2 * MM], np.array([1e-3, 0.0, 0.0]))


def test_sampled_fields_are_the_fields_values_bit_for_bit_inside_and_outside_their_box(sampled):
    points = np.random.default_rng(3).uniform([-5 * MM, -5 * MM, -6 * MM], [5 * MM, 5 * MM, 2 * MM], (5000, 3))
    points[:100] = sampled.target.origin  # a corner node
    np.testing.assert_array_equal(sampled.signed_distance(points), sampled.target.value(points))
    np.testing.assert_array_equal(sampled.critical_distance(points), sampled.critical.value(points))
    strided = np.asfortranarray(points)  # any layout the caller passes
    np.testing.assert_array_equal(sampled.signed_distance(strided), sampled.target.value(points))
    assert (sampled.critical_distance(points) > 0.0).any() and (sampled.signed_distance(points) > 0.0).any()


def test_sampled_fields_reject_points_that_are_not_n_by_3(sampled):
    with pytest.raises(ShapeError, match="points"):
        sampled.signed_distance(np.zeros((4, 2)))
    with pytest.raises(ShapeError, match="points"):
        sampled.critical_distance(np.zeros(3))


def test_a_lesion_without_critical_region_has_no_critical_field():
    sampled = sample_lesion(GaussianBowl(1 * MM, 1 * MM), [-2 * MM, -2 * MM, -2 * MM], [2 * MM, 2 * MM, 0.2 * MM],
                            np.zeros(3))
    assert sampled.critical is None and sampled.critical_distance(np.zeros((2, 3))) is None


def test_the_column_table_of_sampled_fields_is_the_generic_points_table(sampled):
    """The metrics' column table read through the compiled columns (``sampled_fields``) equals the one built from
    ``signed_distance`` and ``critical_distance`` at points, bit for bit."""
    from lasersim.lesion import Lesion
    from lasersim.resection_metrics import ResectionGrid

    class Points(Lesion):  # the same lesion seen only through its distances
        def signed_distance(self, points):
            return sampled.signed_distance(points)

        def critical_distance(self, points):
            return sampled.critical_distance(points)

    axis = np.arange(-2.5 * MM, 2.5 * MM, 0.1 * MM) + 1e-3
    pristine = np.full((len(axis), len(axis)), 0.0)
    grids = [ResectionGrid(axis, axis, pristine, lesion, depth=4 * MM) for lesion in (sampled, Points())]
    assert sampled.sampled_fields() is not None and Points().sampled_fields() is None
    np.testing.assert_array_equal(grids[0]._starts, grids[1]._starts)
    np.testing.assert_array_equal(grids[0]._classes, grids[1]._classes)
    assert (grids[0]._classes == 2).any() and grids[0].target_mm3 == grids[1].target_mm3 > 0.0  # critical and target


def test_a_subclass_with_its_own_critical_distance_is_read_through_its_distances(sampled):
    """Its grids need not be its values: ``sampled_fields`` is None and the column table samples the distances."""
    from lasersim.envs.resection_target import SampledLesion
    from lasersim.resection_metrics import ResectionGrid

    class Tubed(SampledLesion):  # an analytic critical region beside the sampled target
        def critical_distance(self, points):
            return 0.4 * MM - np.linalg.norm(np.asarray(points)[:, [0, 2]] - [0.0, -1.0 * MM], axis=1)

    lesion = Tubed(sampled.target)
    assert lesion.sampled_fields() is None
    axis = np.arange(-1 * MM, 1 * MM, 0.1 * MM) + 1e-3
    grid = ResectionGrid(axis, axis, np.zeros((len(axis), len(axis))), lesion, depth=3 * MM)
    assert (grid._classes == 2).any()  # the tube is in the table
