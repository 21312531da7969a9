r"""Test 3 (paper section III.D): one incidence angle for the whole surface, every planner.

For every boundary (6) and initial angle (9), every planner of
:data:`~lasersim.planners.plan.METHODS` minimises the summed cost of all 49
point robots from the same initial angle (54 cases). A case's cost is reported
as the mean cost per point robot, in mm. A plan is within 5 % of the grid
optimum when its cost is at most 1.05 times the grid search's plus 1e-4 mm
(the slack keeps floating-point dust from failing a zero optimum). Also reported:
the share of point robots at a low cost (<= 0.5 mm) before and after planning.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from lasersim.planners.plan import METHODS, plan
from lasersim.planners.protocol import GRID_SIZE, LOW_COST, MM, Protocol, draw_bowl

PAPER = "proj_gd_selection"
OURS = "multistart"
SLACK = 1e-4 * MM


def run_test3(protocol: Protocol) -> tuple[dict, dict, dict[str, Figure]]:
    """Run Test 3; return the JSON summary, the full results and the figures."""
    cases = []
    for b in range(len(protocol.fields)):
        objective = protocol.objective(b)
        for a, theta0 in enumerate(protocol.initial_angles[b]):
            results = {name: plan(objective, theta0, protocol.lower, protocol.upper, method=name) for name in METHODS}
            cases.append({"boundary": b, "angle": a, "objective": objective, "results": results})
    n = len(protocol.points)
    per = {name: [case["results"][name] for case in cases] for name in METHODS}
    initial = np.array([case["results"][PAPER].initial_cost for case in cases]) / n
    grid = np.array([result.cost for result in per["grid"]]) / n
    final = {name: np.array([result.cost for result in results]) / n for name, results in per.items()}
    reduced = {name: (cost < initial) | ((initial == 0.0) & (cost == 0.0)) for name, cost in final.items()}
    within = {name: cost <= 1.05 * grid + SLACK for name, cost in final.items()}
    # per-point costs of every case, before (the shared initial angle) and after each planner
    initial_points = np.concatenate(
        [case["objective"].point_costs(case["results"][PAPER].theta_history[0]) for case in cases]
    )
    final_points = {
        name: np.concatenate([case["objective"].point_costs(case["results"][name].theta) for case in cases])
        for name in METHODS
    }
    low = {name: np.mean(costs <= LOW_COST) for name, costs in final_points.items()}
    initial_low = np.mean(initial_points <= LOW_COST)
    summary = {
        "test": "test3",
        "n_cases": len(cases),
        "initial_cost_mm_mean": float(initial.mean() / MM),
        "fraction_cost_reduced_or_zero": {name: float(flag.mean()) for name, flag in reduced.items()},
        "fraction_within_5pct_of_grid_optimum": {name: float(flag.mean()) for name, flag in within.items()},
        "final_cost_mm_mean": {name: float(cost.mean() / MM) for name, cost in final.items()},
        "gap_to_grid_mm_mean": {name: float((cost - grid).mean() / MM) for name, cost in final.items()},
        "initial_fraction_point_cost_le_0p5mm": float(initial_low),
        "fraction_point_cost_le_0p5mm": {name: float(share) for name, share in low.items()},
        "iterations_median": {name: float(np.median([r.iterations for r in rs])) for name, rs in per.items()},
        "wall_ms_median": {name: float(np.median([r.wall_time for r in rs]) * 1e3) for name, rs in per.items()},
    }
    results = {
        **summary,
        "cases": [
            {
                "boundary": case["boundary"],
                "bowl_width_mm": protocol.bowls[case["boundary"]].width / MM,
                "initial_angle_deg": np.degrees(protocol.initial_angles[case["boundary"], case["angle"]]).tolist(),
                "initial_cost_mm": case["results"][PAPER].initial_cost / n / MM,
                "planners": {
                    name: {
                        "final_cost_mm": result.cost / n / MM,
                        "theta_deg": np.degrees(result.theta).tolist(),
                        "iterations": result.iterations,
                        "evaluations": result.evaluations,
                        "wall_ms": result.wall_time * 1e3,
                        "selected_per_iteration": list(result.selected),
                        "cost_history_mm": [c / n / MM for c in result.cost_history],
                    }
                    for name, result in case["results"].items()
                },
            }
            for case in cases
        ],
    }
    figures = {
        "cost_distribution": _distribution(initial_points, final_points, len(cases), n),
        "cost_trend": _trend(cases, n),
        "cavities_before_after": _cavities(cases, protocol),
    }
    return summary, results, figures


def _distribution(initial: np.ndarray, final: dict[str, np.ndarray], n_cases: int, n_points: int) -> Figure:
    figure = Figure(figsize=(7, 4), layout="constrained")
    axes = figure.add_subplot()
    bins = np.linspace(0.0, initial.max() / MM + 1e-9, 40)
    axes.hist(initial / MM, bins=bins, color="tab:gray", alpha=0.5,
              label=f"initial angles: {np.mean(initial <= LOW_COST):.1%} <= 0.5 mm")
    for name, colour in ((PAPER, "tab:blue"), (OURS, "tab:green")):
        axes.hist(final[name] / MM, bins=bins, histtype="step", lw=1.8, color=colour,
                  label=f"after {name}: {np.mean(final[name] <= LOW_COST):.1%} <= 0.5 mm")
    axes.set(xlabel="obstacle cost per point robot (mm)", ylabel="point robots",
             title=f"Test 3: cost distribution, {n_cases} cases x {n_points} point robots")
    axes.legend()
    return figure


def _trend(cases: list[dict], n: int) -> Figure:
    figure = Figure(figsize=(11, 4), layout="constrained")
    for panel, name in enumerate((PAPER, "proj_gd", OURS)):
        axes = figure.add_subplot(1, 3, panel + 1)
        for case in cases:
            history = np.array(case["results"][name].cost_history) / n / MM
            axes.plot(history, color=f"C{case['boundary']}", lw=0.8)
        axes.set(xlabel="iteration", ylabel="mean cost per point (mm)", title=name)
        axes.set_yscale("symlog", linthresh=1e-3)
    figure.suptitle("Test 3: cost trend per case (colour = boundary, narrow C0 to wide C5)")
    return figure


def _cavities(cases: list[dict], protocol: Protocol) -> Figure:
    figure = Figure(figsize=(11, 9), layout="constrained")
    chosen = [next(c for c in cases if c["boundary"] == b) for b in (1, 3)]
    for row, case in enumerate(chosen):
        bowl = protocol.bowls[case["boundary"]]
        result = case["results"][PAPER]
        for column, (label, theta) in enumerate((("before", result.theta_history[0]), ("after", result.theta))):
            objective = case["objective"]
            ablated = objective.ablated(theta).reshape(GRID_SIZE, GRID_SIZE, 3) / MM
            cost = objective.point_costs(theta) / MM
            axes = figure.add_subplot(2, 2, 2 * row + column + 1, projection="3d")
            draw_bowl(axes, bowl, alpha=0.5)
            axes.plot_surface(ablated[..., 0], ablated[..., 1], ablated[..., 2], color="tab:orange", alpha=0.5)
            dots = axes.scatter(*ablated.reshape(-1, 3).T, c=cost, cmap="viridis_r", vmin=0.0, vmax=0.6, s=8)
            angles = np.degrees(theta[:2])
            axes.set(xlabel="x (mm)", ylabel="y (mm)", zlabel="z (mm)",
                     title=f"bowl w = {bowl.width / MM:g} mm, {label}\ntheta = ({angles[0]:.0f}, {angles[1]:.0f}) deg, "
                     f"mean cost {cost.mean():.3f} mm")
        figure.colorbar(dots, ax=axes, shrink=0.6, label="cost (mm)")
    return figure
