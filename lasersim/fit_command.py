"""``lasersim fit [CSV ...] [--synthetic] [--seed N] [--json]``: fit the beam to cavity clouds.

Reads the CSV files (all of them together form one data set) or generates the
synthetic Micro-CT-like clouds, fits (L_G, sigma_G) with :func:`~lasersim.fitting.fit_beam`
and prints the result in millimetres and degrees: one JSON object with ``--json``,
a short table otherwise.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from lasersim.clouds import CavityCloud, read_cavity_csv, synthetic_cavity_clouds
from lasersim.errors import ConfigError, EmptyInputError
from lasersim.fitting import BeamFit, fit_beam
from lasersim.units import MM_PER_M


def fit_summary(fit: BeamFit, source: str) -> dict:
    """Return the fit as a JSON-ready dict, lengths in mm and angles in degrees."""
    return {
        "source": source,
        "amplitude_mm": fit.amplitude * MM_PER_M,
        "sigma_mm": fit.sigma * MM_PER_M,
        "rmse_mm": fit.rmse * MM_PER_M,
        "rmse_pct_of_amplitude": 100.0 * fit.rmse / fit.amplitude,
        "n_points": fit.n_points,
        "n_angles": fit.n_angles,
        "initial_amplitude_mm": fit.initial_amplitude * MM_PER_M,
        "initial_sigma_mm": fit.initial_sigma * MM_PER_M,
        "per_angle": [
            {
                "theta_deg": np.round(np.degrees(theta), 9).tolist(),
                "n_points": int(count),
                "rmse_mm": rmse * MM_PER_M,
            }
            for theta, count, rmse in zip(fit.angles, fit.angle_points, fit.angle_rmse)
        ],
    }


def _print_table(summary: dict) -> None:
    print(f"lasersim fit: {summary['n_points']} points, {summary['n_angles']} incidence angles "
          f"({summary['source']})")
    for label, key in (("L_G", "amplitude_mm"), ("sigma_G", "sigma_mm")):
        print(f"  {label:<8} {summary[key]:.4f} mm  (log-linear start {summary['initial_' + key]:.4f})")
    print(f"  RMSE     {summary['rmse_mm']:.4f} mm  ({summary['rmse_pct_of_amplitude']:.1f} % of L_G)")
    print(f"  {'theta_deg (x, y, z)':<24}{'points':>8}{'rmse_mm':>10}")
    for row in summary["per_angle"]:
        theta = ", ".join(f"{x:g}" for x in row["theta_deg"])
        print(f"  {'(' + theta + ')':<24}{row['n_points']:>8}{row['rmse_mm']:>10.4f}")


def run(args: argparse.Namespace) -> int:
    """Run the sub-command; bad input raises a LasersimError (exit code 2 in ``cli.main``)."""
    if args.csv and args.synthetic:
        raise ConfigError("give CSV files or --synthetic, not both")
    if args.synthetic:
        cloud = synthetic_cavity_clouds(seed=args.seed)
        source = f"synthetic, seed {args.seed}"
    elif args.csv:
        cloud = CavityCloud.concatenate([read_cavity_csv(path) for path in args.csv])
        source = ", ".join(args.csv)
    else:
        raise EmptyInputError("no input: give one or more CSV files (theta_x,theta_y,theta_z,x,y,z) "
                              "or --synthetic")
    summary = fit_summary(fit_beam(cloud), source)
    if args.json:
        print(json.dumps(summary))
    else:
        _print_table(summary)
    return 0
