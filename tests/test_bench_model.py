"""The benchmark's naive reference (the paper's Heron-based derivation) agrees with GaussianBeam."""

import json

import numpy as np
import pytest

from lasersim import GaussianBeam, incident_vector
from lasersim import bench_model
from lasersim.cli import main


@pytest.mark.parametrize("theta_deg", [(0.0, 0.0, 0.0), (20.0, -10.0, 5.0), (-60.0, 45.0, 0.0)])
def test_paper_derivation_equals_the_vectorised_model(theta_deg):
    beam = GaussianBeam(1.2e-3, 0.5e-3)
    theta = np.radians(theta_deg)
    points = bench_model.surface_points(300, beam.sigma, seed=1)
    center = np.array([1e-4, -2e-4, 0.0])
    ablated, jacobian = bench_model.naive_ablate_jacobian(points, center, theta, beam.amplitude, beam.sigma)
    expected = beam.ablate(points, center, incident_vector(theta))
    np.testing.assert_allclose(ablated, expected, rtol=0, atol=1e-15)
    np.testing.assert_allclose(jacobian, beam.jacobian(points, center, theta), rtol=0, atol=1e-12)


def test_comparison_profiles_share_the_gaussians_peak_and_width():
    beam = GaussianBeam(1.2e-3, 0.5e-3)
    profiles = bench_model.comparison_profiles(beam)
    s = np.linspace(0.0, 1.5e-3, 31)
    for profile in profiles.values():
        assert profile.amplitude == pytest.approx(beam.amplitude, rel=1e-15)
    np.testing.assert_allclose(profiles["radial"].radial_depth(s**2), beam.radial_depth(s**2), atol=0.02e-3)


def test_bench_prints_every_figure(monkeypatch, capsys):
    monkeypatch.setattr(bench_model, "N_POINTS", 20_000)
    monkeypatch.setattr(bench_model, "NAIVE_SAMPLE", 50)
    assert main(["bench", "model", "--json"]) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures["benchmark"] == "model"
    assert figures["n_points"] == 20_000
    for key in ("ablate_jacobian_points_per_s", "naive_ablate_jacobian_points_per_s", "speedup"):
        assert figures[key] > 0
    assert figures["naive_max_abs_diff_mm"] < 1e-9
    assert set(figures["profile_vjp_ms"]) == {"gaussian", "super_gaussian", "radial"}
    assert figures["vjp_points_per_s"] == pytest.approx(20_000 / (1e-3 * figures["vjp_ms"]))
    assert figures["speedup"] == pytest.approx(
        figures["ablate_jacobian_points_per_s"] / figures["naive_ablate_jacobian_points_per_s"])
