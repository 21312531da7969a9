"""RadialBeam: monotone, smooth across the axis, slope against finite differences, bad knots."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lasersim import ParameterError, RadialBeam, ShapeError
from lasersim.radial_beam import pchip_slopes

PROFILES = st.lists(st.floats(0.0, 1.0), min_size=2, max_size=9).map(
    lambda drops: np.append(np.cumsum(np.array(drops[::-1]) + 0.01)[::-1], 0.0) * 1e-3)


def _beam(depths):
    return RadialBeam(np.linspace(0.0, 2e-3, len(depths)) ** 1.2 / (2e-3) ** 0.2, depths)


@settings(max_examples=60, deadline=None)
@given(depths=PROFILES)
def test_interpolant_is_monotone_and_passes_the_knots(depths):
    beam = _beam(depths)
    s = np.linspace(0.0, 3e-3, 4001)
    values = beam.radial_depth(s**2)
    assert (np.diff(values) <= 1e-18).all()
    assert values.min() >= 0.0 and values[s >= beam.knots[-1]].max() == 0.0
    np.testing.assert_allclose(beam.radial_depth(beam.knots**2), depths, rtol=1e-13, atol=1e-19)


@settings(max_examples=60, deadline=None)
@given(depths=PROFILES, fraction=st.floats(0.0, 1.2))
def test_slope_equals_central_differences(depths, fraction):
    beam = _beam(depths)
    s = max(fraction * beam.knots[-1], 2e-5)
    s_sq, step = np.array([s * s]), 1e-3 * s * s
    numeric = (beam.radial_depth(s_sq + step) - beam.radial_depth(s_sq - step)) / (2 * step)
    scale = beam.amplitude / beam.knots[1] ** 2
    np.testing.assert_allclose(beam.radial_slope(s_sq), numeric, rtol=1e-3, atol=1e-3 * scale)


def test_axis_slope_is_the_limit_of_the_slope():
    beam = RadialBeam([0.0, 0.5e-3, 1e-3, 2e-3], [1e-3, 0.8e-3, 0.3e-3, 0.0])
    near = beam.radial_slope(np.array([0.0, 1e-18, 1e-16]))
    np.testing.assert_allclose(near[0], near[1:], rtol=1e-4)
    assert pchip_slopes(beam.knots, beam.depths)[0] == 0.0  # d'(0) = 0: smooth across the axis


def test_with_amplitude_and_plane_integral_of_a_cone_like_profile():
    beam = RadialBeam([0.0, 1e-3], [2e-3, 0.0])  # one smoothstep: d = 2 mm (1 - 3t^2 + 2t^3)
    # 2 pi int_0^R L (1 - 3 t^2 + 2 t^3) s ds = 2 pi L R^2 (1/2 - 3/4 + 2/5)
    assert beam.plane_integral() == pytest.approx(2 * np.pi * 2e-3 * 1e-6 * 0.15, rel=1e-14)
    assert beam.with_amplitude(1e-3).depths.tolist() == [1e-3, 0.0]


@pytest.mark.parametrize(
    ("knots", "depths", "error", "message"),
    [
        ([0.0, 1e-3, 0.5e-3], [1e-3, 0.5e-3, 0.0], ParameterError, "increase strictly"),
        ([1e-4, 1e-3], [1e-3, 0.0], ParameterError, "start at 0"),
        ([0.0, 1e-3, 2e-3], [1e-3, 1.2e-3, 0.0], ParameterError, "non-increasing"),
        ([0.0, 1e-3], [1e-3, 1e-4], ParameterError, "end at 0"),
        ([0.0, 1e-3], [0.0, 0.0], ParameterError, "start > 0"),
        ([0.0], [1e-3], ParameterError, "at least 2 knots"),
        ([0.0, 1e-3], [1e-3, 0.5e-3, 0.0], ParameterError, "one depth per knot"),
        ([[0.0, 1e-3]], [1e-3, 0.0], ShapeError, "knots"),
    ],
)
def test_bad_knots_are_named_errors(knots, depths, error, message):
    with pytest.raises(error, match=message):
        RadialBeam(knots, depths)


def test_arrays_are_read_only_copies():
    knots = np.array([0.0, 1e-3])
    beam = RadialBeam(knots, [1e-3, 0.0])
    knots[1] = 5.0
    assert beam.knots[1] == 1e-3
    with pytest.raises(ValueError):
        beam.depths[0] = 1.0
