#!/usr/bin/env bash
# The default episode (physics arm, seed 0) under several planner settings, next to the perpendicular pulse:
# one `lasersim episode --config` call per row, then a Markdown table of metrics.json.
# Usage: docs/planner_settings.sh [OUT_DIR] (default runs/planner_settings; needs `lasersim` on PATH or LASERSIM).
set -euo pipefail
out=${1:-runs/planner_settings}
lasersim=${LASERSIM:-lasersim}
mkdir -p "$out"

declare -A planners=(
  [step_150]='{"method": "proj_gd_selection", "step": 150.0}'
  [step_400]='{"method": "proj_gd_selection", "step": 400.0}'
  [step_1000]='{"method": "proj_gd_selection", "step": 1000.0}'
  [multistart]='{"method": "multistart"}'
)
rows=(perpendicular step_150 step_400 step_1000 multistart)

"$lasersim" episode --policy perpendicular --seed 0 --out "$out/perpendicular" > /dev/null
for name in step_150 step_400 step_1000 multistart; do
  echo "{\"planner\": ${planners[$name]}}" > "$out/$name.json"
  "$lasersim" episode --config "$out/$name.json" --seed 0 --out "$out/$name" > /dev/null
done

python3 - "$out" "${rows[@]}" <<'EOF'
import json, sys
out, names = sys.argv[1], sys.argv[2:]
metrics = {name: json.load(open(f"{out}/{name}/metrics.json")) for name in names}
reference = metrics["perpendicular"]["overcut_mm3"]


def volume(x):
    return f"{x:.4f}" if x >= 1e-3 else f"{x:.1e}"


def share(x):
    return f"{100 * x:.1f} %" if x >= 1e-3 else f"{100 * x:.1e} %"


print("| seed 0, physics arm | `planner` of the episode config | removed target (mm^3) | over-cut (mm^3) "
      "| over-cut / perpendicular | tilt, median (deg) | contour cost, mean (mm) | pulses off centre |")
print("|---|---|---|---|---|---|---|---|")
for name, m in metrics.items():
    option = "" if m["policy"] == "perpendicular" else f"`{json.dumps(m['config']['planner'])}`"
    print(f"| {name} | {option} | {m['removed_target_mm3']:.2f} | {volume(m['overcut_mm3'])} "
          f"| {share(m['overcut_mm3'] / reference)} | {m['tilt_deg_median']:.1f} | {m['contour_cost_mm_mean']:.2f} "
          f"| {m['pulses_off_center']} |")
EOF
