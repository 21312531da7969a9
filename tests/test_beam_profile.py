"""BeamProfile's shared kinematic model: every profile against finite differences; the Gaussian bit for bit.

The Gaussian's numbers are compared with the formulas as they stood before the seam
(``GaussianBeam`` with its own ``_depth``: s^2 scaled in place by -1/(2 sigma^2), exp,
times L; the gradient factor d (r.v) / sigma^2), written out here independently.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lasersim import (
    PERPENDICULAR,
    GaussianBeam,
    RadialBeam,
    SuperGaussianBeam,
    incident_vector,
    incident_vector_and_jacobian,
)
from lasersim.beam_profile import FOOTPRINT_DEPTH_FRACTION, BeamProfile

PROFILES = {
    "gaussian": GaussianBeam(1.4376e-3, 0.6486e-3),
    "super_gaussian_flat": SuperGaussianBeam(1.3e-3, 0.7e-3, 2.2),
    "super_gaussian_sharp": SuperGaussianBeam(1.3e-3, 0.7e-3, 0.7),
    "radial": RadialBeam([0.0, 0.3e-3, 0.8e-3, 1.4e-3, 2.2e-3], [1.2e-3, 1.1e-3, 0.6e-3, 0.1e-3, 0.0]),
}
SEEDS = st.integers(0, 2**32 - 1)
ANGLES = st.lists(st.floats(np.radians(-60.0), np.radians(60.0)), min_size=3, max_size=3)


def _points(rng, n=32):
    return np.column_stack((rng.uniform(-2.5e-3, 2.5e-3, (n, 2)), rng.uniform(-1e-3, 0.3e-3, n)))


def _case(name, seed):
    """Return the profile ``name``, seeded points and centre, and the generator."""
    rng = np.random.default_rng(seed)
    return PROFILES[name], _points(rng), rng.normal(size=3) * 2e-4, rng


def _old_depth(beam, projections):
    s_sq = projections[0] * projections[0]
    s_sq += projections[1] * projections[1]
    s_sq *= -0.5 / beam.sigma**2
    np.exp(s_sq, out=s_sq)
    s_sq *= beam.amplitude
    return s_sq


def _old_project(points, center, columns):
    """The projections (q_i - q_c) . c_k as three-term sums, x first (the BLAS product before issue 13's batched env)."""
    offsets = (center[0] * columns[0] + center[1] * columns[1]) + center[2] * columns[2]
    terms = [np.outer(columns[axis], points[:, axis]) for axis in range(3)]
    return ((terms[0] + terms[1]) + terms[2]) - offsets[:, None]


@pytest.mark.parametrize("name", sorted(PROFILES))
def test_the_numpy_projections_are_the_compiled_ones_bit_for_bit(name, monkeypatch):
    """Without numba the model runs the same sums in numpy: depth, ablate, Jacobian and pull-back, the same floats."""
    import lasersim.beam_profile as beam_profile

    beam, points, center, rng = _case(name, 4)
    theta, w = np.array([0.3, -0.4, 0.1]), rng.normal(size=(len(points), 3))
    v = incident_vector(theta)

    def run():
        ablated, pullback = beam.ablate_vjp(points, center, theta)
        return beam.depth(points, center, v), beam.ablate(points, center, v), beam.jacobian(points, center, theta), \
            ablated, pullback(w)

    compiled = run()
    monkeypatch.setattr(beam_profile, "_COMPILED", False)
    for a, b in zip(compiled, run()):
        assert np.array_equal(a, b)


def test_projections_agree_with_the_blas_product_to_rounding():
    """The three-term sums differ from the matrix product (its rounding) by a few ulps of the terms at most."""
    from lasersim.beam_profile import _plane_basis, _project

    rng = np.random.default_rng(3)
    points, center = _points(rng, 2000), rng.normal(size=3) * 1e-4
    columns = np.column_stack((_plane_basis(incident_vector(np.array([0.3, -0.2, 0.0]))), [0.1, 0.2, -0.9]))
    _, projections = _project(points, center, columns)
    blas = columns.T @ points.T - (center @ columns)[:, None]
    scale = np.abs(columns).T @ np.abs(points).T + (np.abs(center) @ np.abs(columns))[:, None]
    assert np.abs(projections - blas).max() <= 8 * np.finfo(float).eps * scale.max()
    assert np.array_equal(projections, _old_project(points, center, columns))


def _old_move(points, depth, unit):
    moved = np.multiply.outer(depth, unit)
    moved += points
    return moved


def _old_ablate(beam, points, center, v):
    """The pre-seam GaussianBeam.ablate and depth, op for op."""
    from lasersim.beam_profile import _plane_basis

    unit = v / np.linalg.norm(v)
    depth = _old_depth(beam, _old_project(points, center, _plane_basis(unit)))
    return _old_move(points, depth, unit), depth


def _old_jacobian_and_vjp(beam, points, center, theta, w):
    """The pre-seam GaussianBeam.jacobian and ablate_vjp (pull-back of ``w``), op for op."""
    from lasersim.beam_profile import _plane_basis

    unit, dv = incident_vector_and_jacobian(theta, PERPENDICULAR)
    projections = _old_project(points, center, np.column_stack((_plane_basis(unit), unit, dv)))
    depth = _old_depth(beam, projections)
    factors = projections[2:]
    factors[1:] *= depth * factors[0] / beam.sigma**2
    factors[0] = depth
    basis = np.zeros((4, 3, 3))
    basis[0] = dv
    for column in range(3):
        basis[1 + column, :, column] = unit
    jacobian = (factors.T @ basis.reshape(4, 9)).reshape(-1, 3, 3)
    projections = _old_project(points, center, np.column_stack((_plane_basis(unit), unit)))
    depth = _old_depth(beam, projections)
    scale = depth * projections[2] / beam.sigma**2
    weight = (w @ unit) * scale
    return jacobian, _old_move(points, depth, unit), (depth @ w + weight @ points - weight.sum() * center) @ dv


def test_gaussian_ablate_jacobian_and_vjp_are_bit_identical_to_the_old_formulas():
    rng = np.random.default_rng(5)
    beam = PROFILES["gaussian"]
    points, center, theta = _points(rng, 500), rng.normal(size=3) * 1e-4, np.array([0.31, -0.22, 0.05])
    v = incident_vector(theta)
    ablated, depth = _old_ablate(beam, points, center, v)
    assert np.array_equal(beam.ablate(points, center, v), ablated)
    assert np.array_equal(beam.depth(points, center, v), depth)
    w = rng.normal(size=(500, 3))
    jacobian, vjp_ablated, vjp = _old_jacobian_and_vjp(beam, points, center, theta, w)
    assert np.array_equal(beam.jacobian(points, center, theta), jacobian)
    q, pullback = beam.ablate_vjp(points, center, theta)
    assert np.array_equal(q, vjp_ablated)
    assert np.array_equal(pullback(w), vjp)


@pytest.mark.parametrize("name", sorted(PROFILES))
@settings(max_examples=25, deadline=None)
@given(theta=ANGLES, seed=SEEDS)
def test_jacobian_equals_central_differences_of_ablate(name, theta, seed):
    beam, points, center, _ = _case(name, seed)
    theta = np.array(theta)
    step = 1e-7
    numeric = np.stack([
        (beam.ablate(points, center, incident_vector(theta + step * e))
         - beam.ablate(points, center, incident_vector(theta - step * e))) / (2 * step)
        for e in np.eye(3)
    ], axis=-1)
    np.testing.assert_allclose(beam.jacobian(points, center, theta), numeric, rtol=1e-5,
                               atol=2e-6 * max(np.abs(numeric).max(), 1e-6))


@pytest.mark.parametrize("name", sorted(PROFILES))
@settings(max_examples=20, deadline=None)
@given(theta=ANGLES, seed=SEEDS)
def test_vjp_pullback_equals_cotangent_contracted_with_jacobian(name, theta, seed):
    beam, points, center, rng = _case(name, seed)
    ablated, pullback = beam.ablate_vjp(points, center, theta)
    np.testing.assert_allclose(ablated, beam.ablate(points, center, incident_vector(theta)), rtol=1e-14, atol=1e-18)
    w = rng.normal(size=(len(points), 3))
    expected = np.einsum("ni,nij->j", w, beam.jacobian(points, center, theta))
    np.testing.assert_allclose(pullback(w), expected, rtol=1e-10, atol=1e-18)


@pytest.mark.parametrize("name", sorted(PROFILES))
def test_default_gradient_factor_agrees_with_each_override(name):
    beam = PROFILES[name]
    s_sq = np.linspace(0.0, 6e-6, 97)
    along = np.linspace(-1e-3, 1e-3, 97)
    np.testing.assert_allclose(beam.gradient_factor(s_sq, beam.radial_depth(s_sq), along),
                               BeamProfile.gradient_factor(beam, s_sq, beam.radial_depth(s_sq), along),
                               rtol=1e-12, atol=1e-18)


@pytest.mark.parametrize("name", sorted(PROFILES))
def test_support_and_footprint_radii_bound_the_cut(name):
    beam = PROFILES[name]
    s = np.linspace(0.0, 5e-3, 20001)
    depth = beam.radial_depth(s**2)
    for level in (1e-7, 1e-5, 0.5 * beam.amplitude):
        radius = beam.support_radius(level)
        assert depth[s > radius].max(initial=0.0) < level
        assert depth[s <= radius - 1e-5].min() >= level  # and it is tight (within 10 um)
    assert beam.support_radius(2.0 * beam.amplitude) == 0.0
    assert beam.footprint_radius() == beam.support_radius(beam.amplitude * FOOTPRINT_DEPTH_FRACTION)


@pytest.mark.parametrize("name", sorted(PROFILES))
def test_plane_integral_equals_a_numerical_quadrature(name):
    beam = PROFILES[name]
    s = np.linspace(0.0, 8e-3, 400001)
    values = beam.radial_depth(s**2) * s
    numeric = 2.0 * math.pi * float(np.sum(0.5 * (values[1:] + values[:-1]) * np.diff(s)))
    assert beam.plane_integral() == pytest.approx(numeric, rel=1e-6)
    assert beam.equivalent_sigma() == pytest.approx(math.sqrt(numeric / (2 * math.pi * beam.amplitude)), rel=1e-6)


@pytest.mark.parametrize("name", sorted(PROFILES))
def test_with_amplitude_scales_the_depth_and_keeps_the_shape(name):
    beam = PROFILES[name]
    scaled = beam.with_amplitude(0.25 * beam.amplitude)
    s_sq = np.linspace(0.0, 5e-6, 50)
    np.testing.assert_allclose(scaled.radial_depth(s_sq), 0.25 * beam.radial_depth(s_sq), rtol=1e-14, atol=1e-20)
    assert scaled.amplitude == pytest.approx(0.25 * beam.amplitude, rel=1e-15)
    assert type(scaled) is type(beam)
    again = type(beam).from_parameters_mm(beam.parameters_mm()).parameters_mm()
    for key, value in beam.parameters_mm().items():
        np.testing.assert_allclose(again[key], value, rtol=1e-15)
