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
"""

import json
import sys
import time

import numpy as np

POLICIES = ("resect", "resect_open", "raster_perpendicular", "raster_planner")
MARGINS_MM = ("0.05", "0.1", "0.2")
"""Safety margins of the randomised margin sweep, mm (the default, 0, is the plain policy)."""
RANDOMISED_ONLY = tuple(f"{name}:{m}" for m in MARGINS_MM for name in ("resect", "resect_open"))
KEYS = ("completeness", "overcut_mm3", "overcut_fraction", "surface_rmse_mm", "critical_mm3", "n_pulses")


def run(out: str, lesions: list[str]) -> None:
    from lasersim.envs.resection_task import ResectionTask
    from lasersim.envs.surgery import LaserSurgery
    from lasersim.policy_registry import make_policy

    surgery = LaserSurgery(arm="none")
    tasks = {flag: ResectionTask(surgery, {"randomize": flag}, split="test") for flag in (False, True)}
    with open(out, "a", encoding="utf-8") as stream:
        for lesion in lesions:
            for flag in (False, True):
                for spec in POLICIES + (RANDOMISED_ONLY if flag else ()):
                    summary = _timed_episode(tasks[flag], make_policy(spec), lesion)
                    summary.update(spec=spec)
                    stream.write(json.dumps(summary) + "\n")
                    stream.flush()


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
    from lasersim.envs.resection_task import ResectionTask
    from lasersim.envs.surgery import LaserSurgery
    from lasersim.planners.resect_policy import ResectOpenPolicy, ResectPolicy

    task = ResectionTask(LaserSurgery(arm="none"), {"randomize": randomised}, split="train")
    policy = ResectOpenPolicy if blind else ResectPolicy
    with open(out, "a", encoding="utf-8") as stream:
        for seed in range(first, last):
            summary = _timed_episode(task, policy(**json.loads(settings)), f"train_{seed}")
            summary.update(spec=policy.name, settings=json.loads(settings))
            stream.write(json.dumps(summary) + "\n")
            stream.flush()


def table(path: str) -> None:
    rows = [json.loads(line) for line in open(path, encoding="utf-8")]
    print("| lesion | randomised | policy | completeness | over-cut mm^3 | over-cut / target | surface RMSE mm "
          "| critical mm^3 | pulses | plan ms/pulse (median) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['lesion']} | {'on' if r['randomized'] else 'off'} | {r.get('spec', r['policy'])} "
              f"| {r['completeness']:.3f} | {r['overcut_mm3']:.2f} | {r['overcut_fraction']:.4f} "
              f"| {r['surface_rmse_mm']:.3f} | {r['critical_mm3']:.4f} | {r['n_pulses']} | {r['plan_ms_median']:.1f} |")


def figure(path: str, out: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in map(json.loads, open(path, encoding="utf-8")) if r["randomized"]]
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
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    if sys.argv[1] == "run":
        run(sys.argv[2], sys.argv[3:])
    elif sys.argv[1] == "train":
        train(sys.argv[2], sys.argv[3], int(sys.argv[4]), int(sys.argv[5]), "randomised" in sys.argv[6:],
              "open" in sys.argv[6:])
    elif sys.argv[1] == "figure":
        figure(sys.argv[2], sys.argv[3])
    else:
        table(sys.argv[2])
