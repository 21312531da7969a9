"""Tests of lasersim.raster_policy: the raster_perpendicular comparator on a view with a box-shaped target."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from lasersim.beam import GaussianBeam
from lasersim.policy_registry import make_policy
from lasersim.raster_policy import RASTER_PITCH, RasterPerpendicularPolicy

HALF, DEPTH = 2e-3, 0.5e-3


class _BoxField:
    """phi of the target |x|, |y| < HALF, 0 > z > -DEPTH (a box under a flat surface at z = 0)."""

    @staticmethod
    def value(points):
        p = np.asarray(points)
        return np.minimum.reduce([HALF - np.abs(p[:, 0]), HALF - np.abs(p[:, 1]), p[:, 2] + DEPTH])


def _view():
    axis = np.linspace(-5e-3, 5e-3, 101)
    return SimpleNamespace(grid_x=axis, grid_y=axis, heights=np.zeros((101, 101)), field=_BoxField(),
                           beam=GaussianBeam(1.4e-3, 0.65e-3), next_center=np.zeros(3))


def test_registered_and_fires_full_perpendicular_pulses_on_a_lattice_over_the_footprint():
    policy = make_policy("raster_perpendicular")
    assert isinstance(policy, RasterPerpendicularPolicy) and policy.name == "raster_perpendicular"
    view = _view()
    policy.reset(seed=0)
    first = [policy.act(view) for _ in range(4)]
    sites = policy._sites
    assert (np.abs(sites) < HALF + 1e-12).all()  # every site over the footprint
    steps = np.diff(np.unique(np.round(sites[:, 0], 9)))
    np.testing.assert_allclose(steps, RASTER_PITCH, rtol=1e-9)
    expected_count = len(np.unique(np.round(sites[:, 0], 9))) * len(np.unique(np.round(sites[:, 1], 9)))
    assert len(sites) == expected_count  # the box's footprint holds the whole lattice
    for k, command in enumerate(first):
        np.testing.assert_array_equal(command.theta, 0.0)
        assert command.amplitude == view.beam.amplitude
        np.testing.assert_array_equal(command.center, sites[k])


def test_sites_without_target_left_are_skipped_and_passes_repeat():
    policy, view = RasterPerpendicularPolicy(), _view()
    policy.act(view)
    sites = policy._sites
    heights = np.zeros((101, 101))
    cols = np.rint((sites[:, 0] + 5e-3) / 1e-4).astype(int)
    rows = np.rint((sites[:, 1] + 5e-3) / 1e-4).astype(int)
    heights[rows[1:3], cols[1:3]] = -DEPTH - 1e-4  # sites 1 and 2 cut below the boundary
    view.heights = heights
    fired = [policy.act(view).center for _ in range(len(sites) - 1)]
    # after site 0: sites 3 .. end, then the second pass: 0, then 3 again (1 and 2 have no target left)
    expected = [*range(3, len(sites)), 0, 3]
    np.testing.assert_array_equal(np.array(fired), sites[expected])


def test_no_site_with_target_left_fires_the_one_with_most():
    policy, view = RasterPerpendicularPolicy(), _view()
    policy.act(view)
    site = policy._sites[5]
    view.heights = np.full((101, 101), -DEPTH - 1e-4)
    view.heights[int(round((site[1] + 5e-3) / 1e-4)), int(round((site[0] + 5e-3) / 1e-4))] = -DEPTH - 0.5e-4
    np.testing.assert_array_equal(policy.act(view).center, site)  # site 5 is cut least deep
