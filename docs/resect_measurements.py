"""Issue 12's comparison of the resection policies on named lesions (the README's resect table).

    python docs/resect_measurements.py run OUT.jsonl LESION [LESION ...]   # appends one JSON line per episode
    python docs/resect_measurements.py table OUT.jsonl                     # prints the markdown table
    python docs/resect_measurements.py figure OUT.jsonl docs/resect_margin_tradeoff.png  # the margin trade-off
    python docs/resect_measurements.py train OUT.jsonl SETTINGS_JSON FIRST LAST [randomised] [open]  # a tuning sweep

``train``: ``resect`` (with ``open``: ``resect_open``) with the ResectSettings fields of SETTINGS_JSON (e.g. ``'{"overcut_budget": 0.01}'``,
SI units) on train lesions FIRST..LAST-1, seed 0, ``arm="none"``, nominal (or randomised); the tuning
sweeps of the README's resect section (train split only).

Each episode: ``lasersim.envs.resect_command.run_resection`` on ``arm="none"``, seed 0, randomisation off
and on, policies resect, resect_open, raster_perpendicular, raster_planner (and, randomised, both resect
policies at the safety margins :data:`MARGINS_MM`); the planning time per pulse is the policy's ``act``
wall time. The figure: median completeness against median over-cut over the lesions, randomised, per margin.

``run`` and ``train`` append one JSON line per episode to OUT.jsonl, a log kept on purpose: a sweep
runs for minutes to hours, and an interrupted one keeps the episodes it finished. Each line is appended
whole or not at all (:func:`lasersim.json_lines.append_json_line`: one ``O_APPEND`` write, synced),
so the log only ever holds whole lines, also when runs share it. ``table`` prints once the whole log is read;
``figure`` writes the PNG whole or not at all (:func:`lasersim.output_folder.staged_file`). Bad
arguments (an unknown lesion, SETTINGS_JSON not a JSON object of ResectSettings fields, an empty or
negative lesion range, a log that does not end with a whole line or holds a malformed row, a figure
not named .png) end in one line on stderr and exit code 2, before any episode.
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from lasersim.cli import run_guarded
from lasersim.errors import ConfigError, DataFormatError
from lasersim.json_file import parse_json
from lasersim.json_lines import append_json_line, check_log, read_json_lines
from lasersim.output_folder import staged_file
from lasersim.planners.resection_planner import ResectSettings

POLICIES = ("resect", "resect_open", "raster_perpendicular", "raster_planner")
MARGINS_MM = ("0.05", "0.1", "0.2")
"""Safety margins of the randomised margin sweep, mm (the default, 0, is the plain policy)."""
RANDOMISED_ONLY = tuple(f"{name}:{m}" for m in MARGINS_MM for name in ("resect", "resect_open"))
KEYS = ("completeness", "overcut_mm3", "overcut_fraction", "surface_rmse_mm", "critical_mm3", "n_pulses")


ROW_SCHEMA = {"lesion": "string", "policy": "string", "randomized": "bool", **{key: "number" for key in KEYS},
              "plan_ms_median": "number"}
"""The fields every row of a log holds, and their kinds (``table`` reads them; ``figure`` also ``spec``)."""


def run(out: str, lesions: list[str]) -> None:
    """Every policy of the module docstring on each of ``lesions``, nominal and randomised; a line per episode."""
    from lasersim.envs.resection_target import lesion_spec
    from lasersim.envs.resection_task import ResectionTask
    from lasersim.envs.surgery import LaserSurgery
    from lasersim.policy_registry import make_policy

    for lesion in lesions:
        lesion_spec(lesion)
    check_log(out)
    surgery = LaserSurgery(arm="none")
    tasks = {flag: ResectionTask(surgery, {"randomize": flag}, split="test") for flag in (False, True)}
    for lesion in lesions:
        for flag in (False, True):
            for spec in POLICIES + (RANDOMISED_ONLY if flag else ()):
                summary = _timed_episode(tasks[flag], make_policy(spec), lesion)
                append_json_line(out, {**summary, "spec": spec})


def _timed_episode(task, policy, lesion) -> dict:
    """One episode's summary (seed 0) with the median wall time of the policy's ``act``, ms."""
    from lasersim.envs.resect_command import run_resection

    times, act = [], policy.act

    def timed(view):
        start = time.perf_counter()
        command = act(view)
        times.append(time.perf_counter() - start)
        return command

    policy.act = timed
    summary, _ = run_resection(task, policy, 0, lesion)
    return {**summary, "plan_ms_median": 1e3 * float(np.median(times))}


def train(out: str, settings: str, first: int, last: int, randomised: bool, blind: bool = False) -> None:
    """``resect`` (``blind``: ``resect_open``) with the settings of JSON text ``settings`` on train_FIRST..LAST-1."""
    from lasersim.envs.resection_task import ResectionTask
    from lasersim.envs.surgery import LaserSurgery
    from lasersim.planners.resect_policy import ResectOpenPolicy, ResectPolicy

    values = parse_json(settings, "SETTINGS_JSON")
    ResectSettings.from_mapping(values)
    if not 0 <= first < last:
        raise ConfigError(f"train lesions FIRST..LAST must have 0 <= FIRST < LAST, got {first}..{last}")
    check_log(out)
    task = ResectionTask(LaserSurgery(arm="none"), {"randomize": randomised}, split="train")
    policy = ResectOpenPolicy if blind else ResectPolicy
    for seed in range(first, last):
        summary = _timed_episode(task, policy(**values), f"train_{seed}")
        append_json_line(out, {**summary, "spec": policy.name, "settings": values})


def _train(args: argparse.Namespace) -> None:
    unknown = set(args.flags) - {"randomised", "open"}
    if unknown:
        raise ConfigError(f"train takes the words randomised and open after LAST, got {sorted(unknown)[0]!r}")
    train(args.out, args.settings, args.first, args.last, "randomised" in args.flags, "open" in args.flags)


def table(path: str) -> None:
    """Print the markdown table of the log ``path``, once it is read whole."""
    rows = read_json_lines(path, schema=ROW_SCHEMA)
    lines = ["| lesion | randomised | policy | completeness | over-cut mm^3 | over-cut / target | surface RMSE mm "
             "| critical mm^3 | pulses | plan ms/pulse (median) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['lesion']} | {'on' if r['randomized'] else 'off'} | {r.get('spec', r['policy'])} "
                     f"| {r['completeness']:.3f} | {r['overcut_mm3']:.2f} | {r['overcut_fraction']:.4f} "
                     f"| {r['surface_rmse_mm']:.3f} | {r['critical_mm3']:.4f} | {r['n_pulses']} "
                     f"| {r['plan_ms_median']:.1f} |")
    print("\n".join(lines))


def figure(path: str, out: str) -> None:
    """The margin trade-off of the log ``path``'s randomised rows, written to the PNG ``out`` whole or not at all."""
    if Path(out).suffix.lower() != ".png":
        raise ConfigError(f"the figure is a PNG: its name must end with .png, got {out}")
    rows = [r for r in read_json_lines(path, schema={**ROW_SCHEMA, "spec": "string"}) if r["randomized"]]
    if not rows:
        raise DataFormatError(f"log {path} holds no randomised rows to plot")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for name, colour in (("resect", "C0"), ("resect_open", "C1")):
        points = []
        for margin in ("0", *MARGINS_MM):
            spec = name if margin == "0" else f"{name}:{margin}"
            chosen = [r for r in rows if r["spec"] == spec]
            if not chosen:
                continue
            over = [100 * r["overcut_fraction"] for r in chosen]
            done = [r["completeness"] for r in chosen]
            ax.scatter(over, done, s=10, color=colour, alpha=0.25)
            points.append((float(np.median(over)), float(np.median(done)), margin))
        ax.plot([p[0] for p in points], [p[1] for p in points], "o-", color=colour, label=f"{name} (median)")
        for x, y, margin in points:
            ax.annotate(f"{margin} mm", (x, y), textcoords="offset points", xytext=(4, 4), fontsize=8, color=colour)
    ax.set_xscale("symlog", linthresh=1.0)
    ax.set_xlabel("over-cut, % of the target volume")
    ax.set_ylabel("completeness")
    ax.set_title(f"randomised, safety margin varied ({len({r['lesion'] for r in rows})} test lesions, seed 0)")
    ax.legend()
    fig.tight_layout()
    try:
        with staged_file(out, binary=True) as handle:
            fig.savefig(handle, format="png", dpi=110)
    except OSError as exc:
        raise ConfigError(f"cannot write the figure {out}: {exc.strerror}") from None
    finally:
        plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """The command line of the module docstring; returns the exit code."""
    parser = argparse.ArgumentParser(prog="resect_measurements.py", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    episodes = commands.add_parser("run", help="every policy on named lesions, nominal and randomised")
    episodes.add_argument("out", metavar="OUT.jsonl")
    episodes.add_argument("lesions", metavar="LESION", nargs="+")
    episodes.set_defaults(call=lambda a: run(a.out, a.lesions))
    rows = commands.add_parser("table", help="print the markdown table of a log")
    rows.add_argument("out", metavar="OUT.jsonl")
    rows.set_defaults(call=lambda a: table(a.out))
    plot = commands.add_parser("figure", help="the margin trade-off of a log's randomised rows")
    plot.add_argument("out", metavar="OUT.jsonl")
    plot.add_argument("png", metavar="FIGURE.png")
    plot.set_defaults(call=lambda a: figure(a.out, a.png))
    sweep = commands.add_parser("train", help="a tuning sweep of resect on train lesions")
    sweep.add_argument("out", metavar="OUT.jsonl")
    sweep.add_argument("settings", metavar="SETTINGS_JSON")
    sweep.add_argument("first", metavar="FIRST", type=int)
    sweep.add_argument("last", metavar="LAST", type=int)
    sweep.add_argument("flags", nargs="*", metavar="randomised|open")
    sweep.set_defaults(call=_train)
    args = parser.parse_args(argv)
    return run_guarded(f"{parser.prog} {args.command}", lambda: args.call(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
