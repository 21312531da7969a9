"""``lasersim benchmark``: every (policy, lesion, seed) episode of a lesion split, locally or on Ray, written whole.

``lasersim benchmark --split test|train --policy P [--policy Q ...] --seeds K [--randomize on|off]
--out DIR [--json] [--workers N] [--backend local|ray] [--ray-address ADDR] [--lesions NAME ... |
--count N] [--budget-factor F]`` validates everything first (a bad value is one line and exit code 2,
nothing written), runs the tasks of :mod:`lasersim.envs.benchmark_tasks` on a backend of
:mod:`lasersim.envs.benchmark_backends` with a progress bar (on a terminal), and writes into DIR,
whole or not at all (:func:`lasersim.output_folder.staged_output_folder`):

- ``results.json``: the run's settings, every episode (policy, lesion, seed index, episode seed,
  status, the metrics of :data:`~lasersim.envs.benchmark_tasks.EPISODE_KEYS` or the error's type
  and message), sorted in task order, and per policy the counts and each metric's median, q25,
  q75 and IQR (:func:`~lasersim.envs.benchmark_summary.summarize`);
- ``table.md``: :func:`~lasersim.envs.benchmark_summary.benchmark_table`;
- ``completeness_overcut.png`` and ``sections.png``: :mod:`lasersim.envs.benchmark_figures`.

Everything but the timings (``wall_s``) is the same for any backend and worker count. The exit
code is 1 when an episode failed (its error is in results.json, the others are all there), else 0.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from lasersim.envs.benchmark_backends import BACKENDS, run_tasks
from lasersim.envs.benchmark_figures import plot_sections, plot_tradeoff
from lasersim.envs.benchmark_summary import benchmark_table, sorted_results, summarize
from lasersim.envs.benchmark_tasks import benchmark_tasks
from lasersim.envs.resection_config import resection_config
from lasersim.errors import ConfigError
from lasersim.lesion_splits import SPLIT_GENERATORS, SPLITS, read_manifest
from lasersim.output_folder import staged_output_folder
from lasersim.policy_registry import make_policy

OUTPUTS = ("results.json", "table.md", "completeness_overcut.png", "sections.png")
"""The files ``lasersim benchmark`` writes into ``--out``."""
MAX_SEEDS = 1000
"""Largest ``--seeds``."""
MAX_WORKERS = 1024
"""Largest ``--workers``."""
MAX_TASKS = 100_000
"""Largest number of episodes of one run (policies x lesions x seeds)."""
MAX_BUDGET_FACTOR = 100.0
"""Largest ``--budget-factor`` (the default budget is 2 x the pulses a lesion needs)."""
TRAIN_LESIONS = len(SPLIT_GENERATORS)
"""Train lesions of a run that names none (``train_0`` ...): one per generator on average."""


def _integer(value, name: str, low: int, high: int) -> int:
    """``value`` (decimal text or int) as an int in [low, high], else a ConfigError naming ``name``."""
    text = str(value).strip()
    if not (text.isascii() and text.isdigit()) or len(text) > 12 or not low <= int(text) <= high:
        raise ConfigError(f"{name} must be an integer in [{low}, {high}], got {value!r}")
    return int(text)


def split_lesion_names(split: str, names, count) -> list[str]:
    """The lesions of a run: ``names`` (each of the split), the first ``count`` of the split, or the whole split.

    The test split is its manifest (24 lesions); the train split is ``train_SEED`` for any seed,
    ``train_0`` ... ``train_{N-1}`` for a count N (default :data:`TRAIN_LESIONS`).

    Raises:
        ConfigError: an unknown split, a lesion not of the split, a repeated lesion, both or a bad count.
    """
    if split not in SPLITS:
        raise ConfigError(f"--split must be one of {', '.join(SPLITS)}, got {split!r}")
    if names and count is not None:
        raise ConfigError("give --lesions or --count, not both")
    manifest = [entry["name"] for entry in read_manifest()] if split == "test" else None
    if names:
        for name in names:
            known = name in manifest if manifest is not None else (
                name.startswith("train_") and name[6:].isascii() and name[6:].isdigit())
            if not known:
                raise ConfigError(f"--lesions: {name!r} is not a lesion of the {split} split ("
                                  + (f"{', '.join(manifest)})" if manifest is not None else "train_SEED)"))
        if len(set(names)) < len(names):
            raise ConfigError(f"--lesions names a lesion twice: {' '.join(names)}")
        return list(names)
    size = len(manifest) if manifest is not None else MAX_TASKS
    n = None if count is None else _integer(count, "--count", 1, size)
    if manifest is not None:
        return manifest[:n]
    return [f"train_{s}" for s in range(n or TRAIN_LESIONS)]


def _budget_factor(value) -> float:
    """``--budget-factor`` as a float in (0, :data:`MAX_BUDGET_FACTOR`], checked as the task's option too."""
    try:
        factor = float(value)
    except ValueError:
        factor = float("nan")
    if not 0.0 < factor <= MAX_BUDGET_FACTOR:
        raise ConfigError(f"--budget-factor must be a number in (0, {MAX_BUDGET_FACTOR}], got {value!r}")
    return resection_config({"budget_factor": factor}).budget_factor


def _settings(args: argparse.Namespace) -> dict:
    """The run's validated settings (ConfigError / ParameterError naming the option otherwise)."""
    if args.backend not in BACKENDS:
        raise ConfigError(f"--backend must be one of {', '.join(BACKENDS)}, got {args.backend!r}")
    if args.ray_address is not None and args.backend != "ray":
        raise ConfigError("--ray-address is for --backend ray")
    if args.randomize not in ("on", "off"):
        raise ConfigError(f"--randomize must be on or off, got {args.randomize!r}")
    if len(set(args.policy)) < len(args.policy):
        raise ConfigError(f"--policy names a policy twice: {' '.join(args.policy)}")
    for spec in args.policy:
        make_policy(spec)  # an unknown name or an unimportable class fails here, before any work
    seeds = _integer(args.seeds, "--seeds", 1, MAX_SEEDS)
    workers = _integer((os.cpu_count() or 1) if args.workers is None else args.workers, "--workers", 1, MAX_WORKERS)
    lesions = split_lesion_names(args.split, args.lesions, args.count)
    budget_factor = None if args.budget_factor is None else _budget_factor(args.budget_factor)
    if len(args.policy) * len(lesions) * seeds > MAX_TASKS:
        raise ConfigError(f"{len(args.policy)} policies x {len(lesions)} lesions x {seeds} seeds is more than "
                          f"{MAX_TASKS} episodes")
    return {"split": args.split, "randomize": args.randomize == "on", "policies": list(args.policy),
            "lesions": lesions, "seeds": seeds, "budget_factor": budget_factor, "backend": args.backend,
            "workers": workers, "ray_address": args.ray_address}


def benchmark_command(args: argparse.Namespace) -> int:
    """The ``lasersim benchmark`` command (arguments in :mod:`lasersim.cli`); returns the exit code."""
    from tqdm import tqdm

    settings = _settings(args)
    policies, lesions = settings["policies"], settings["lesions"]
    tasks = benchmark_tasks(policies, lesions, settings["seeds"], settings["split"], settings["randomize"],
                            settings["budget_factor"])
    out = Path(args.out)
    with staged_output_folder(out, OUTPUTS) as staging:
        start = time.perf_counter()
        with tqdm(total=len(tasks), desc="benchmark", unit="episode", file=sys.stderr,
                  disable=not sys.stderr.isatty(), leave=False) as bar:
            results = sorted_results(run_tasks(tasks, settings["backend"], settings["workers"],
                                               settings["ray_address"], on_result=lambda: bar.update(1)), tasks)
        wall = time.perf_counter() - start
        sections = {(r["policy"], r["lesion"]): r.get("section") for r in results if r["seed"] == 0}
        episodes = [{key: value for key, value in r.items() if key != "section"} for r in results]
        summary = summarize(episodes, policies)
        document = {**settings, "wall_s": wall, "episodes": episodes, "summary": summary}
        (staging / "results.json").write_text(json.dumps(document, indent=1, allow_nan=False) + "\n",
                                              encoding="utf-8")
        table = benchmark_table(summary, settings["split"], settings["randomize"], settings["seeds"], len(lesions))
        (staging / "table.md").write_text(table, encoding="utf-8")
        plot_tradeoff(staging / "completeness_overcut.png", episodes, policies, lesions)
        plot_sections(staging / "sections.png", sections, policies, lesions)
    failed = [e for e in episodes if e["status"] != "ok"]
    if args.json:
        print(json.dumps({"out": str(out), "wall_s": wall, "failed": len(failed), "summary": summary}))
    else:
        print(table + f"\n{len(episodes)} episodes in {wall:.1f} s ({settings['backend']}) -> {out}")
    for episode in failed:
        print(f"lasersim benchmark: episode {episode['policy']} / {episode['lesion']} / seed {episode['seed']} "
              f"failed: {episode['error']['type']}: {episode['error']['message']}", file=sys.stderr)
    return 1 if failed else 0
