"""Tests of the clean-up pass (lasersim.planners.tilt_pass)."""

import numpy as np
import pytest

from lasersim.beam_profile import BeamProfile
from lasersim.planners.tilt_pass import TiltPass, carve_window, tilted_direction
from lasersim.rotation import angles_from_direction, incident_vector

DX = 1e-4
X = np.arange(81) * DX
Y = np.arange(71) * DX


def _beam():
    from lasersim.envs.surgery import LaserSurgery

    surgery = LaserSurgery(arm="none")
    beam = surgery.tissue_beam
    surgery.close()
    return beam


@pytest.fixture(scope="module")
def beam() -> BeamProfile:
    return _beam()


@pytest.mark.parametrize("tilt", [0.2, 0.6, -0.4])
def test_tilted_direction_is_unit_at_the_tilt_towards_uphill(tilt):
    uphill = np.array([0.6, -0.8])
    v = tilted_direction(uphill, tilt)
    assert np.linalg.norm(v) == pytest.approx(1.0)
    assert np.arccos(-v[2]) == pytest.approx(abs(tilt))
    assert np.sign(v[:2] @ uphill) == np.sign(tilt)
    np.testing.assert_allclose(incident_vector(angles_from_direction(v)), v, atol=1e-12)


def test_a_perpendicular_carve_is_the_gaussian_closed_form(beam):
    heights = np.zeros((Y.size, X.size))
    center, amplitude = np.array([X[40], Y[35]]), 2e-4
    new = carve_window(heights, X, Y, beam, center, amplitude, np.array([0.0, 0.0, -1.0]))
    s_sq = (X[None, :] - center[0]) ** 2 + (Y[:, None] - center[1]) ** 2
    closed = -amplitude * np.exp(-s_sq / (2.0 * beam.sigma**2))
    np.testing.assert_allclose(new, closed, atol=1e-7)  # the carving's cutoff: 1e-7 m
    assert not heights.any()  # the input is not changed


def test_a_tilted_crater_on_a_flat_surface_keeps_the_volume_and_leans(beam):
    """Depth d cos(theta) over an area stretched by 1/cos(theta): the volume of the perpendicular crater."""
    heights = np.zeros((Y.size, X.size))
    center, amplitude = np.array([X[30], Y[35]]), 2e-4
    v = tilted_direction(np.array([1.0, 0.0]), 0.5)
    cut = heights - carve_window(heights, X, Y, beam, center, amplitude, v)
    volume = cut.sum() * DX * DX
    assert volume == pytest.approx(beam.with_amplitude(amplitude).plane_integral(), rel=0.03)
    centroid = (cut.sum(axis=0) @ X) / cut.sum()
    shift = centroid - center[0]  # the crater moved along +x with the beam, by a fraction of d sin(theta)
    assert 0.1 * amplitude * np.sin(0.5) < shift < amplitude * np.sin(0.5)


def _step_pass(tilt=0.6, tolerance=5e-6):
    """A pit 0.6 mm deep for x < 4 mm (the floor), healthy beyond; the surface 0.2 mm above the floor in the pit."""
    mx = np.meshgrid(X, Y)[0]
    inside = mx < 4e-3
    floor = np.where(inside, -6e-4, 0.0)
    heights = np.where(inside, -4e-4, 0.0)
    tilt_pass = TiltPass(X, Y, floor, inside, _beam(), stride=2, tilt=tilt, candidates=4, min_residual=3e-6,
                         min_removed=1e-12, tolerance=tolerance, core=0.2)
    return tilt_pass, heights, floor


def test_the_uphill_direction_points_at_the_wall():
    tilt_pass, _, _ = _step_pass()
    row, col = 35, int(np.searchsorted(X, 4e-3)) - 1
    np.testing.assert_allclose(tilt_pass.uphill[:, row, col], [1.0, 0.0], atol=1e-12)
    assert tilt_pass.steep[row, col] and not tilt_pass.steep[row, 5]


@pytest.mark.parametrize("tilt", [0.0, 0.6])
def test_a_clean_up_pulse_keeps_its_core_within_the_tolerance(tilt, beam):
    tilt_pass, heights, floor = _step_pass(tilt)
    pulse = tilt_pass.next_pulse(heights, 1.0, beam.amplitude)
    assert pulse is not None and 0.0 < pulse.amplitude <= beam.amplitude
    new = carve_window(heights, X, Y, beam, pulse.center, pulse.amplitude, pulse.direction)
    cut = heights - new
    full = heights - carve_window(heights, X, Y, beam, pulse.center, beam.amplitude, pulse.direction)
    core = full >= 0.2 * full.max()
    allowed = np.maximum(heights - floor + 5e-6, 0.0) + 1e-9
    assert np.all(cut[core] <= allowed[core])
    assert np.sum(np.minimum(cut, np.maximum(heights - floor, 0.0))) > 0.0  # it removes residual


def test_no_residual_finishes_the_pass(beam):
    tilt_pass, _, floor = _step_pass()
    assert tilt_pass.next_pulse(floor, 1.0, beam.amplitude) is None
    assert tilt_pass.next_pulse(floor - 1e-5, 1.0, beam.amplitude) is None
