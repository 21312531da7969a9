"""Timing and reporting helpers shared by every ``lasersim bench ...`` command.

A benchmark times a callable with :func:`best_of` (the minimum over repeats is
the least noisy estimate of the cost on a shared machine) and prints its figures
with :func:`print_report`: one JSON object with ``--json``, an aligned table
otherwise. Keys carry their unit (``ablate_jacobian_points_per_s``,
``plan_ms_median``) so both outputs read the same.

Example::

    from lasersim.benchmarking import best_of, print_report

    seconds = best_of(lambda: beam.ablate(points, center, v), repeats=5)
    print_report("model", {"n_points": len(points), "ablate_points_per_s": len(points) / seconds},
                 as_json=args.json)
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping

from lasersim.errors import ParameterError

Figure = float | int | str | bool | list | None


def best_of(fn: Callable[[], object], repeats: int = 5, warmup: int = 1) -> float:
    """Return the minimum wall time of ``fn()`` in seconds over ``repeats`` calls.

    Args:
        fn: the work to time, called with no arguments; its result is discarded.
        repeats: number of timed calls, >= 1.
        warmup: untimed calls made first (caches, lazy imports, allocator), >= 0.

    Raises:
        ParameterError: ``repeats < 1`` or ``warmup < 0``.
    """
    if repeats < 1 or warmup < 0:
        raise ParameterError(f"need repeats >= 1 and warmup >= 0, got {repeats} and {warmup}")
    for _ in range(warmup):
        fn()
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def format_figure(value: Figure) -> str:
    """Return ``value`` for a table cell: floats to 4 significant digits, large ones as grouped integers."""
    if isinstance(value, float):
        if math.isfinite(value) and abs(value) >= 1e4:
            return f"{value:,.0f}"
        return f"{value:.4g}"
    return str(value)


def print_report(name: str, figures: Mapping[str, Figure], as_json: bool = False) -> None:
    """Print a benchmark's figures to stdout.

    Args:
        name: benchmark name, e.g. ``"model"``; the JSON object's ``"benchmark"`` key
            and the table's title.
        figures: ordered ``key -> number or string``; keys name their unit.
        as_json: print one JSON object ``{"benchmark": name, **figures}`` on one line
            instead of the two-column table.
    """
    if as_json:
        print(json.dumps({"benchmark": name, **figures}))
        return
    width = max((len(key) for key in figures), default=0)
    print(f"lasersim bench {name}")
    for key, value in figures.items():
        print(f"  {key:<{width}}  {format_figure(value)}")
