"""The LP upper bound on perpendicular plans (planners/superposition_optimum.py) per lesion, next to ``resect``.

    python docs/superposition_bounds.py run OUT.jsonl test|train [FIRST LAST] [PITCH_MM] [STRIDE]  # one line per lesion
    python docs/superposition_bounds.py convergence OUT.jsonl LESION,LESION PITCH_MM,PITCH_MM STRIDE,STRIDE
    python docs/superposition_bounds.py table docs/superposition_bounds_test.jsonl docs/superposition_bounds_train.jsonl

Each lesion: the metric grid of ``lasersim/LaserResection-v0`` (``ResectionTarget.grid``, nominal,
0.1 mm columns), the bound at the over-cut budgets :data:`BUDGETS` (fractions of the target
volume), on every STRIDE-th column (default 2: 0.2 mm) and a centre lattice of PITCH_MM (default
0.4); on test lesions also at ``resect``'s own over-cut (seed 0 of docs/benchmark_test_randomize_off.json),
a baseline for it, not a tuning. ``table`` prints the per-lesion and per-family medians with
``resect``'s nominal completeness (median over the seeds).

``run`` and ``convergence`` append one JSON line per programme solved to OUT.jsonl, a log kept on
purpose: a programme takes seconds to many minutes (a bowl's), so an interrupted run keeps the
lesions it finished. Each line is appended whole or not at all (:func:`lasersim.json_lines.append_json_line`:
one ``O_APPEND`` write, synced), so the log only ever holds whole lines, also when runs share it.
``table`` prints its tables only once both logs are read. Bad arguments (an unknown lesion, a lesion
range outside the split, a pitch or stride that is not a number > 0 or an integer >= 1, a log that
does not end with a whole line, a malformed log row) end in one line on stderr and exit code 2,
before any programme is solved.
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from lasersim.cli import run_guarded
from lasersim.errors import ConfigError, DataFormatError
from lasersim.json_file import load_json
from lasersim.json_lines import append_json_line, check_log, read_json_lines
from lasersim.validation import as_count, as_positive, is_finite_number

BUDGETS = (0.0, 0.005, 0.01, 0.02, 0.05)
MIN_REACH = 1e-5
"""Columns of less reach (m) count as removed (the bound's ``credit``, reported per lesion)."""
BENCHMARK = Path(__file__).resolve().parent / "benchmark_test_randomize_off.json"
"""The test-split benchmark whose ``resect`` episodes the bounds stand beside."""
TRAIN_LESIONS = 30
"""Train lesions ``run`` covers by default (train_0 to train_29: those ``resect`` was tuned on)."""


def _resect(policy: str = "resect") -> dict[str, list[dict]]:
    """The benchmark's episodes of ``policy`` by lesion."""
    runs: dict[str, list[dict]] = {}
    for episode in load_json(BENCHMARK, "benchmark results")["episodes"]:
        if episode.get("policy") == policy:
            runs.setdefault(episode["lesion"], []).append(episode)
    return runs


def _lesions(split: str, first: int | None, last: int | None) -> list[tuple[str, str]]:
    """(name, family) of lesions FIRST..LAST-1 of ``split`` (default: the whole test split, train_0-29).

    Raises:
        ConfigError: FIRST, LAST given alone, or not 0 <= FIRST < LAST (<= the test split's size).
    """
    from lasersim.lesion_splits import read_manifest, train_generator

    manifest = read_manifest() if split == "test" else []
    if (first is None) != (last is None):
        raise ConfigError("FIRST and LAST go together")
    first, last = (0, len(manifest) if split == "test" else TRAIN_LESIONS) if first is None else (first, last)
    if not 0 <= first < last or (split == "test" and last > len(manifest)):
        size = f" <= {len(manifest)}" if split == "test" else ""
        raise ConfigError(f"lesions FIRST..LAST must have 0 <= FIRST < LAST{size}, got {first}..{last}")
    if split == "test":
        return [(e["name"], e["generator"]) for e in manifest[first:last]]
    return [(f"train_{s}", train_generator(s)) for s in range(first, last)]


def _grids(names: list[str]):
    """Yield (the nominal beam, the metric grid of the lesion placed on the nominal resection task) per name."""
    from lasersim.envs.resection_task import ResectionTask
    from lasersim.envs.surgery import LaserSurgery

    surgery = LaserSurgery(arm="none")
    task = ResectionTask(surgery, {"randomize": False}, split="train")
    try:
        for name in names:
            task.reset(0, name)
            yield surgery.beam, task.target.grid
    finally:
        surgery.close()


def run(out: str, split: str, first: int | None, last: int | None, pitch_mm: float, stride: int) -> None:
    """Bound each lesion of the range (:func:`_lesions`) at :data:`BUDGETS`; one JSON line each, appended to ``out``."""
    from lasersim.planners.superposition_optimum import grid_superposition_bounds

    lesions = _lesions(split, first, last)
    pitch_mm, stride = as_positive(pitch_mm, "PITCH_MM"), as_count(stride, "STRIDE")
    check_log(out)
    resect = _resect() if split == "test" else {}
    for (name, family), (beam, grid) in zip(lesions, _grids([name for name, _ in lesions])):
        seed0 = [e for e in resect.get(name, []) if e["seed"] == 0]
        budgets = BUDGETS + ((seed0[0]["overcut_fraction"],) if seed0 else ())
        start = time.perf_counter()
        bounds = grid_superposition_bounds(grid, beam, budgets=budgets, pitch=pitch_mm * 1e-3,
                                           stride=stride, min_reach=MIN_REACH)
        append_json_line(out, {
            "lesion": name, "family": family, "target_mm3": grid.target_mm3,
            "unreachable_target_mm3": grid.unreachable_target_mm3, "pitch_mm": pitch_mm, "stride": stride,
            "min_reach_m": MIN_REACH, "budgets": list(budgets), "completeness": [b.completeness for b in bounds],
            "overcut_fraction": [b.overcut_fraction for b in bounds], "credit": bounds[0].credit,
            "centres": [len(b.amplitudes) for b in bounds], "wall_s": time.perf_counter() - start})


def convergence(out: str, names: list[str], pitches_mm: list[float], strides: list[int]) -> None:
    """The bound at 1 % on lesions ``names`` (test names or ``train_S``) for each (pitch, stride): one JSON line each."""
    from lasersim.envs.resection_target import lesion_spec
    from lasersim.planners.superposition_optimum import grid_superposition_bounds

    for name in names:
        lesion_spec(name)
    pitches_mm = [as_positive(pitch, "PITCH_MM") for pitch in pitches_mm]
    strides = [as_count(stride, "STRIDE") for stride in strides]
    check_log(out)
    for name, (beam, grid) in zip(names, _grids(names)):
        for stride in strides:
            for pitch in pitches_mm:
                start = time.perf_counter()
                bound = grid_superposition_bounds(grid, beam, budgets=(0.01,), pitch=pitch * 1e-3,
                                                  stride=stride, min_reach=MIN_REACH)[0]
                append_json_line(out, {"lesion": name, "pitch_mm": pitch, "stride": stride,
                                       "completeness": bound.completeness, "size": bound.size,
                                       "wall_s": time.perf_counter() - start})


def _table(path: str, test: bool, resect: dict[str, list[dict]]) -> list[str]:
    """The markdown lines of one log's table (the test split's with ``resect`` beside the bound)."""
    rows = read_json_lines(path, "bounds log", schema={"lesion": "string", "family": "string", "completeness": "any"})
    for number, r in enumerate(rows, start=1):
        bounds = r["completeness"]
        if not isinstance(bounds, list) or not all(is_finite_number(c) for c in bounds):
            raise DataFormatError(f"bounds log {path} line {number}: completeness is not a list of numbers")
        if len(bounds) < len(BUDGETS) + test:
            raise DataFormatError(f"bounds log {path} line {number}: {len(r['completeness'])} bounds, "
                                  f"wanted {len(BUDGETS) + test}")
        if test and not any(e["seed"] == 0 for e in resect.get(r["lesion"], [])):
            raise DataFormatError(f"bounds log {path} line {number}: no resect episode of {r['lesion']!r}, "
                                  f"seed 0, in {BENCHMARK}")
    lines = [f"\n{'test' if test else 'train'} split ({len(rows)} lesions), bound (completeness) at over-cut budget:\n"]
    head = "| lesion | family | " + " | ".join(f"{100 * b:g} %" for b in BUDGETS)
    head += " | `resect` completeness (median of seeds) | its over-cut % (seed 0) | bound at that over-cut |" if test else " |"
    lines += [head, "|" + "---|" * (2 + len(BUDGETS) + (3 if test else 0))]
    for r in rows:
        line = f"| {r['lesion']} | {r['family']} | " + " | ".join(f"{c:.3f}" for c in r["completeness"][:len(BUDGETS)])
        if test:
            episodes = resect[r["lesion"]]
            seed0 = [e for e in episodes if e["seed"] == 0][0]
            line += (f" | {np.median([e['completeness'] for e in episodes]):.3f} | "
                     f"{100 * seed0['overcut_fraction']:.2f} | {r['completeness'][len(BUDGETS)]:.3f} |")
        else:
            line += " |"
        lines.append(line)
    medians = np.median([r["completeness"][:len(BUDGETS)] for r in rows], axis=0)
    lines.append("| **median** | | " + " | ".join(f"**{m:.3f}**" for m in medians) + (" | | | |" if test else " |"))
    lines.append(f"\nper family, median bound at 1 % "
                 + ("against `resect` (median of seeds, then of lesions):" if test else ":"))
    for family in sorted({r["family"] for r in rows}):
        chosen = [r for r in rows if r["family"] == family]
        bound = np.median([r["completeness"][BUDGETS.index(0.01)] for r in chosen])
        text = f"- {family} ({len(chosen)}): bound {bound:.3f}"
        if test:
            done = np.median([np.median([e["completeness"] for e in resect[r["lesion"]]]) for r in chosen])
            at_own = np.median([r["completeness"][len(BUDGETS)] for r in chosen])
            text += f", `resect` {done:.3f} (gap {bound - done:.3f}); bound at resect's own over-cut {at_own:.3f}"
        lines.append(text)
    return lines


def table(test_path: str, train_path: str) -> None:
    """Print both logs' tables (the test log's with ``resect`` beside it), once both are read."""
    resect = _resect()
    lines = _table(test_path, True, resect) + _table(train_path, False, resect)
    print("\n".join(lines))


def _listed(convert):
    """An argparse type: a comma-separated list of ``convert``'s values."""
    def parse(text: str) -> list:
        try:
            return [convert(item) for item in text.split(",")]
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a comma-separated list of {convert.__name__}s: {text!r}") from None
    return parse


def main(argv: list[str] | None = None) -> int:
    """The command line of the module docstring; returns the exit code."""
    parser = argparse.ArgumentParser(prog="superposition_bounds.py", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    bound = commands.add_parser("run", help="the bound per lesion of a split")
    bound.add_argument("out", metavar="OUT.jsonl")
    bound.add_argument("split", choices=("test", "train"))
    bound.add_argument("first", metavar="FIRST", type=int, nargs="?")
    bound.add_argument("last", metavar="LAST", type=int, nargs="?")
    bound.add_argument("pitch", metavar="PITCH_MM", type=float, nargs="?", default=0.4)
    bound.add_argument("stride", metavar="STRIDE", type=int, nargs="?", default=2)
    bound.set_defaults(call=lambda a: run(a.out, a.split, a.first, a.last, a.pitch, a.stride))
    steps = commands.add_parser("convergence", help="the bound at 1 % against pitch and stride")
    steps.add_argument("out", metavar="OUT.jsonl")
    steps.add_argument("names", metavar="LESION,LESION", type=_listed(str))
    steps.add_argument("pitches", metavar="PITCH_MM,PITCH_MM", type=_listed(float))
    steps.add_argument("strides", metavar="STRIDE,STRIDE", type=_listed(int))
    steps.set_defaults(call=lambda a: convergence(a.out, a.names, a.pitches, a.strides))
    tables = commands.add_parser("table", help="print the markdown tables of a test and a train log")
    tables.add_argument("test", metavar="TEST.jsonl")
    tables.add_argument("train", metavar="TRAIN.jsonl")
    tables.set_defaults(call=lambda a: table(a.test, a.train))
    args = parser.parse_args(argv)
    return run_guarded(f"{parser.prog} {args.command}", lambda: args.call(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
