r"""The command-line entry points of the envs layer: ``lasersim episode``, ``train``, ``evaluate``, ``bench episode|env``.

:mod:`lasersim.cli` holds the argument parser and imports each entry point lazily by
``module:function``. The entry points live in one module per layer -- this one for the
commands that need MuJoCo, :mod:`lasersim.planners.experiments` (and
:mod:`lasersim.planners.bench`) for the planner's, :mod:`lasersim.fit_command` (and
:mod:`lasersim.bench_model`) for the core's -- rather than all in one module, because
layers point down: a single module holding every command would sit in ``envs/`` and make
``lasersim fit`` import MuJoCo, gymnasium and dm_control. Each function here only parses
its arguments, runs the layer's library functions and writes or prints the result.

``lasersim episode [--config FILE] [--policy P] --out DIR [--video] [--compare [Q]] [--seed N]``
runs policy ``P`` (any spec of :func:`lasersim.policy_registry.make_policy`: ``planner``,
the default, ``perpendicular``, ``random``, ``ppo:PATH``, ``module.path:ClassName``) and writes
into ``DIR``

* ``metrics.json`` (:func:`lasersim.envs.metrics.episode_metrics`);
* ``pulses.csv``: one row per pulse (planned and delivered beam, errors, volumes, timings);
* ``cavity.png`` (cross-section and depth map with the boundary and the damage) and
  ``pulses.png`` (per-pulse volumes and tilt);
* with ``--video``: ``video.mp4``, H.264 at 30 fps, the wide and close-up views side by
  side (:class:`lasersim.envs.film.EpisodeFilm`): the arm moving between pulses (frames
  every 17 physics steps, ~30 per simulated second), then the beam drawn over the fresh
  crater, over-cut coloured;
* with ``--compare Q``: policy ``Q`` is run too (headless, same seed): ``comparison.json``
  (:func:`lasersim.envs.metrics.comparison_summary`, ratios P / Q) and ``comparison.png``.
  A bare ``--compare`` is ``--compare perpendicular`` (with ``--policy perpendicular``:
  the planner, with ratios perpendicular / planner).

Everything is written into a temporary folder next to ``DIR`` and moved in only when the
episode succeeded: on an error (unknown config key, target off the tissue, a beam pose
out of reach: exit code 2) nothing is left in ``DIR``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from lasersim.benchmarking import print_report
from lasersim.envs.episode import run_episode
from lasersim.envs.episode_config import EpisodeConfig
from lasersim.envs.film import FRAME_SIZE, EpisodeFilm
from lasersim.envs.metrics import comparison_summary, episode_metrics, summary_line
from lasersim.envs.output_folder import staged_output_folder
from lasersim.envs.pulses_csv import write_pulses_csv
from lasersim.envs.surgery import LaserSurgery
from lasersim.errors import ConfigError
from lasersim.policy_registry import make_policy

EPISODE_OUTPUTS = ("metrics.json", "pulses.csv", "cavity.png", "pulses.png", "video.mp4", "comparison.json",
                   "comparison.png")
"""Files ``lasersim episode`` writes; an older ``--out`` folder holding only these is replaced whole."""
TRAIN_OUTPUTS = ("model.zip", "summary.json")
"""Files ``lasersim train`` writes."""


def episode_command(args: argparse.Namespace) -> int:
    """The ``lasersim episode`` command (arguments in :mod:`lasersim.cli`); returns the exit code."""
    from lasersim.envs.plots import plot_cavity, plot_comparison, plot_pulses

    config = EpisodeConfig.from_json(args.config) if args.config else EpisodeConfig.default()
    policy = make_policy(args.policy)
    baseline = _baseline(policy, getattr(args, "compare", None))
    out = Path(args.out)
    with staged_output_folder(out, EPISODE_OUTPUTS) as staging:
        surgery = LaserSurgery(config, render=FRAME_SIZE if args.video else False)
        try:
            film = EpisodeFilm(surgery, staging / "video.mp4", policy.name) if args.video else None
            try:
                result = run_episode(surgery, policy, args.seed, frame=film, progress=True)
            except BaseException:
                if film is not None:
                    film.video.abort()
                raise
            if film is not None:
                film.video.close()
                result.frames = film.video.frames
            metrics = episode_metrics(result, config, surgery.tissue.cell_area)
            (staging / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n", encoding="utf-8")
            write_pulses_csv(staging / "pulses.csv", result.records)
            plot_cavity(staging / "cavity.png", surgery, result)
            plot_pulses(staging / "pulses.png", result)
            if baseline is not None:
                other = run_episode(surgery, baseline, args.seed, progress=True)
                summary = comparison_summary(metrics, episode_metrics(other, config, surgery.tissue.cell_area))
                (staging / "comparison.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
                plot_comparison(staging / "comparison.png", surgery, result, other)
        finally:
            surgery.close()
    print(summary_line(metrics, out))
    if baseline is not None:
        print(json.dumps(summary))
    return 0


def _baseline(policy, compare: str | None):
    """The policy ``--compare`` names (bare ``--compare``: perpendicular, or the planner against perpendicular).

    Raises:
        ConfigError: an unknown policy, or the same policy twice.
    """
    if compare is None:
        return None
    if compare == "":
        compare = "planner" if policy.name == "perpendicular" else "perpendicular"
    baseline = make_policy(compare)
    if baseline.name == policy.name:
        raise ConfigError(f"--compare needs another policy than --policy; both are {policy.name!r}")
    return baseline


def train_command(args: argparse.Namespace) -> int:
    """``lasersim train ppo [--env ID] --timesteps N --out DIR [--seed S]`` (:mod:`lasersim.envs.training`)."""
    from lasersim.envs.training import ENV_ID, check_env_id, train

    if args.algorithm != "ppo":
        raise ConfigError(f"unknown algorithm {args.algorithm!r}; only ppo")
    env_id = check_env_id(getattr(args, "env", None) or ENV_ID)  # before the output folder is touched
    out = Path(args.out)
    with staged_output_folder(out, TRAIN_OUTPUTS) as folder:
        model, summary = train(args.timesteps, args.seed, env_id)
        model.save(folder / "model.zip")
        (folder / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"lasersim train ppo: {summary['env_id']}, {summary['timesteps']} steps in {summary['wall_s']:.1f} s, "
          f"{summary['episodes_finished']} episodes; wrote {out / 'model.zip'} and {out / 'summary.json'}")
    return 0


def evaluate_command(args: argparse.Namespace) -> int:
    """``lasersim evaluate --policy P [--policy Q ...] [--episodes K] [--seed S] [--json]`` (:mod:`lasersim.envs.evaluation`)."""
    from lasersim.envs.evaluation import compare, format_table

    results = compare(args.policy, args.episodes, args.seed)
    if args.json:
        print(json.dumps(results))
    else:
        n_pulses = next(iter(results.values()))["n_pulses"]
        last = args.seed + args.episodes - 1
        print(f"lasersim evaluate: {args.episodes} episodes per policy, seeds {args.seed}..{last}, "
              f"{n_pulses} pulses each")
        print(format_table(results))
    return 0


def bench_episode_command(args: argparse.Namespace) -> int:
    """``lasersim bench episode [--json]`` (:mod:`lasersim.envs.bench_episode`)."""
    from lasersim.envs.bench_episode import episode_figures, render_figures, upload_figures

    surgery = LaserSurgery()
    figures: dict[str, float | int] = {"n_pulses": surgery.n_pulses}
    for policy in ("planner", "perpendicular"):  # the planner first: the headline figure
        figures.update(episode_figures(surgery, policy))
    figures.update(render_figures(surgery))  # it runs (and so resets) the planner's episode itself
    figures.update(upload_figures())
    print_report("episode", figures, as_json=getattr(args, "json", False))
    return 0


def bench_env_command(args: argparse.Namespace) -> int:
    """``lasersim bench env [--json]`` (:mod:`lasersim.envs.bench_env`)."""
    from lasersim.envs.bench_env import env_figures

    print_report("env", env_figures(), as_json=args.json)
    return 0
