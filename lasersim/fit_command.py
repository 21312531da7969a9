"""``lasersim fit [FILE ...] [--synthetic [--synthetic-profile JSON]] [--model M] [--save-row NAME] [--json]``.

Fits a crater profile. Reads the cloud files (CSV, PLY, NPY/NPZ; all of them together form
one data set) or generates the synthetic Micro-CT-like clouds (of the paper's Gaussian, or
of the profile ``--synthetic-profile`` specifies, ``{"kind": name, **parameters in mm}``),
fits the ``--model`` with :func:`~lasersim.fitting.fit_profile` (``auto``: all three,
chosen by held-out RMSE by pulse) and prints the result in millimetres and degrees: one
JSON object with ``--json``, a short table otherwise. ``--save-row NAME`` appends the
fitted profile to the laser parameter table (atomically; an existing NAME is refused).
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from lasersim.beam_profile import BeamProfile
from lasersim.clouds import CavityCloud, read_cavity_cloud, synthetic_cavity_clouds
from lasersim.errors import ConfigError, EmptyInputError, LasersimError
from lasersim.fitting import BeamFit, ModelFit, fit_profile
from lasersim.parameters import append_laser_row
from lasersim.profiles import profile_from_spec
from lasersim.units import MM_PER_M


def _candidate(fit: ModelFit) -> dict:
    return {
        "model": fit.model,
        "parameters": fit.beam.parameters_mm(),
        "standard_errors": fit.standard_errors,
        "rmse_mm": fit.rmse * MM_PER_M,
        "heldout_rmse_mm": None if fit.heldout_rmse is None else fit.heldout_rmse * MM_PER_M,
        "n_parameters": fit.n_parameters,
        "bic": fit.bic,
    }


def fit_summary(fit: BeamFit, source: str) -> dict:
    """Return the fit as a JSON-ready dict, lengths in mm and angles in degrees."""
    chosen = next(c for c in fit.candidates if c.model == fit.model)
    summary = {
        "source": source,
        "model": fit.model,
        "amplitude_mm": fit.amplitude * MM_PER_M,
        "sigma_mm": fit.sigma * MM_PER_M,
        "rmse_mm": fit.rmse * MM_PER_M,
        "rmse_pct_of_amplitude": 100.0 * fit.rmse / fit.amplitude,
        "heldout_rmse_mm": None if chosen.heldout_rmse is None else chosen.heldout_rmse * MM_PER_M,
        "n_points": fit.n_points,
        "n_angles": fit.n_angles,
        "parameters": fit.beam.parameters_mm(),
        "standard_errors": chosen.standard_errors,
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
        "candidates": [_candidate(candidate) for candidate in fit.candidates],
    }
    if fit.model == "super_gaussian":
        summary["shape_exponent"] = fit.beam.shape_exponent
    return summary


def _print_table(summary: dict) -> None:
    print(f"lasersim fit: {summary['n_points']} points, {summary['n_angles']} incidence angles "
          f"({summary['source']}); model {summary['model']}")
    errors = summary["standard_errors"]
    for label, key in (("L_G", "amplitude_mm"), ("sigma_G", "sigma_mm")):
        spread = f" +- {errors[key]:.4f}" if key in errors else ""
        print(f"  {label:<8} {summary[key]:.4f}{spread} mm  (log-linear start {summary['initial_' + key]:.4f})")
    if "shape_exponent" in summary:
        print(f"  p        {summary['shape_exponent']:.4f} +- {errors['shape_exponent']:.4f}")
    print(f"  RMSE     {summary['rmse_mm']:.4f} mm  ({summary['rmse_pct_of_amplitude']:.1f} % of L_G)")
    print(f"  {'theta_deg (x, y, z)':<24}{'points':>8}{'rmse_mm':>10}")
    for row in summary["per_angle"]:
        theta = ", ".join(f"{x:g}" for x in row["theta_deg"])
        print(f"  {'(' + theta + ')':<24}{row['n_points']:>8}{row['rmse_mm']:>10.4f}")
    print(f"  {'model':<16}{'params':>7}{'rmse_mm':>10}{'heldout_mm':>12}{'bic':>14}")
    for row in summary["candidates"]:
        heldout = "-" if row["heldout_rmse_mm"] is None else f"{row['heldout_rmse_mm']:.5f}"
        print(f"  {row['model']:<16}{row['n_parameters']:>7}{row['rmse_mm']:>10.5f}{heldout:>12}{row['bic']:>14.1f}")


def _synthetic_profile(text: str) -> BeamProfile:
    """The profile of ``--synthetic-profile``: a JSON profile spec (:func:`lasersim.profiles.profile_from_spec`)."""
    try:
        spec = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConfigError(f"--synthetic-profile is not valid JSON: {exc}") from None
    try:
        return profile_from_spec(spec)
    except LasersimError as exc:
        raise ConfigError(f"--synthetic-profile: {exc}") from None


def run(args: argparse.Namespace) -> int:
    """Run the sub-command; bad input raises a LasersimError (exit code 2 in ``cli.main``)."""
    if args.csv and args.synthetic:
        raise ConfigError("give cloud files or --synthetic, not both")
    if args.synthetic_profile is not None and not args.synthetic:
        raise ConfigError("--synthetic-profile only goes with --synthetic")
    if args.synthetic:
        beam = None if args.synthetic_profile is None else _synthetic_profile(args.synthetic_profile)
        cloud = synthetic_cavity_clouds(beam, seed=args.seed)
        source = f"synthetic, seed {args.seed}"
        if beam is not None:
            source = f"ours, synthetic clouds of {args.synthetic_profile} (paper's angles and noise), seed {args.seed}"
    elif args.csv:
        cloud = CavityCloud.concatenate([read_cavity_cloud(path) for path in args.csv])
        source = ", ".join(args.csv)
    else:
        raise EmptyInputError("no input: give one or more cloud files (CSV theta_x,theta_y,theta_z,x,y,z, "
                              "PLY or NPY/NPZ) or --synthetic")
    if args.table and not args.save_row:
        raise ConfigError("--table only goes with --save-row")
    fit = fit_profile(cloud, args.model)
    summary = fit_summary(fit, source)
    if args.save_row:
        append_laser_row(args.save_row, fit.beam, fit.rmse, f"lasersim fit --model {args.model}: {source}",
                         tissue=source, path=args.table)
        summary["saved_row"] = args.save_row
    if args.json:
        print(json.dumps(summary))
    else:
        _print_table(summary)
        if args.save_row:
            print(f"  saved as laser row {args.save_row!r}")
    return 0
