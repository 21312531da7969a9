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
"""

import json
import sys
import time

import numpy as np

BUDGETS = (0.0, 0.005, 0.01, 0.02, 0.05)
MIN_REACH = 1e-5
"""Columns of less reach (m) count as removed (the bound's ``credit``, reported per lesion)."""
BENCHMARK = "docs/benchmark_test_randomize_off.json"


def _resect(policy: str = "resect") -> dict[str, list[dict]]:
    data = json.load(open(BENCHMARK, encoding="utf-8"))
    runs: dict[str, list[dict]] = {}
    for episode in data["episodes"]:
        if episode.get("policy") == policy:
            runs.setdefault(episode["lesion"], []).append(episode)
    return runs


def _lesions(split: str, first: int, last: int):
    from lasersim.lesion_splits import SPLIT_GENERATORS, TRAIN_STREAM, read_manifest, train_config

    if split == "test":
        return [(e["name"], e["generator"], e["lesion"]) for e in read_manifest()][first:last]
    return [(f"train_{s}", SPLIT_GENERATORS[int(np.random.default_rng([TRAIN_STREAM, s]).integers(
        len(SPLIT_GENERATORS)))], train_config(s)) for s in range(first, last)]


def run(out: str, split: str, first: int, last: int, pitch_mm: float, stride: int) -> None:
    from lasersim.envs.resection_task import ResectionTask
    from lasersim.envs.surgery import LaserSurgery
    from lasersim.planners.superposition_optimum import grid_superposition_bounds

    surgery = LaserSurgery(arm="none")
    task = ResectionTask(surgery, {"randomize": False}, split="train")
    resect = _resect() if split == "test" else {}
    with open(out, "a", encoding="utf-8") as stream:
        for name, family, config in _lesions(split, first, last):
            grid = task._place(name, config).grid
            seed0 = [e for e in resect.get(name, []) if e["seed"] == 0]
            budgets = BUDGETS + ((seed0[0]["overcut_fraction"],) if seed0 else ())
            start = time.perf_counter()
            bounds = grid_superposition_bounds(grid, surgery.beam, budgets=budgets, pitch=pitch_mm * 1e-3,
                                               stride=stride, min_reach=MIN_REACH)
            row = {"lesion": name, "family": family, "target_mm3": grid.target_mm3,
                   "unreachable_target_mm3": grid.unreachable_target_mm3, "pitch_mm": pitch_mm, "stride": stride, "min_reach_m": MIN_REACH,
                   "budgets": list(budgets), "completeness": [b.completeness for b in bounds],
                   "overcut_fraction": [b.overcut_fraction for b in bounds], "credit": bounds[0].credit,
                   "centres": [len(b.amplitudes) for b in bounds], "wall_s": time.perf_counter() - start}
            stream.write(json.dumps(row) + "\n")
            stream.flush()


def convergence(out: str, names: list[str], pitches_mm: list[float], strides: list[int]) -> None:
    """The bound at 1 % on lesions ``names`` (test names or ``train_S``) for each (pitch, stride): one JSON line each."""
    from lasersim.envs.resection_task import ResectionTask
    from lasersim.envs.surgery import LaserSurgery
    from lasersim.lesion_splits import read_manifest, train_config
    from lasersim.planners.superposition_optimum import grid_superposition_bounds

    surgery = LaserSurgery(arm="none")
    task = ResectionTask(surgery, {"randomize": False}, split="test")
    configs = {e["name"]: e["lesion"] for e in read_manifest()}
    configs.update({name: train_config(int(name[6:])) for name in names if name.startswith("train_")})
    with open(out, "a", encoding="utf-8") as stream:
        for name in names:
            grid = task._place(name, configs[name]).grid
            for stride in strides:
                for pitch in pitches_mm:
                    start = time.perf_counter()
                    bound = grid_superposition_bounds(grid, surgery.beam, budgets=(0.01,), pitch=pitch * 1e-3,
                                                      stride=stride, min_reach=MIN_REACH)[0]
                    stream.write(json.dumps({"lesion": name, "pitch_mm": pitch, "stride": stride,
                                             "completeness": bound.completeness, "size": bound.size,
                                             "wall_s": time.perf_counter() - start}) + "\n")
                    stream.flush()


def table(test_path: str, train_path: str) -> None:
    resect = _resect()
    for path in (test_path, train_path):
        rows = [json.loads(line) for line in open(path, encoding="utf-8")]
        test = "test" in path
        print(f"\n{'test' if test else 'train'} split ({len(rows)} lesions), bound (completeness) at over-cut budget:\n")
        head = "| lesion | family | " + " | ".join(f"{100 * b:g} %" for b in BUDGETS)
        head += " | `resect` completeness (median of seeds) | its over-cut % (seed 0) | bound at that over-cut |" if test else " |"
        print(head)
        print("|" + "---|" * (2 + len(BUDGETS) + (3 if test else 0)))
        for r in rows:
            line = f"| {r['lesion']} | {r['family']} | " + " | ".join(f"{c:.3f}" for c in r["completeness"][:len(BUDGETS)])
            if test:
                episodes = resect.get(r["lesion"], [])
                seed0 = [e for e in episodes if e["seed"] == 0][0]
                line += (f" | {np.median([e['completeness'] for e in episodes]):.3f} | "
                         f"{100 * seed0['overcut_fraction']:.2f} | {r['completeness'][len(BUDGETS)]:.3f} |")
            else:
                line += " |"
            print(line)
        medians = np.median([r["completeness"][:len(BUDGETS)] for r in rows], axis=0)
        print("| **median** | | " + " | ".join(f"**{m:.3f}**" for m in medians) + (" | | | |" if test else " |"))
        print(f"\nper family, median bound at 1 % " + ("against `resect` (median of seeds, then of lesions):" if test else ":"))
        for family in sorted({r["family"] for r in rows}):
            chosen = [r for r in rows if r["family"] == family]
            bound = np.median([r["completeness"][BUDGETS.index(0.01)] for r in chosen])
            text = f"- {family} ({len(chosen)}): bound {bound:.3f}"
            if test:
                done = np.median([np.median([e["completeness"] for e in resect[r["lesion"]]]) for r in chosen])
                at_own = np.median([r["completeness"][len(BUDGETS)] for r in chosen])
                text += f", `resect` {done:.3f} (gap {bound - done:.3f}); bound at resect's own over-cut {at_own:.3f}"
            print(text)


if __name__ == "__main__":
    command, args = sys.argv[1], sys.argv[2:]
    if command == "run":
        first, last = (int(args[2]), int(args[3])) if len(args) > 3 else (0, 30 if args[1] == "train" else 24)
        pitch = float(args[4]) if len(args) > 4 else 0.4
        stride = int(args[5]) if len(args) > 5 else 2
        run(args[0], args[1], first, last, pitch, stride)
    elif command == "convergence":  # OUT.jsonl LESION,LESION PITCH_MM,PITCH_MM STRIDE,STRIDE
        convergence(args[0], args[1].split(","), [float(p) for p in args[2].split(",")],
                    [int(k) for k in args[3].split(",")])
    elif command == "table":
        table(*args)
    else:
        raise SystemExit(__doc__)
