"""Issue 12's comparison of the resection policies on named lesions (the README's resect table).

    python docs/resect_measurements.py run OUT.jsonl LESION [LESION ...]   # appends one JSON line per episode
    python docs/resect_measurements.py table OUT.jsonl                     # prints the markdown table

Each episode: ``lasersim.envs.resect_command.run_resection`` on ``arm="none"``, seed 0, randomisation off
and on, policies resect, resect_open, raster_perpendicular, raster_planner (and resect:0.1,
resect_open:0.1 randomised); the planning time per pulse is the policy's ``act`` wall time.
"""

import json
import sys
import time

import numpy as np

POLICIES = ("resect", "resect_open", "raster_perpendicular", "raster_planner")
RANDOMISED_ONLY = ("resect:0.1", "resect_open:0.1")
KEYS = ("completeness", "overcut_mm3", "overcut_fraction", "surface_rmse_mm", "critical_mm3", "n_pulses")


def run(out: str, lesions: list[str]) -> None:
    from lasersim.envs.resect_command import run_resection
    from lasersim.envs.resection_task import ResectionTask
    from lasersim.envs.surgery import LaserSurgery
    from lasersim.policy_registry import make_policy

    surgery = LaserSurgery(arm="none")
    tasks = {flag: ResectionTask(surgery, {"randomize": flag}, split="test") for flag in (False, True)}
    with open(out, "a", encoding="utf-8") as stream:
        for lesion in lesions:
            for flag in (False, True):
                for spec in POLICIES + (RANDOMISED_ONLY if flag else ()):
                    policy, times = make_policy(spec), []
                    act = policy.act

                    def timed(view, act=act):
                        start = time.perf_counter()
                        command = act(view)
                        times.append(time.perf_counter() - start)
                        return command

                    policy.act = timed
                    summary, _ = run_resection(tasks[flag], policy, 0, lesion)
                    summary.update(spec=spec, plan_ms_median=1e3 * float(np.median(times)))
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


if __name__ == "__main__":
    if sys.argv[1] == "run":
        run(sys.argv[2], sys.argv[3:])
    else:
        table(sys.argv[2])
