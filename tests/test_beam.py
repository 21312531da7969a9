"""GaussianBeam, axis_distance and heron_axis_distance against closed forms and finite differences."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lasersim import (
    PERPENDICULAR,
    EmptyInputError,
    GaussianBeam,
    NonFiniteError,
    ParameterError,
    ShapeError,
    axis_distance,
    default_beam,
    heron_axis_distance,
    incident_vector,
)

BEAM = default_beam()
SEEDS = st.integers(0, 2**32 - 1)
ANGLES = st.lists(st.floats(np.radians(-80.0), np.radians(80.0)), min_size=3, max_size=3)


def _unit(rng, n=None):
    x = rng.normal(size=(3,) if n is None else (n, 3))
    return x / np.linalg.norm(x, axis=-1, keepdims=True)


def _surface_points(rng, n, spread=3.0 * BEAM.sigma):
    return np.column_stack((rng.uniform(-spread, spread, (n, 2)), np.zeros(n)))


@settings(max_examples=60, deadline=None)
@given(seed=SEEDS, log_scale=st.floats(-6.0, -2.0), min_angle_deg=st.sampled_from([10.0, 30.0, 80.0]))
def test_heron_equals_closed_form_on_random_triangles(seed, log_scale, min_angle_deg):
    # Triangles (p_c, q_c, q_i) at length scale 1 um .. 1 cm, with q_i seen from q_c at
    # 10..170 deg from the beam (a surface tilted up to 80 deg), so down to a few um from
    # the axis. L_ref = the scale of the triangle (the paper's "1" in its millimetres).
    rng = np.random.default_rng(seed)
    scale = 10.0**log_scale
    center, v = rng.normal(size=3) * scale, _unit(rng)
    angle = np.radians(rng.uniform(min_angle_deg, 180.0 - min_angle_deg, 64))
    across = np.cross(v, _unit(rng, 64))
    across /= np.linalg.norm(across, axis=1, keepdims=True)
    length = scale * rng.uniform(0.05, 1.0, 64)
    points = center + length[:, None] * (np.sin(angle)[:, None] * across + np.cos(angle)[:, None] * v)
    closed = axis_distance(points, center, v)
    heron = heron_axis_distance(points, center, v, reference_length=scale)
    np.testing.assert_allclose(heron, closed, rtol=1e-12, atol=0.0)
    np.testing.assert_allclose(closed, length * np.sin(angle), rtol=1e-12)


def test_closed_form_stays_exact_at_the_axis():
    # Exactly representable geometry: beam along -z through the origin, points (s, 0, t).
    s = np.logspace(-12, -3, 10)
    points = np.column_stack((s, np.zeros_like(s), np.full_like(s, -1e-3)))
    np.testing.assert_allclose(axis_distance(points, np.zeros(3), PERPENDICULAR), s, rtol=4e-16)
    assert axis_distance([[0.0, 0.0, -2e-3]], np.zeros(3), PERPENDICULAR)[0] == 0.0


def test_depth_follows_the_gaussian_profile():
    # Points at known distances s from a tilted axis, anywhere along it (eq. 2).
    rng = np.random.default_rng(1)
    center, v = rng.normal(size=3) * 1e-3, _unit(rng)
    across = np.cross(v, [1.0, 0.0, 0.0])
    across /= np.linalg.norm(across)
    s = BEAM.sigma * np.array([0.0, 0.5, 1.0, 2.0, 3.0])
    points = center + s[:, None] * across + rng.normal(size=(5, 1)) * 1e-3 * v
    expected = BEAM.amplitude * np.exp(-0.5 * (s / BEAM.sigma) ** 2)
    np.testing.assert_allclose(BEAM.depth(points, center, v), expected, rtol=1e-12)
    assert BEAM.depth(points, center, v)[0] == pytest.approx(BEAM.amplitude, rel=1e-15)


def test_ablate_moves_each_point_along_the_beam_by_its_depth():
    rng = np.random.default_rng(2)
    points, center = _surface_points(rng, 200), np.zeros(3)
    v = incident_vector(np.radians([25.0, -40.0, 0.0]))
    moved = BEAM.ablate(points, center, v)
    np.testing.assert_allclose(moved - points, np.outer(BEAM.depth(points, center, v), v), atol=1e-18)
    np.testing.assert_allclose(axis_distance(moved, center, v), axis_distance(points, center, v), atol=1e-15)
    # A non-unit v is normalised.
    np.testing.assert_allclose(BEAM.ablate(points, center, 3.0 * v), moved, rtol=0.0, atol=1e-18)


def _central_difference(points, center, theta, v0, step=1e-6):
    columns = []
    for j in range(3):
        shift = np.zeros(3)
        shift[j] = step
        plus = BEAM.ablate(points, center, incident_vector(theta + shift, v0))
        minus = BEAM.ablate(points, center, incident_vector(theta - shift, v0))
        columns.append((plus - minus) / (2.0 * step))
    return np.stack(columns, axis=-1)


@settings(max_examples=60, deadline=None)
@given(theta=ANGLES, seed=SEEDS, tilted_v0=st.booleans())
def test_jacobian_equals_central_differences_of_ablate(theta, seed, tilted_v0):
    rng = np.random.default_rng(seed)
    theta = np.array(theta)
    v0 = _unit(rng) * np.array([0.3, 0.3, -1.0]) if tilted_v0 else PERPENDICULAR
    points = _surface_points(rng, 32)
    center = np.append(rng.uniform(-BEAM.sigma, BEAM.sigma, 2), 0.0)
    jacobian = BEAM.jacobian(points, center, theta, v0)
    assert jacobian.shape == (32, 3, 3)
    numeric = _central_difference(points, center, theta, v0)
    np.testing.assert_allclose(jacobian, numeric, rtol=1e-6, atol=1e-6 * np.abs(numeric).max())


@settings(max_examples=30, deadline=None)
@given(theta=ANGLES, seed=SEEDS)
def test_vjp_pullback_equals_cotangent_contracted_with_jacobian(theta, seed):
    rng = np.random.default_rng(seed)
    points, center = _surface_points(rng, 50), rng.normal(size=3) * 1e-4
    ablated, pullback = BEAM.ablate_vjp(points, center, theta)
    np.testing.assert_allclose(ablated, BEAM.ablate(points, center, incident_vector(theta)), atol=1e-18)
    w = rng.normal(size=(50, 3))
    expected = np.einsum("ni,nij->j", w, BEAM.jacobian(points, center, theta))
    np.testing.assert_allclose(pullback(w), expected, rtol=1e-10, atol=1e-12 * np.abs(expected).max())


def test_single_point_and_perpendicular_incidence():
    # On the axis of a perpendicular pulse: Q = q - L_G e_z, and dQ/dtheta = L_G dv/dtheta.
    q = np.array([[1e-3, 2e-3, 0.0]])
    np.testing.assert_allclose(BEAM.ablate(q, q[0], PERPENDICULAR), q - [0.0, 0.0, BEAM.amplitude])
    jacobian = BEAM.jacobian(q, q[0], np.zeros(3))
    np.testing.assert_allclose(jacobian[0], BEAM.amplitude * np.array([[0, -1, 0], [1, 0, 0], [0, 0, 0]]),
                               atol=1e-18)


GOOD = dict(points=np.zeros((4, 3)), center=np.zeros(3), v=PERPENDICULAR)


@pytest.mark.parametrize(
    ("change", "error", "words"),
    [
        (dict(points=np.full((4, 3), np.nan)), NonFiniteError, "points"),
        (dict(points=[[0.0, 0.0, np.inf]]), NonFiniteError, "points"),
        (dict(center=[0.0, np.nan, 0.0]), NonFiniteError, "center"),
        (dict(v=[np.inf, 0.0, -1.0]), NonFiniteError, "v"),
        (dict(points=np.zeros((4, 2))), ShapeError, "points"),
        (dict(points=np.zeros(3)), ShapeError, "points"),
        (dict(center=np.zeros(2)), ShapeError, "center"),
        (dict(v=np.zeros((1, 3))), ShapeError, "v"),
        (dict(points=np.zeros((0, 3))), EmptyInputError, "points"),
        (dict(v=np.zeros(3)), ParameterError, "zero length"),
        (dict(points=[["a", "b", "c"]]), ShapeError, "numeric"),
    ],
)
@pytest.mark.parametrize("method", ["depth", "ablate"])
def test_bad_arrays_raise_named_errors(change, error, words, method):
    arguments = {**GOOD, **change}
    with pytest.raises(error, match=words):
        getattr(BEAM, method)(arguments["points"], arguments["center"], arguments["v"])


@pytest.mark.parametrize(
    ("theta", "v0", "error"),
    [
        ([0.0, np.nan, 0.0], PERPENDICULAR, NonFiniteError),
        ([0.0, 0.0], PERPENDICULAR, ShapeError),
        (np.zeros(3), np.zeros(3), ParameterError),
        (np.zeros(3), [0.0, 0.0, np.inf], NonFiniteError),
    ],
)
def test_bad_angles_raise_named_errors(theta, v0, error):
    for call in (BEAM.jacobian, BEAM.ablate_vjp):
        with pytest.raises(error):
            call(np.zeros((2, 3)), np.zeros(3), theta, v0)


def test_bad_cotangent_and_parameters():
    _, pullback = BEAM.ablate_vjp(np.zeros((2, 3)), np.zeros(3), np.zeros(3))
    with pytest.raises(ShapeError, match="cotangent"):
        pullback(np.zeros((3, 3)))
    with pytest.raises(NonFiniteError, match="cotangent"):
        pullback(np.full((2, 3), np.nan))
    for amplitude, sigma, error in [(0.0, 1e-3, ParameterError), (1e-3, -1e-3, ParameterError),
                                    (np.nan, 1e-3, NonFiniteError), (1e-3, np.inf, NonFiniteError),
                                    ("wide", 1e-3, ParameterError)]:
        with pytest.raises(error):
            GaussianBeam(amplitude, sigma)
    with pytest.raises(ParameterError, match="reference_length"):
        heron_axis_distance(np.zeros((1, 3)), np.zeros(3), PERPENDICULAR, reference_length=0.0)


def test_with_width_scale_widens_about_the_axis():
    """d_k(s) = d(s / k): the same depth at k times the distance; the plane integral grows by k^2."""
    from lasersim.super_gaussian import SuperGaussianBeam

    wide = BEAM.with_width_scale(1.1)
    s = np.linspace(0.0, 3e-3, 7)
    points = np.column_stack((s, np.zeros_like(s), np.zeros_like(s)))
    np.testing.assert_allclose(wide.depth(points * 1.1, np.zeros(3), PERPENDICULAR),
                               BEAM.depth(points, np.zeros(3), PERPENDICULAR), rtol=1e-12)
    assert wide.plane_integral() == pytest.approx(1.21 * BEAM.plane_integral(), rel=1e-12)
    assert wide.amplitude == BEAM.amplitude
    with pytest.raises(ParameterError, match="factor"):
        BEAM.with_width_scale(0.0)
    with pytest.raises(ParameterError, match="width scaling"):
        SuperGaussianBeam(1e-3, 5e-4, 4.0).with_width_scale(1.1)


def test_with_amplitude_is_dataclass_replace_and_checks_the_amplitude():
    """The Gaussian's own with_amplitude (no dataclasses.replace) gives replace's beam: type, fields, equality, hash;
    a subclass takes replace; a bad amplitude raises replace's error."""
    import dataclasses

    class Wider(GaussianBeam):
        pass

    for beam in (BEAM, Wider(BEAM.amplitude, BEAM.sigma)):
        for amplitude in (1e-6, 0.3e-3, 2.5e-3, np.float32(1e-4), 7):
            new, reference = beam.with_amplitude(amplitude), dataclasses.replace(beam, amplitude=amplitude)
            assert type(new) is type(reference) is type(beam) and new == reference and hash(new) == hash(reference)
            assert type(new.amplitude) is float and new.sigma is beam.sigma and repr(new) == repr(reference)
        for bad, error in ((0.0, ParameterError), (-1e-4, ParameterError), (np.nan, NonFiniteError),
                           (np.inf, NonFiniteError), ("1e-4", ParameterError), (True, ParameterError)):
            with pytest.raises(error, match="amplitude"):
                beam.with_amplitude(bad)


def test_support_radius_is_the_numpy_formula_bit_for_bit():
    """sigma sqrt(2 ln(L / depth)) with numpy's log and the exact sqrt: numpy's own scalar expression's floats."""
    rng = np.random.default_rng(3)
    for amplitude, sigma, depth in zip(10.0 ** rng.uniform(-6, -2, 2000), 10.0 ** rng.uniform(-5, -3, 2000),
                                       10.0 ** rng.uniform(-9, -3, 2000)):
        beam = GaussianBeam(float(amplitude), float(sigma))
        expected = 0.0 if depth >= amplitude else float(sigma * np.sqrt(2.0 * np.log(amplitude / depth)))
        assert beam.support_radius(float(depth)) == expected
