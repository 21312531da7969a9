r"""``lasersim bench model``: the vectorised beam model against the paper's per-point way.

Times :meth:`GaussianBeam.ablate` plus :meth:`GaussianBeam.jacobian` on
N = 10^6 random surface points under a tilted pulse, and a naive reference
written as the paper describes it, one point at a time in Python on a sample
(extrapolated per point): the triangle ``(p_c, q_c, q_i)`` with
:math:`p_c = q_c - v L_{ref}` (the paper's :math:`L_{ref}` = 1 mm),
:math:`s^2 = 4 p (p-a)(p-b)(p-c) / c^2` by Heron's formula,
:math:`\partial s^2/\partial v = \frac{b (a^2 + c^2 - b^2)}{c^2}
\frac{(q_i - p_c) L_{ref}}{b}` (only side b depends on v), a 3x3
:math:`\partial Q/\partial v = d I + v (\partial d/\partial v)^\top` per point,
times :math:`\partial v/\partial\theta`. The two agree on the sample (reported
as ``naive_max_abs_diff_mm``), which is a check that both compute the same thing.
It also times the objective's path, :meth:`~lasersim.beam_profile.BeamProfile.ablate_vjp`
plus one pull-back, for the Gaussian and, on the same points, for a super-Gaussian
(p = 2) and a radial profile of the same peak and width (``profile_vjp_ms``): the
shared model's cost per profile. The model uses a few BLAS products; run with
``OPENBLAS_NUM_THREADS=1`` for a one-core figure (the value in effect is printed).
"""

from __future__ import annotations

import argparse
import math
import os

import numpy as np

from lasersim.benchmarking import best_of, print_report
from lasersim.parameters import default_beam
from lasersim.radial_beam import RadialBeam
from lasersim.super_gaussian import SuperGaussianBeam
from lasersim.rotation import PERPENDICULAR, incident_vector, incident_vector_jacobian
from lasersim.units import M_PER_MM, MM_PER_M

N_POINTS = 1_000_000
NAIVE_SAMPLE = 2_000
THETA = np.radians([20.0, -10.0, 5.0])
"""A tilted pulse (about 22 deg off the normal), so that no term of the model vanishes."""


def naive_ablate_jacobian(
    points: np.ndarray, center: np.ndarray, theta: np.ndarray, amplitude: float, sigma: float
) -> tuple[np.ndarray, np.ndarray]:
    """Return Q (N, 3) and dQ/dtheta (N, 3, 3) the paper's way, one point at a time."""
    v = incident_vector(theta, PERPENDICULAR)
    dv_dtheta = incident_vector_jacobian(theta, PERPENDICULAR)
    reference = 1.0 * M_PER_MM  # the paper's L_ref = 1 mm, as heron_axis_distance
    incident_center = center - v * reference
    ablated = np.empty_like(points)
    jacobians = np.empty((len(points), 3, 3))
    for i, q in enumerate(points):
        a = math.sqrt(float((q - center) @ (q - center)))
        b = math.sqrt(float((q - incident_center) @ (q - incident_center)))
        c = reference
        p = 0.5 * (a + b + c)
        s_sq = 4.0 * p * (p - a) * (p - b) * (p - c) / c**2
        depth = amplitude * math.exp(-s_sq / (2.0 * sigma**2))
        ds_sq_db = b * (a**2 + c**2 - b**2) / c**2
        db_dv = (q - incident_center) * reference / b
        dd_dv = depth * (-1.0 / (2.0 * sigma**2)) * ds_sq_db * db_dv
        dq_dv = depth * np.eye(3) + np.outer(v, dd_dv)
        ablated[i] = q + v * depth
        jacobians[i] = dq_dv @ dv_dtheta
    return ablated, jacobians


def surface_points(n: int, sigma: float, seed: int = 0) -> np.ndarray:
    """Return ``n`` seeded points on the surface z = 0 within 3 sigma of the origin, (n, 3)."""
    rng = np.random.default_rng(seed)
    return np.column_stack((rng.uniform(-3.0 * sigma, 3.0 * sigma, (n, 2)), np.zeros(n)))


def _vjp_seconds(beam, points: np.ndarray, center: np.ndarray, cotangent: np.ndarray) -> float:
    """Best time of ablate_vjp plus one pull-back."""

    def once() -> None:
        _, pullback = beam.ablate_vjp(points, center, THETA)
        pullback(cotangent)

    return best_of(once, repeats=5)


def comparison_profiles(beam) -> dict:
    """The Gaussian ``beam``, and a super-Gaussian (p = 2) and a radial profile of its peak and width."""
    knots = np.linspace(0.0, 3.0 * beam.sigma, 13)
    depths = beam.radial_depth(knots**2)
    depths[-1] = 0.0
    return {
        "gaussian": beam,
        "super_gaussian": SuperGaussianBeam(beam.amplitude, beam.sigma, 2.0),
        "radial": RadialBeam(knots, depths),
    }


def run(args: argparse.Namespace) -> int:
    """Time both implementations and print the figures (``args.json``: one JSON object)."""
    beam = default_beam()
    points = surface_points(N_POINTS, beam.sigma)
    center = np.zeros(3)
    v = incident_vector(THETA)
    ablate_s = best_of(lambda: beam.ablate(points, center, v), repeats=5)
    jacobian_s = best_of(lambda: beam.jacobian(points, center, THETA), repeats=5)

    sample = points[:NAIVE_SAMPLE]
    naive_s = best_of(
        lambda: naive_ablate_jacobian(sample, center, THETA, beam.amplitude, beam.sigma), repeats=2
    )
    naive_q, naive_j = naive_ablate_jacobian(sample, center, THETA, beam.amplitude, beam.sigma)
    difference = max(
        float(np.abs(naive_q - beam.ablate(sample, center, v)).max()),
        float(np.abs(naive_j - beam.jacobian(sample, center, THETA)).max()),
    )

    cotangent = np.random.default_rng(1).normal(size=points.shape)
    vjp_ms = {name: 1e3 * _vjp_seconds(profile, points, center, cotangent)
              for name, profile in comparison_profiles(beam).items()}
    vectorised_rate = N_POINTS / (ablate_s + jacobian_s)
    naive_rate = NAIVE_SAMPLE / naive_s
    print_report(
        "model",
        {
            "n_points": N_POINTS,
            "openblas_num_threads": os.environ.get("OPENBLAS_NUM_THREADS", "default"),
            "theta_deg": [round(float(x), 3) for x in np.degrees(THETA)],
            "ablate_ms": 1e3 * ablate_s,
            "jacobian_ms": 1e3 * jacobian_s,
            "ablate_points_per_s": N_POINTS / ablate_s,
            "jacobian_points_per_s": N_POINTS / jacobian_s,
            "ablate_jacobian_points_per_s": vectorised_rate,
            "naive_sample_points": NAIVE_SAMPLE,
            "naive_ablate_jacobian_points_per_s": naive_rate,
            "naive_extrapolated_s": N_POINTS / naive_rate,
            "speedup": vectorised_rate / naive_rate,
            "naive_max_abs_diff_mm": difference * MM_PER_M,
            "vjp_ms": vjp_ms["gaussian"],
            "vjp_points_per_s": N_POINTS / (1e-3 * vjp_ms["gaussian"]),
            "profile_vjp_ms": vjp_ms,
        },
        as_json=args.json,
    )
    return 0
