"""The compiled point queries (lasersim.field_kernel) give the numpy references' values, bit for bit.

Bilinear heights against ``TissueState._interpolate`` (inside the grid and clamped at its edge), the
trilinear signed distance against ``SignedDistanceField.value`` (inside, and outside the box where the
distance to it is subtracted), the contour lattice against ``surface_points``' numpy path, and the
observation patch against ``surface_patch``'s reference path (another field type).
"""

from __future__ import annotations

import numpy as np

from lasersim import field_kernel
from lasersim.sdf import SignedDistanceField
from lasersim.tissue import TissueState

AXIS = np.linspace(-3e-3, 3e-3, 61)
RNG = np.random.default_rng(0)
FIELD = SignedDistanceField(RNG.normal(0.0, 1e-3, (12, 9, 7)), [-2e-3, -1.5e-3, -1e-3], [3e-4, 4e-4, 2e-4])


class Wrapped:
    """The same field behind another type: TissueState takes the numpy reference for it."""

    def value(self, points):
        return FIELD.value(points)


def state(field, kernel: str) -> TissueState:
    return TissueState(AXIS, AXIS, RNG.normal(0.0, 2e-4, (61, 61)), field, kernel=kernel)


def test_bilinear_and_sdf_values_are_the_references():
    tissue = state(FIELD, "numba")
    points = RNG.uniform(-4e-3, 4e-3, (500, 3))  # some beyond the grid and the field's box
    heights = np.array([field_kernel.bilinear(tissue._heights, AXIS[0], AXIS[0], tissue._dx, tissue._dy, *p[:2])
                        for p in points])
    np.testing.assert_array_equal(heights, tissue._interpolate(tissue._heights, points[:, 0], points[:, 1]))
    phi = np.array([field_kernel.sdf_value(*field_kernel.field_arrays(FIELD), *p) for p in points])
    outside = ((points < FIELD.origin) | (points > FIELD.upper)).any(axis=1)
    assert outside.any() and not outside.all()
    np.testing.assert_array_equal(phi, FIELD.value(points))


def test_the_contour_lattice_and_the_patch_are_the_references():
    compiled, reference = state(FIELD, "numba"), state(FIELD, "numpy")
    reference._heights[...] = compiled.heights
    wrapped = TissueState(AXIS, AXIS, compiled.heights, Wrapped(), kernel="numba")
    offsets = np.column_stack([g.ravel() for g in np.meshgrid(*2 * [np.linspace(-1e-3, 1e-3, 7)])])
    for center in ([0.0, 0.0], [2.7e-3, -2.9e-3], RNG.uniform(-2e-3, 2e-3, 2)):  # one at the grid's corner
        center = np.asarray(center)
        np.testing.assert_array_equal(compiled.surface_points(center, 1.3e-3, spacing=2.5e-4),
                                      reference.surface_points(center, 1.3e-3, spacing=2.5e-4))
        patches = (tissue.surface_patch(center, offsets, 2e-4) for tissue in (compiled, wrapped))
        for got, want in zip(*patches):
            np.testing.assert_array_equal(got, want)
    assert len(compiled.surface_points(np.array([2.7e-3, -2.9e-3]), 1.3e-3, spacing=2.5e-4)) < 81
