"""The benchmark's results in a fixed order, per-policy medians and IQRs, and the generated Markdown table.

:func:`sorted_results` puts task results in task order (policies as given, lesions in split order,
seeds ascending), whatever order a backend finished them in. :func:`summarize` gives, per policy
and per metric of :data:`~lasersim.envs.benchmark_tasks.EPISODE_KEYS`, over the episodes that ran
(failed ones are counted apart): the median, the quartiles q25 and q75 (linear interpolation,
``numpy.percentile``) and the IQR = q75 - q25. A critical failure is an episode that removed
critical tissue (``critical_mm3 > 0``). :func:`benchmark_table` is ``table.md``, the README's table.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from lasersim.envs.benchmark_tasks import EPISODE_KEYS, BenchmarkTask

TABLE_COLUMNS = (
    ("completeness", "median completeness", "{:.3f}"),
    ("residual_target_mm3", "median residual (mm^3)", "{:.2f}"),
    ("overcut_mm3", "median over-cut (mm^3)", "{:.2f}"),
    ("overcut_fraction", "median over-cut / target", "{:.3f}"),
    ("surface_rmse_mm", "median surface RMSE (mm)", "{:.3f}"),
    ("procedure_s", "median procedure (s)", "{:.0f}"),
    ("wall_s", "median wall (s per episode)", "{:.1f}"),
)
"""(metric, column title, format) of the table's median columns."""


def sorted_results(results: Sequence[dict], tasks: Sequence[BenchmarkTask]) -> list[dict]:
    """Return ``results`` in the order of ``tasks`` (matched by policy, lesion and seed)."""
    order = {(t.policy, t.lesion, t.seed): i for i, t in enumerate(tasks)}
    return sorted(results, key=lambda r: order[(r["policy"], r["lesion"], r["seed"])])


def summarize(episodes: Sequence[dict], policies: Sequence[str]) -> dict[str, dict]:
    """Per policy: episode, failure and critical-failure counts, and each metric's median, q25, q75, IQR."""
    summary = {}
    for policy in policies:
        mine = [e for e in episodes if e["policy"] == policy]
        ran = [e for e in mine if e["status"] == "ok"]
        metrics = {}
        for key in EPISODE_KEYS:
            values = np.array([e[key] for e in ran], dtype=np.float64)
            if len(values):
                q25, median, q75 = (float(v) for v in np.percentile(values, [25, 50, 75]))
                metrics[key] = {"median": median, "q25": q25, "q75": q75, "iqr": q75 - q25}
            else:
                metrics[key] = {"median": None, "q25": None, "q75": None, "iqr": None}
        summary[policy] = {
            "episodes": len(mine), "failed": len(mine) - len(ran),
            "critical_failures": sum(e["critical_mm3"] > 0.0 for e in ran), "metrics": metrics,
        }
    return summary


def _cell(value: float | None, form: str) -> str:
    return "-" if value is None else form.format(value)


def _plural(count: int, noun: str) -> str:
    return f"{count} {noun}{'s' * (count != 1)}"


def benchmark_table(summary: dict[str, dict], split: str, randomize: bool, seeds: int, lesions: int) -> str:
    """The Markdown table: a row per policy (medians, critical failures, median pulses); the condition in the title."""
    condition = "randomisation on" if randomize else "randomisation off (nominal model, exact registration)"
    runs = f"{_plural(lesions, 'lesion')} x {_plural(seeds, 'seed')} per policy"
    lines = [
        f"**Benchmark, {split} split, {condition}: {runs}**",
        "",
        "| policy | " + " | ".join(title for _, title, _ in TABLE_COLUMNS)
        + " | critical failures | median pulses | failed episodes |",
        "|---" * (len(TABLE_COLUMNS) + 4) + "|",
    ]
    for policy, row in summary.items():
        metrics = row["metrics"]
        cells = [_cell(metrics[key]["median"], form) for key, _, form in TABLE_COLUMNS]
        ran = row["episodes"] - row["failed"]
        cells += [f"{row['critical_failures']} / {ran}", _cell(metrics["n_pulses"]["median"], "{:g}"),
                  f"{row['failed']} / {row['episodes']}"]
        lines.append(f"| `{policy}` | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


__all__ = ["TABLE_COLUMNS", "benchmark_table", "sorted_results", "summarize"]
