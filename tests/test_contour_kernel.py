"""The compiled field lookup of the contour cost (lasersim.contour_kernel) gives SignedDistanceField.value, bit for bit."""

from __future__ import annotations

import numpy as np

from lasersim.contour_kernel import field_values
from lasersim.field_kernel import field_arrays
from lasersim.sdf import SignedDistanceField

RNG = np.random.default_rng(3)
FIELD = SignedDistanceField(RNG.normal(0.0, 1e-3, (12, 9, 7)), [-2e-3, -1.5e-3, -1e-3], [3e-4, 4e-4, 2e-4])


def test_field_values_are_the_fields_own_inside_and_outside_its_box():
    points = RNG.uniform(-4e-3, 4e-3, (3000, 3))  # more than one of the reference's blocks, some beyond the box
    outside = ((points < FIELD.origin) | (points > FIELD.upper)).any(axis=1)
    assert outside.any() and not outside.all()
    np.testing.assert_array_equal(field_values(points, *field_arrays(FIELD)), FIELD.value(points))
    nodes = FIELD.origin + FIELD.spacing * np.array([[0, 0, 0], [11, 8, 6], [5, 4, 3]])  # corners and a node
    at_nodes = field_values(nodes, *field_arrays(FIELD))
    np.testing.assert_array_equal(at_nodes, FIELD.value(nodes))
    np.testing.assert_allclose(at_nodes, FIELD.values[[0, 11, 5], [0, 8, 4], [0, 6, 3]], rtol=0, atol=1e-17)
    assert field_values(np.zeros((0, 3)), *field_arrays(FIELD)).shape == (0,)
