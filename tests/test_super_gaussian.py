"""SuperGaussianBeam: p = 1 is the Gaussian, its slope against finite differences, closed forms, bad p."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lasersim import GaussianBeam, NonFiniteError, ParameterError, SuperGaussianBeam, incident_vector
from lasersim.super_gaussian import SHAPE_EXPONENT_RANGE


def test_p_one_reproduces_the_gaussian():
    gaussian, super_gaussian = GaussianBeam(1.4376e-3, 0.6486e-3), SuperGaussianBeam(1.4376e-3, 0.6486e-3, 1.0)
    rng = np.random.default_rng(0)
    points = rng.normal(size=(400, 3)) * 1e-3
    theta = np.array([0.2, -0.3, 0.1])
    np.testing.assert_allclose(super_gaussian.ablate(points, np.zeros(3), incident_vector(theta)),
                               gaussian.ablate(points, np.zeros(3), incident_vector(theta)), rtol=1e-15, atol=1e-19)
    np.testing.assert_allclose(super_gaussian.jacobian(points, np.zeros(3), theta),
                               gaussian.jacobian(points, np.zeros(3), theta), rtol=1e-14, atol=1e-19)
    assert super_gaussian.plane_integral() == pytest.approx(gaussian.plane_integral(), rel=1e-15)
    assert super_gaussian.support_radius(1e-7) == pytest.approx(gaussian.support_radius(1e-7), rel=1e-15)


@settings(max_examples=80, deadline=None)
@given(p=st.floats(0.5, 8.0), s=st.floats(1e-5, 3e-3))
def test_slope_equals_central_differences(p, s):
    beam = SuperGaussianBeam(1.2e-3, 0.6e-3, p)
    s_sq = np.array([s * s])
    step = 1e-5 * s * s
    numeric = (beam.radial_depth(s_sq + step) - beam.radial_depth(s_sq - step)) / (2 * step)
    scale = beam.amplitude / beam.sigma**2  # the slope's own scale, 1/m
    np.testing.assert_allclose(beam.radial_slope(s_sq), numeric, rtol=1e-5, atol=1e-6 * scale)


@settings(max_examples=40, deadline=None)
@given(p=st.floats(0.3, 10.0), level=st.floats(1e-6, 0.99))
def test_support_radius_is_where_the_depth_falls_to_the_level(p, level):
    beam = SuperGaussianBeam(1.0e-3, 0.5e-3, p)
    radius = beam.support_radius(level * beam.amplitude)
    assert beam.radial_depth(np.array([radius**2]))[0] == pytest.approx(level * beam.amplitude, rel=1e-9)


def test_axis_slope_for_sharp_tips_is_zero_and_finite():
    beam = SuperGaussianBeam(1e-3, 0.5e-3, 0.6)
    assert beam.radial_slope(np.array([0.0]))[0] == 0.0
    assert np.isfinite(beam.jacobian([[0.0, 0.0, -1e-4]], np.zeros(3), np.zeros(3))).all()


def test_plane_integral_is_the_gamma_closed_form():
    beam = SuperGaussianBeam(1.1e-3, 0.7e-3, 2.0)
    assert beam.plane_integral() == pytest.approx(2 * math.pi * 0.7e-3**2 * 1.1e-3 * math.gamma(1.5), rel=1e-15)


@pytest.mark.parametrize(
    ("p", "error", "message"),
    [(0.0, ParameterError, "shape_exponent must be > 0"), (-1.0, ParameterError, "shape_exponent must be > 0"),
     (math.nan, NonFiniteError, "shape_exponent"), (SHAPE_EXPONENT_RANGE[1] * 2, ParameterError, "must lie in")],
)
def test_bad_shape_exponents_are_named_errors(p, error, message):
    with pytest.raises(error, match=message):
        SuperGaussianBeam(1e-3, 1e-3, p)
    with pytest.raises(ParameterError if error is ParameterError else error, match=message):
        SuperGaussianBeam.from_parameters_mm({"amplitude_mm": 1.0, "sigma_mm": 1.0, "shape_exponent": p})
