r"""``lasersim experiment mismatch [--config FILE] --out DIR [--seed N] [--json]``: what a wrong crater model costs.

The episode (default: the default episode) is run with the tissue carved by a *true*
profile :math:`T` (:meth:`~lasersim.envs.surgery.LaserSurgery.use_profiles`) three ways:

* ``planner_nominal``: the planner plans on the paper's Gaussian (the config's ``laser``,
  ``co2_paper``) while the tissue is :math:`T`: the model is wrong;
* ``planner_true``: the planner plans on :math:`T` itself;
* ``perpendicular``: :math:`\theta = 0` under :math:`T`, the baseline.

The primary :math:`T` is the laser row :data:`TRUE_LASER` (ours): a super-Gaussian that
``lasersim fit --model auto`` fitted to synthetic flat-bottomed craters (p = 1.75, the
paper's peak depth and pulse volume, the paper's angles, repeats and noise; the command is
in the row's ``source``). The sensitivity repeats the three runs for :math:`T` the
super-Gaussians of :data:`SWEEP_EXPONENTS` with the nominal profile's peak :math:`L` and
pulse volume :math:`V` (:func:`equal_volume_super_gaussian`), and for p = 1, :math:`T` the
nominal profile itself (no mismatch).

Per run: removed, removed-target and over-cut volumes (mm^3, removed = removed target +
over-cut), damaged area, and two mean contour costs of the commanded angles:
``contour_cost_mm_mean`` under :math:`T` (what the tissue incurs) and
``nominal_contour_cost_mm_mean`` under the profile the policy planned on (what its model
predicted). ``DIR`` receives ``metrics.json`` and ``mismatch.png``, whole or not at all
(:func:`lasersim.output_folder.staged_output_folder`).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time
from pathlib import Path

from lasersim.beam_profile import BeamProfile
from lasersim.envs.episode import run_episode
from lasersim.envs.episode_config import EpisodeConfig, episode_config
from lasersim.envs.metrics import episode_metrics
from lasersim.envs.surgery import LaserSurgery
from lasersim.objective import ContourObjective
from lasersim.output_folder import staged_output_folder
from lasersim.policy import PulseCommand, SurgeryView
from lasersim.policy_registry import make_policy
from lasersim.profiles import profile_name
from lasersim.super_gaussian import SuperGaussianBeam
from lasersim.units import MM_PER_M

TRUE_LASER = "co2_flat_synthetic"
"""The laser row of the primary true profile: a super-Gaussian fitted to synthetic flat-bottomed craters (ours)."""

SWEEP_EXPONENTS = (1.5, 2.0)
"""Shape exponents p of the equal-volume super-Gaussians of the sensitivity (besides p = 1 and the fitted row)."""

RUNS = {"planner_nominal": "planner", "planner_true": "planner", "perpendicular": "perpendicular"}
"""The three runs per true profile and their policies."""

MISMATCH_OUTPUTS = ("metrics.json", "mismatch.png")
"""The files the command writes into ``--out``."""

RUN_KEYS = ("removed_mm3", "removed_target_mm3", "overcut_mm3", "damaged_area_mm2", "max_depth_mm",
            "tilt_deg_median", "contour_cost_mm_mean", "nominal_contour_cost_mm_mean", "ik_failures", "n_pulses")
"""The keys of each run in ``metrics.json``: :func:`~lasersim.envs.metrics.episode_metrics`' and the true cost."""


def equal_volume_super_gaussian(beam: BeamProfile, shape_exponent: float) -> SuperGaussianBeam:
    r"""The super-Gaussian with ``beam``'s peak L and pulse volume V and shape exponent p.

    :math:`V = 2\pi\sigma^2 L\,\Gamma(1 + 1/p)` gives :math:`\sigma = \sigma_{eq} / \sqrt{\Gamma(1 + 1/p)}`
    with :meth:`~lasersim.beam_profile.BeamProfile.equivalent_sigma` :math:`\sigma_{eq}` (metres).
    """
    sigma = beam.equivalent_sigma() / math.sqrt(math.gamma(1.0 + 1.0 / shape_exponent))
    return SuperGaussianBeam(beam.amplitude, sigma, shape_exponent)


class TrueCostPolicy:
    """A policy that books the contour cost of each command under the tissue's true profile.

    Args:
        policy: The wrapped policy (its commands are passed on unchanged).
        surgery: The surgery it acts on (its :meth:`~LaserSurgery.carving_beam` gives the true profile).
    """

    def __init__(self, policy, surgery: LaserSurgery) -> None:
        self.policy = make_policy(policy)
        self.name = self.policy.name
        self.surgery = surgery
        self.costs: list[float] = []

    def reset(self, seed: int | None = None) -> None:
        """Reset the wrapped policy and the booked costs."""
        self.policy.reset(seed)
        self.costs = []

    def act(self, view: SurgeryView) -> PulseCommand:
        """The wrapped policy's command; its contour cost under the true profile is appended to :attr:`costs`, m."""
        command = self.policy.act(view)
        surgery = self.surgery
        objective = ContourObjective(surgery.carving_beam(command.amplitude), surgery.field,
                                     surgery.contour_points(command.center), surgery.pulse_center(command.center),
                                     eps=surgery.config.eps)
        self.costs.append(objective.value(command.theta))
        return command


def _profile(beam: BeamProfile, source: str) -> dict:
    return {"source": source, "model": profile_name(beam), "parameters_mm": beam.parameters_mm(),
            "plane_integral_mm3": beam.plane_integral() * MM_PER_M**3}


def _true_profiles(config: EpisodeConfig) -> list[tuple[float, BeamProfile, str]]:
    """(p, true profile, source) of the sensitivity, by p; the fitted row's source is :data:`TRUE_LASER`."""
    nominal = config.beam()
    fitted = dataclasses.replace(config, tissue_profile=TRUE_LASER).tissue_beam()  # scaled as the nominal is
    cases = [(1.0, nominal, f"{config.laser} (no mismatch)"), (fitted.shape_exponent, fitted, TRUE_LASER)]
    cases += [(p, equal_volume_super_gaussian(nominal, p), "equal-volume super-Gaussian") for p in SWEEP_EXPONENTS]
    return sorted(cases, key=lambda case: case[0])


def _run(surgery: LaserSurgery, nominal: BeamProfile, true: BeamProfile, policy: str, seed: int):
    """One episode planned on ``nominal`` and carved by ``true``: its result and its :data:`RUN_KEYS`."""
    surgery.use_profiles(beam=nominal, tissue_beam=true)
    wrapper = TrueCostPolicy(policy, surgery)
    result = run_episode(surgery, wrapper, seed)
    metrics = episode_metrics(result, surgery.config, surgery.tissue.cell_area)
    metrics["nominal_contour_cost_mm_mean"] = metrics["contour_cost_mm_mean"]
    metrics["contour_cost_mm_mean"] = sum(wrapper.costs) / len(wrapper.costs) * MM_PER_M
    return result, {key: metrics[key] for key in RUN_KEYS}


def _ratio(numerator: float, denominator: float) -> float | None:
    """``numerator / denominator``; None when the denominator is 0 (JSON has no infinity)."""
    return numerator / denominator if denominator > 0 else None


def mismatch_experiment(config=None, seed: int = 0, out: str | Path | None = None) -> dict:
    """Run the experiment (module docstring); write :data:`MISMATCH_OUTPUTS` into ``out`` if given.

    Args:
        config: The episode, as :func:`~lasersim.envs.episode_config.episode_config` takes it (None: the default);
            its ``tissue_profile`` is ignored (the experiment sets the true profiles).
        seed: Reset seed of every run.
        out: Output folder, checked before the runs and written whole or not at all (None: nothing is written).

    Returns:
        The ``metrics.json`` document: ``nominal`` and ``true`` (the profiles), the primary
        runs ``planner_nominal``, ``planner_true``, ``perpendicular``, ``overcut_ratio``
        (planner_nominal / planner_true; None if the latter is 0), ``sensitivity`` (per p: the
        profile and the three runs), ``seed``, ``config``, ``wall_s``.

    Raises:
        ConfigError: a bad configuration or output folder.
    """
    config = episode_config(config)
    if out is None:
        return _experiment(config, seed, None)
    with staged_output_folder(out, MISMATCH_OUTPUTS) as staging:
        return _experiment(config, seed, staging)


def _experiment(config: EpisodeConfig, seed: int, staging: Path | None) -> dict:
    """The runs of :func:`mismatch_experiment`; the files go into ``staging`` if given."""
    from lasersim.envs.plots import plot_mismatch

    begin = time.perf_counter()
    nominal = config.beam()
    surgery = LaserSurgery(dataclasses.replace(config, tissue_profile=None))
    sensitivity, primary = [], {}
    for p, true, source in _true_profiles(config):
        runs = {}
        for name, policy in RUNS.items():
            result, runs[name] = _run(surgery, true if name != "planner_nominal" else nominal, true, policy, seed)
            if source == TRUE_LASER:
                primary[name] = result
        sensitivity.append({"shape_exponent": p, "true": _profile(true, source), **runs,
                            "overcut_ratio": _ratio(runs["planner_nominal"]["overcut_mm3"],
                                                    runs["planner_true"]["overcut_mm3"])})
    fitted = next(case for case in sensitivity if case["true"]["source"] == TRUE_LASER)
    document = {
        "experiment": "mismatch",
        "nominal": _profile(nominal, config.laser),
        "true": fitted["true"],
        **{name: fitted[name] for name in RUNS},
        "overcut_ratio": fitted["overcut_ratio"],
        "sensitivity": sensitivity,
        "seed": seed,
        "config": config.to_dict(),
        "wall_s": time.perf_counter() - begin,
    }
    if staging is not None:
        (staging / "metrics.json").write_text(json.dumps(document, indent=2) + "\n", encoding="utf-8")
        plot_mismatch(staging / "mismatch.png", surgery, document, primary)
    return document


def mismatch_command(args: argparse.Namespace) -> int:
    """The ``lasersim experiment mismatch`` command (arguments in :mod:`lasersim.cli`); returns the exit code."""
    document = mismatch_experiment(args.config, args.seed, args.out)
    if args.json:
        print(json.dumps({key: value for key, value in document.items() if key != "config"}))
        return 0
    print(f"mismatch ({document['wall_s']:.1f} s) -> {args.out}")
    print(f"  {'p':>6}  {'run':<16}{'over-cut mm^3':>14}{'target mm^3':>13}{'cost mm':>9}{'nominal cost':>14}")
    for case in document["sensitivity"]:
        for name in RUNS:
            run = case[name]
            print(f"  {case['shape_exponent']:>6.3f}  {name:<16}{run['overcut_mm3']:>14.4f}"
                  f"{run['removed_target_mm3']:>13.3f}{run['contour_cost_mm_mean']:>9.4f}"
                  f"{run['nominal_contour_cost_mm_mean']:>14.4f}")
    return 0
