"""The compiled field along columns: SignedDistanceField.value at the same points, bit for bit."""

import numpy as np

from lasersim import GaussianBowl
from lasersim.column_kernel import field_columns
from lasersim.field_kernel import field_arrays

MM = 1e-3


def test_field_columns_are_the_fields_values_at_the_column_points_inside_and_outside_the_box():
    bowl = GaussianBowl(1.5 * MM, 0.8 * MM, (0.1 * MM, 0.0))
    field = bowl.field((-2 * MM, -2 * MM, -3 * MM), (2 * MM, 2 * MM, 0.2 * MM), 0.2 * MM)
    rng = np.random.default_rng(12)
    xy = rng.uniform(-3 * MM, 3 * MM, (300, 2))  # some columns beside the box
    top = rng.uniform(-0.5 * MM, 1 * MM, 300)  # some tops above it
    length = rng.uniform(0.5 * MM, 5 * MM, 300)  # some bottoms below it
    fractions = np.linspace(0.0, 1.0, 17)
    offset = np.array([0.3 * MM, -0.2 * MM, 0.1 * MM])
    columns = field_columns(xy, top, length, fractions, offset, *field_arrays(field))
    z = top[:, None] - length[:, None] * fractions
    points = np.column_stack((np.repeat(xy, len(fractions), axis=0), z.ravel())) - offset
    np.testing.assert_array_equal(columns, field.value(points).reshape(z.shape))
    inside = (np.abs(points[:, :2]) < 2 * MM).all(axis=1) & (points[:, 2] > -3 * MM) & (points[:, 2] < 0.2 * MM)
    assert 0 < inside.sum() < len(points)  # both the interpolant and the outside distance met
