"""The ``lasersim`` command line.

This module is the argument parser; each sub-command's entry point is named here as
``module:function`` and imported lazily. The entry points live in one module per layer
(:mod:`lasersim.fit_command` and :mod:`lasersim.bench_model`, :mod:`lasersim.planners.experiments`
and :mod:`lasersim.planners.bench`, :mod:`lasersim.envs.commands` and
:mod:`lasersim.envs.mismatch`), so that ``lasersim fit`` never loads MuJoCo. Every
:class:`~lasersim.errors.LasersimError` becomes a one-line message on stderr and exit code 2;
SIGTERM, SIGHUP and SIGINT end a command with one line and the exit code 143, 129 or 130,
after its staged output is removed (:mod:`lasersim.signals`), whatever error follows the signal
(:func:`run_guarded`).
"""

from __future__ import annotations

import argparse
import ctypes
import importlib
import signal
import sys
from collections.abc import Callable, Sequence

from lasersim.errors import ConfigError, LasersimError
from lasersim.signals import Interrupted, raise_if_interrupted, received_signal, signals_as_exceptions
from lasersim.validation import as_seed

BENCH_TARGETS = {
    "model": "lasersim.bench_model:run",
    "planner": "lasersim.planners.bench:run",
    "episode": "lasersim.envs.commands:bench_episode_command",
    "env": "lasersim.envs.commands:bench_env_command",
    "resection": "lasersim.bench_resection:run",
    "resect": "lasersim.planners.resect_bench:run",
    "tissue": "lasersim.bench_tissue:run",
    "sdf": "lasersim.bench_sdf:run",
}

EXPERIMENT_TARGETS = {"mismatch": "lasersim.envs.mismatch:mismatch_command"}
"""Experiments run by the envs layer (the paper's Tests 1-3 are :mod:`lasersim.planners.experiments`')."""

POLICY_HELP = "perpendicular | planner | random | ppo:PATH | module.path:ClassName (a user's policy class)"


def _call(target: str, args: argparse.Namespace) -> int:
    module, function = target.split(":")
    return int(getattr(importlib.import_module(module), function)(args) or 0)


def _run_experiment(args: argparse.Namespace) -> int:
    if args.test not in EXPERIMENT_TARGETS and args.config is not None:
        raise ConfigError(f"--config only goes with {' or '.join(EXPERIMENT_TARGETS)}")
    return _call(EXPERIMENT_TARGETS.get(args.test, "lasersim.planners.experiments:run"), args)


def _run_bench(args: argparse.Namespace) -> int:
    targets = [args.target] if args.target else list(BENCH_TARGETS)
    return max(_call(BENCH_TARGETS[name], args) for name in targets)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="lasersim", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)

    fit = commands.add_parser("fit", help="fit a crater profile to cavity point clouds")
    fit.add_argument("csv", nargs="*", help="cloud files: CSV theta_x,theta_y,theta_z,x,y,z[,pulse] (deg, mm), PLY, NPY/NPZ")
    fit.add_argument("--model", default="gaussian", help="gaussian (default) | super_gaussian | radial | auto")
    fit.add_argument("--save-row", metavar="NAME", help="append the fitted profile to the laser table as row NAME")
    fit.add_argument("--table", help="laser table for --save-row (default: the packaged assets/lasers.csv)")
    fit.add_argument("--synthetic", action="store_true", help="fit the synthetic Micro-CT-like clouds")
    fit.add_argument("--synthetic-profile", metavar="JSON",
                     help='true profile of the --synthetic clouds, {"kind": ..., **parameters in mm}')
    fit.add_argument("--seed", default="0", help="seed of the synthetic clouds")
    fit.add_argument("--json", action="store_true", help="print one JSON object")
    fit.set_defaults(target="lasersim.fit_command:run")

    bench = commands.add_parser("bench", help="benchmarks (all when no target is given)")
    bench.add_argument("target", nargs="?", choices=sorted(BENCH_TARGETS))
    bench.add_argument("--json", action="store_true", help="print JSON")
    bench.set_defaults(handler=_run_bench)

    experiment = commands.add_parser("experiment", help="the paper's simulation experiments, and model mismatch")
    experiment.add_argument("test", choices=["test1", "test2", "test3", "all", *EXPERIMENT_TARGETS])
    experiment.add_argument("--out", required=True, help="output folder")
    experiment.add_argument("--seed", default="0")
    experiment.add_argument("--config", help="JSON episode configuration (mismatch only; default: the default episode)")
    experiment.add_argument("--json", action="store_true", help="print one JSON object per test")
    experiment.set_defaults(handler=_run_experiment)

    episode = commands.add_parser("episode", help="one headless surgical episode in MuJoCo")
    episode.add_argument("--config", help="JSON episode configuration (defaults for missing keys)")
    episode.add_argument("--policy", default="planner", help=POLICY_HELP)
    episode.add_argument("--out", required=True, help="output folder")
    episode.add_argument("--video", action="store_true", help="write DIR/video.mp4")
    episode.add_argument("--compare", nargs="?", const="", metavar="POLICY",
                         help="also run POLICY (bare: perpendicular, or the planner for --policy perpendicular): "
                              "DIR/comparison.json and comparison.png")
    episode.add_argument("--seed", default="0")
    episode.set_defaults(target="lasersim.envs.commands:episode_command")

    train = commands.add_parser("train", help="train an RL policy on LaserAblation-v0 or LaserResection-v0")
    train.add_argument("algorithm", choices=["ppo"])
    train.add_argument("--env", default="lasersim/LaserAblation-v0",
                       help="lasersim/LaserAblation-v0 (default) | lasersim/LaserResection-v0 (its train split)")
    train.add_argument("--timesteps", type=int, required=True)
    train.add_argument("--out", required=True, help="output folder")
    train.add_argument("--seed", default="0")
    train.set_defaults(target="lasersim.envs.commands:train_command")

    evaluate = commands.add_parser("evaluate", help="compare policies on LaserAblation-v0")
    evaluate.add_argument("--policy", action="append", required=True,
                          help=POLICY_HELP + " (repeatable)")
    evaluate.add_argument("--episodes", type=int, default=5)
    evaluate.add_argument("--seed", default="0")
    evaluate.add_argument("--json", action="store_true")
    evaluate.set_defaults(target="lasersim.envs.commands:evaluate_command")

    resect = commands.add_parser("resect", help="one resection episode of a policy on a lesion")
    resect.add_argument("--lesion", required=True, help="test lesion name, train_SEED, or a scan FILE.npz")
    resect.add_argument("--policy", default="raster_perpendicular", help=POLICY_HELP + " | raster_perpendicular")
    resect.add_argument("--seed", type=int, default=0)
    resect.add_argument("--randomize", choices=["on", "off"], default="off", help="domain randomisation")
    resect.add_argument("--video", action="store_true", help="write DIR/video.mp4")
    resect.add_argument("--out", required=True, help="output folder")
    resect.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    resect.set_defaults(target="lasersim.envs.resect_command:resect_command")

    benchmark = commands.add_parser("benchmark", help="every (policy, lesion, seed) resection of a split, local or Ray")
    benchmark.add_argument("--split", default="test", help="test (the manifest) | train")
    benchmark.add_argument("--policy", action="append", required=True, help="a registered policy or "
                           "module.path:ClassName (repeatable)")
    benchmark.add_argument("--seeds", required=True, help="seeds per (policy, lesion), K")
    benchmark.add_argument("--randomize", default="off", help="domain randomisation: on | off (default)")
    benchmark.add_argument("--out", required=True, help="output folder")
    benchmark.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    benchmark.add_argument("--workers", help="parallel episodes (default: the CPU count)")
    benchmark.add_argument("--backend", default="local", help="local (process pool, default) | ray")
    benchmark.add_argument("--ray-address", help="a running Ray cluster (auto, ray://HOST:PORT); none: a local one")
    benchmark.add_argument("--lesions", nargs="+", metavar="NAME", help="only these lesions of the split")
    benchmark.add_argument("--count", help="only the first N lesions of the split")
    benchmark.add_argument("--budget-factor", help="pulse budget scale of the task (default 2; quick runs: less)")
    benchmark.set_defaults(target="lasersim.envs.benchmark_command:benchmark_command")

    lesions = commands.add_parser("lesions", help="draw the lesions of a split: a PNG each and a gallery")
    lesions.add_argument("--split", choices=["train", "test"], default="test")
    lesions.add_argument("--count", type=int, default=None, help="train lesions to draw (train split only)")
    lesions.add_argument("--seed", type=int, default=0, help="first train seed")
    lesions.add_argument("--out", required=True, help="output folder")
    lesions.set_defaults(target="lasersim.lesion_figures:run")

    soak = commands.add_parser("soak", help="step the gym env N times: speed, memory, NaN/inf counts")
    soak.add_argument("--steps", type=int, required=True)
    soak.add_argument("--arm", choices=["kinematic", "physics"], default="kinematic")
    soak.add_argument("--seed", default="0")
    soak.add_argument("--json", action="store_true", help="print one JSON object")
    soak.set_defaults(target="lasersim.envs.soak:run")
    return parser


def run_guarded(prog: str, call: Callable[[], int]) -> int:
    """Run ``call`` as the command ``prog`` and return its exit code, under the rules of the module docstring.

    A :class:`~lasersim.errors.LasersimError` becomes the line ``PROG: error: MESSAGE`` on stderr and
    exit code 2; SIGTERM, SIGHUP and SIGINT the line ``PROG: interrupted by SIGNAME`` and 128 + the
    signal's number. Once a signal has been received, any error ends the command with the signal's
    status: the signal's exception may come out wrapped (ctypes turns one raised while it converts a
    call's arguments, in the renderer's EGL calls for one, into a ``ctypes.ArgumentError``), and any
    other error is printed on the line before (``PROG: TYPE: MESSAGE (after the signal)``), never
    dropped. :func:`main` and the ``docs/*.py`` scripts run in it.
    """
    with signals_as_exceptions():
        try:
            try:
                code = call()
                raise_if_interrupted()  # a signal whose exception was lost on the way: its exit status, not 0
                return code
            except Exception as exc:
                signum = received_signal()
                if signum is None:  # no signal: the error itself
                    if isinstance(exc, LasersimError):
                        print(f"{prog}: error: {exc}", file=sys.stderr)
                        return 2
                    raise
                if not _wraps_interrupted(exc):
                    print(f"{prog}: {type(exc).__name__}: {exc} (after the signal)", file=sys.stderr)
                raise Interrupted(signum) from exc
        except (Interrupted, KeyboardInterrupt) as exc:  # also a first signal while an error above was reported
            interrupted = exc if isinstance(exc, Interrupted) else Interrupted(signal.SIGINT)
            print(f"{prog}: {interrupted}", file=sys.stderr)
            return interrupted.exit_code


def _wraps_interrupted(exc: Exception) -> bool:
    """Whether ``exc`` is ctypes' wrap of an :class:`Interrupted` raised while it converted an argument (ctypes
    keeps only the message: ``argument N: Interrupted: interrupted by SIGNAME``)."""
    return isinstance(exc, ctypes.ArgumentError) and f"{Interrupted.__name__}: " in str(exc)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``lasersim`` console script; returns the exit code."""
    args = build_parser().parse_args(argv)

    def call() -> int:
        if hasattr(args, "seed"):
            args.seed = as_seed(args.seed, "--seed")
        if hasattr(args, "handler"):
            return args.handler(args)
        return _call(args.target, args)

    return run_guarded(f"lasersim {args.command}", call)


if __name__ == "__main__":
    sys.exit(main())
