"""``lasersim experiment test1|test2|test3|all --out DIR [--seed N] [--json]``: the paper's Tests 1-3.

Each test writes ``DIR/<test>/results.json`` and its PNG figures. Everything is
first written to a staging folder next to ``DIR``, which replaces ``DIR`` whole only
when every requested test has finished (:func:`lasersim.output_folder.staged_output_folder`):
``DIR`` holds one run, and a failure or a termination signal leaves it untouched.
With ``--json`` each test prints one JSON object (one line); otherwise a short
summary. Results are deterministic under ``--seed`` (wall times aside). Test 1 reports the
paper's setup first and the horizontal-steering ablation under ``ablation_horizontal``; the
protocol's values are labelled the paper's or this project's (:mod:`lasersim.planners.protocol`).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from lasersim.output_folder import staged_output_folder
from lasersim.planners.experiment_test1 import run_test1
from lasersim.planners.experiment_test2 import run_test2
from lasersim.planners.experiment_test3 import run_test3
from lasersim.planners.protocol import project_protocol

TESTS = {"test1": run_test1, "test2": run_test2, "test3": run_test3}


def run_experiments(names: list[str], out: str, seed: int = 0) -> dict[str, dict]:
    """Run the named tests, write their folders under ``out``; return each test's summary."""
    protocol = project_protocol(seed)
    summaries = {}
    with staged_output_folder(out, outputs=TESTS) as staging:
        for name in names:
            begin = time.perf_counter()
            summary, results, figures = TESTS[name](protocol)
            summary["wall_s"] = time.perf_counter() - begin
            (staging / name).mkdir()
            document = {**results, "wall_s": summary["wall_s"], "protocol": protocol.to_json()}
            (staging / name / "results.json").write_text(json.dumps(document, indent=1), encoding="utf-8")
            for figure_name, figure in figures.items():
                figure.savefig(staging / name / f"{figure_name}.png", dpi=110)
            summaries[name] = summary
    return summaries


def run(args: argparse.Namespace) -> int:
    """CLI entry point."""
    names = list(TESTS) if args.test == "all" else [args.test]
    summaries = run_experiments(names, args.out, args.seed)
    for name, summary in summaries.items():
        if args.json:
            print(json.dumps(summary))
        else:
            print(f"{name} ({summary['wall_s']:.1f} s) -> {Path(args.out) / name}")
            for key, value in summary.items():
                if key not in ("test", "wall_s"):
                    print(f"  {key}: {json.dumps(value) if isinstance(value, dict) else value}")
    return 0
