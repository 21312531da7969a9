"""Tests of lasersim.envs.firing: the delivered beam is a ray from the laser site."""

import numpy as np
import pytest

from lasersim.envs.arm import set_kinematic
from lasersim.envs.firing import BeamMissError, delivered_beam, planned_beam
from lasersim.envs.heightfield import write_heights
from lasersim.errors import LasersimError, ParameterError


def _fire(scene):
    return delivered_beam(scene.model, scene.data, scene.laser_site_id, scene.tissue_geom_id)


def test_home_beam_hits_the_tissue_centre_straight_down(fresh):
    center, direction = _fire(fresh)
    np.testing.assert_allclose(center, fresh.config.tissue_center, atol=1e-6)
    np.testing.assert_allclose(direction, [0.0, 0.0, -1.0], atol=1e-5)
    assert np.linalg.norm(direction) == pytest.approx(1.0)


def test_tilted_beam_hits_the_flat_surface_where_the_line_meets_the_plane(fresh):
    ik = fresh.beam_ik()
    target = np.asarray(fresh.config.tissue_center) + [0.004, -0.003, 0.0]
    direction = np.array([0.25, -0.15, -1.0]) / np.linalg.norm([0.25, -0.15, -1.0])
    result = ik.solve_or_raise(target, direction, fresh.home_qpos)
    set_kinematic(fresh.model, fresh.data, result.q)
    center, delivered = _fire(fresh)
    # independent: intersect the site's +z line with the plane z = top
    site = fresh.data.site_xpos[fresh.laser_site_id]
    axis = fresh.data.site_xmat[fresh.laser_site_id].reshape(3, 3)[:, 2]
    t = (fresh.config.tissue_center[2] - site[2]) / axis[2]
    np.testing.assert_allclose(center, site + t * axis, atol=1e-9)
    np.testing.assert_allclose(delivered, axis, atol=1e-12)
    np.testing.assert_allclose(center, target, atol=1e-5)


def test_a_crater_is_seen_by_the_ray_at_once_and_reset_restores_it(fresh):
    pristine_center, _ = _fire(fresh)
    x, y = np.meshgrid(fresh.grid_x, fresh.grid_y)
    c = fresh.config.tissue_center
    crater = fresh.pristine_heights - 0.0014 * np.exp(-((x - c[0]) ** 2 + (y - c[1]) ** 2) / (2 * 0.00065**2))
    write_heights(fresh.model, fresh.hfield_id, crater)
    cut_center, _ = _fire(fresh)
    # the site is within ~0.1 um of the central node; the triangulated surface there is within 0.2 um
    assert cut_center[2] == pytest.approx(c[2] - 0.0014, abs=2e-7)
    np.testing.assert_allclose(cut_center[:2], c[:2], atol=1e-6)
    write_heights(fresh.model, fresh.hfield_id, fresh.pristine_heights)
    restored, _ = _fire(fresh)
    np.testing.assert_array_equal(restored, pristine_center)


def test_a_beam_that_misses_raises(fresh):
    q = fresh.home_qpos.copy()
    q[0] += 1.0  # swing the arm away from the block
    set_kinematic(fresh.model, fresh.data, q)
    with pytest.raises(BeamMissError, match="misses the tissue") as info:
        _fire(fresh)
    assert isinstance(info.value, LasersimError)


def test_bad_ids(fresh):
    with pytest.raises(ParameterError):
        delivered_beam(fresh.model, fresh.data, fresh.model.nsite, fresh.tissue_geom_id)
    with pytest.raises(ParameterError):
        delivered_beam(fresh.model, fresh.data, fresh.laser_site_id, -1)


def test_ray_ignores_everything_but_the_tissue_group(fresh):
    """The proxy box's top is the pristine surface: a carved surface below it is still what is hit."""
    center, _ = _fire(fresh)
    write_heights(fresh.model, fresh.hfield_id, fresh.pristine_heights - 0.001)
    lower, _ = _fire(fresh)
    assert lower[2] == pytest.approx(center[2] - 0.001, abs=1e-8)


def test_the_planned_beam_meets_the_flat_surface_where_its_line_meets_the_plane(fresh):
    top = np.asarray(fresh.config.tissue_center)
    planned = top + [0.004, -0.003, 0.0]
    direction = np.array([0.25, -0.15, -1.0]) / np.linalg.norm([0.25, -0.15, -1.0])
    center, delivered = planned_beam(fresh.model, fresh.data, fresh.tissue_geom_id, planned, direction, 0.05)
    np.testing.assert_allclose(center, planned, atol=1e-9)  # the pristine surface is the plane z = top
    np.testing.assert_array_equal(delivered, direction)
    # a point above the surface: the ray goes on along the same line down to the plane
    above = planned + 1e-3 * np.array([0.0, 0.0, 1.0])
    center, _ = planned_beam(fresh.model, fresh.data, fresh.tissue_geom_id, above, direction, 0.05)
    np.testing.assert_allclose(center, above + (1e-3 / -direction[2]) * direction, atol=1e-9)


def test_the_planned_beam_sees_a_crater_as_the_arm_ray_does_and_a_miss_raises(fresh):
    x, y = np.meshgrid(fresh.grid_x, fresh.grid_y)
    c = np.asarray(fresh.config.tissue_center)
    crater = fresh.pristine_heights - 0.0014 * np.exp(-((x - c[0]) ** 2 + (y - c[1]) ** 2) / (2 * 0.00065**2))
    write_heights(fresh.model, fresh.hfield_id, crater)
    arm_center, arm_direction = _fire(fresh)  # the home site's ray, straight down onto the crater
    site = fresh.data.site_xpos[fresh.laser_site_id]
    standoff = float(np.linalg.norm(arm_center - site))
    center, _ = planned_beam(fresh.model, fresh.data, fresh.tissue_geom_id, arm_center, arm_direction, standoff)
    np.testing.assert_allclose(center, arm_center, atol=1e-9)
    write_heights(fresh.model, fresh.hfield_id, fresh.pristine_heights)
    off = c + [1.0, 0.0, 0.0]  # a metre beside the block
    with pytest.raises(BeamMissError, match="misses the tissue"):
        planned_beam(fresh.model, fresh.data, fresh.tissue_geom_id, off, np.array([0.0, 0.0, -1.0]), 0.05)
