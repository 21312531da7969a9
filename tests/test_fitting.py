"""fit_beam and fit_profile: recovery from synthetic clouds, residuals, optimality, model selection, degenerate data."""

import numpy as np
import pytest

from lasersim import (
    BeamFit,
    CavityCloud,
    DegenerateDataError,
    EmptyInputError,
    GaussianBeam,
    ParameterError,
    RadialBeam,
    SuperGaussianBeam,
    default_beam,
    fit_beam,
    fit_profile,
    incident_plane_samples,
    incident_vector,
    laser_parameters,
    synthetic_cavity_clouds,
)

PAPER = laser_parameters()
TILTED = ((10.0, 0.0, 0.0), (0.0, 25.0, 0.0), (-35.0, 20.0, 0.0), (40.0, -45.0, 10.0), (0.0, 60.0, 0.0))


def _independent_residuals(cloud: CavityCloud, beam: GaussianBeam) -> np.ndarray:
    v = np.array([incident_vector(theta) for theta in cloud.angles])
    s = np.linalg.norm(np.cross(cloud.points, v), axis=1)
    return beam.amplitude * np.exp(-0.5 * (s / beam.sigma) ** 2) - cloud.points[:, 2] / v[:, 2]


@pytest.mark.parametrize("beam", [default_beam(), GaussianBeam(0.4e-3, 0.25e-3), GaussianBeam(3e-3, 1.5e-3)])
def test_noise_free_clouds_at_tilted_angles_are_recovered(beam):
    cloud = synthetic_cavity_clouds(beam, angles_deg=TILTED, repeats=2, points_per_cloud=200, noise=0.0)
    fit = fit_beam(cloud)
    assert fit.amplitude == pytest.approx(beam.amplitude, rel=1e-3)
    assert fit.sigma == pytest.approx(beam.sigma, rel=1e-3)
    # In fact exact up to rounding, and the log-linear start already is.
    assert fit.amplitude == pytest.approx(beam.amplitude, rel=1e-9)
    assert fit.sigma == pytest.approx(beam.sigma, rel=1e-9)
    assert fit.initial_sigma == pytest.approx(beam.sigma, rel=1e-9)
    assert fit.rmse < 1e-9 * beam.amplitude
    assert (fit.n_points, fit.n_angles) == (len(cloud), len(TILTED))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_papers_noise_gives_the_papers_fit_and_rmse(seed):
    fit = fit_beam(synthetic_cavity_clouds(seed=seed))
    assert fit.amplitude == pytest.approx(PAPER.beam.amplitude, rel=0.02)
    assert fit.sigma == pytest.approx(PAPER.beam.sigma, rel=0.02)
    assert fit.rmse == pytest.approx(0.1468e-3, rel=0.10)
    assert fit.n_angles == 4
    np.testing.assert_allclose(fit.angle_rmse, 0.1468e-3, rtol=0.10)


def test_reported_residuals_match_an_independent_computation():
    cloud = synthetic_cavity_clouds(angles_deg=TILTED[:3], repeats=3, points_per_cloud=300, seed=4)
    fit = fit_beam(cloud)
    residual = _independent_residuals(cloud, fit.beam)
    assert fit.rmse == pytest.approx(np.sqrt(np.mean(residual**2)), rel=1e-10)
    for theta, count, rmse in zip(fit.angles, fit.angle_points, fit.angle_rmse):
        members = (cloud.angles == theta).all(axis=1)
        assert count == members.sum() == 900
        assert rmse == pytest.approx(np.sqrt(np.mean(residual[members] ** 2)), rel=1e-10)
    pooled = np.sum(fit.angle_points * fit.angle_rmse**2) / fit.n_points
    assert pooled == pytest.approx(fit.rmse**2, rel=1e-12)


def test_fit_is_a_least_squares_minimum():
    cloud = synthetic_cavity_clouds(repeats=2, points_per_cloud=300, seed=9)
    fit = fit_beam(cloud)
    best = np.sum(_independent_residuals(cloud, fit.beam) ** 2)
    for da, ds in [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (-1, 1)]:
        nearby = GaussianBeam(fit.amplitude * (1 + 1e-4 * da), fit.sigma * (1 + 1e-4 * ds))
        assert np.sum(_independent_residuals(cloud, nearby) ** 2) > best


def test_incident_plane_samples_recover_s_and_d():
    beam = default_beam()
    cloud = synthetic_cavity_clouds(angles_deg=TILTED, repeats=1, points_per_cloud=100, noise=0.0, seed=2)
    samples = incident_plane_samples(cloud)
    np.testing.assert_allclose(samples.d, beam.amplitude * np.exp(-0.5 * (samples.s / beam.sigma) ** 2),
                               rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(samples.angles[samples.group], cloud.angles)
    assert len(samples.angles) == len(TILTED)


def test_beam_property_and_result_type():
    fit = fit_beam(synthetic_cavity_clouds(repeats=1, points_per_cloud=100, seed=1))
    assert isinstance(fit, BeamFit)
    assert fit.beam == GaussianBeam(fit.amplitude, fit.sigma)


def _cloud(points, theta_deg=(0.0, 0.0, 0.0)):
    points = np.asarray(points, dtype=float)
    return CavityCloud(np.tile(np.radians(theta_deg), (len(points), 1)), points)


def test_degenerate_clouds_raise():
    rng = np.random.default_rng(0)
    flat = np.column_stack((rng.uniform(-1e-3, 1e-3, (50, 2)), np.zeros(50)))
    with pytest.raises(DegenerateDataError, match="zero depth"):
        fit_beam(_cloud(flat))
    with pytest.raises(DegenerateDataError, match="zero depth"):
        fit_beam(_cloud(flat + [0.0, 0.0, 1e-4]))  # all above the surface
    with pytest.raises(DegenerateDataError, match="at least 3 points"):
        fit_beam(_cloud([[0.0, 0.0, -1e-3], [1e-4, 0.0, -0.9e-3]]))
    on_axis = np.column_stack((np.zeros((20, 2)), -rng.uniform(0.5e-3, 1e-3, 20)))
    with pytest.raises(DegenerateDataError, match="same distance"):
        fit_beam(_cloud(on_axis))
    s = np.linspace(0.0, 1e-3, 20)
    rising = np.column_stack((s, np.zeros(20), -1e-3 * (1.0 + s / 1e-3)))
    with pytest.raises(DegenerateDataError, match="does not decrease"):
        fit_beam(_cloud(rising))
    deep = np.column_stack((s, np.zeros(20), -1e-3 * np.exp(-(s / 5e-4) ** 2)))
    with pytest.raises(DegenerateDataError, match="off the surface normal"):
        fit_beam(_cloud(deep, theta_deg=(90.0, 0.0, 0.0)))
    with pytest.raises(DegenerateDataError, match="pointing away"):
        fit_beam(_cloud(deep, theta_deg=(180.0, 0.0, 0.0)))
    with pytest.raises(EmptyInputError):
        fit_beam(_cloud(np.zeros((0, 3))))


# -- model selection (issue 10's checks) ------------------------------------------------------
SMALL = {"repeats": 5, "points_per_cloud": 300}
"""4 angles x 5 pulses x 300 points at the paper's noise: small enough for the suite, large enough to decide."""


@pytest.mark.parametrize("p", [0.6, 1.5, 2.5])
def test_auto_chooses_the_super_gaussian_and_recovers_its_parameters(p):
    truth = SuperGaussianBeam(PAPER.beam.amplitude, PAPER.beam.sigma, p)
    fit = fit_profile(synthetic_cavity_clouds(truth, seed=1, **SMALL), "auto")
    assert fit.model == "super_gaussian"
    assert fit.beam.shape_exponent == pytest.approx(p, rel=0.05)
    assert fit.amplitude == pytest.approx(truth.amplitude, rel=0.03)
    assert fit.sigma == pytest.approx(truth.sigma, rel=0.03)
    assert [c.model for c in fit.candidates] == ["gaussian", "super_gaussian", "radial"]
    errors = fit.candidates[1].standard_errors
    assert 0.0 < errors["shape_exponent"] < 0.05 * p
    assert abs(fit.beam.shape_exponent - p) < 4 * errors["shape_exponent"]


def test_auto_keeps_the_gaussian_for_gaussian_clouds():
    fit = fit_profile(synthetic_cavity_clouds(seed=2, **SMALL), "auto")
    assert fit.model == "gaussian" or abs(fit.beam.shape_exponent - 1.0) <= 0.05
    super_gaussian = next(c for c in fit.candidates if c.model == "super_gaussian")
    assert super_gaussian.beam.shape_exponent == pytest.approx(1.0, abs=0.05)


def test_a_flat_topped_terraced_crater_is_best_held_out_by_the_radial_profile():
    terrace = RadialBeam(np.array([0.0, 0.3, 0.5, 0.8, 1.0, 1.3, 2.0]) * 1e-3,
                         np.array([1.2, 1.19, 0.62, 0.6, 0.05, 0.0, 0.0]) * 1e-3)
    fit = fit_profile(synthetic_cavity_clouds(terrace, seed=3, **SMALL), "auto")
    heldout = {c.model: c.heldout_rmse for c in fit.candidates}
    assert min(heldout, key=heldout.get) == "radial" == fit.model
    assert heldout["radial"] < 0.9 * heldout["super_gaussian"]
    assert fit.candidates[2].heldout_rmse == pytest.approx(PAPER.fit_rmse, rel=0.05)


def test_noise_free_radial_fit_reproduces_a_smooth_profile():
    fit = fit_profile(synthetic_cavity_clouds(noise=0.0, repeats=2, points_per_cloud=400), "radial")
    s = np.linspace(0.0, 1.8e-3, 50)
    np.testing.assert_allclose(fit.beam.radial_depth(s**2), PAPER.beam.radial_depth(s**2), atol=0.01e-3)
    assert fit.rmse < 0.005e-3


def test_gaussian_standard_errors_match_the_spread_over_seeds():
    fits = [fit_profile(synthetic_cavity_clouds(seed=seed, repeats=2, points_per_cloud=300), "gaussian")
            for seed in range(12)]
    spread = np.std([fit.amplitude for fit in fits], ddof=1) * 1e3
    reported = np.mean([fit.candidates[0].standard_errors["amplitude_mm"] for fit in fits])
    assert 0.5 < spread / reported < 2.0


def test_held_out_error_is_by_pulse_and_absent_for_a_single_pulse():
    cloud = synthetic_cavity_clouds(repeats=1, points_per_cloud=400, angles_deg=[(0.0, 0.0, 0.0)])
    fit = fit_profile(cloud, "auto")
    assert all(c.heldout_rmse is None for c in fit.candidates)
    assert fit.model == min(fit.candidates, key=lambda c: c.bic).model


def test_fit_beam_keeps_the_papers_numbers():
    fit = fit_beam(synthetic_cavity_clouds(seed=0))
    assert (round(fit.amplitude * 1e3, 4), round(fit.sigma * 1e3, 4), round(fit.rmse * 1e3, 4)) == (
        1.4309, 0.6508, 0.1466)
    assert fit.model == "gaussian" and fit.beam == GaussianBeam(fit.amplitude, fit.sigma)


def test_unknown_model_is_a_parameter_error():
    with pytest.raises(ParameterError, match="unknown model 'lorentz'"):
        fit_profile(synthetic_cavity_clouds(repeats=1, points_per_cloud=50), "lorentz")
