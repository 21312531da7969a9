r"""Test 2 (paper section III.C): each point robot planned alone in the obstacle field.

For every boundary (6) and initial angle (9), each of the 49 point robots
minimises its own cost :math:`C(\phi(Q_i(\theta)))` by projected gradient descent
on the box (the paper's update, eqs. 9-10, with one point there is nothing to
select), from the case's initial angle. Reported: the final cost of every point
robot (2646 in all) and the share that ends at a low cost, :math:`\le 0.5` mm, next to
the share already at a low cost at the initial angles (the baseline the planning improves on).
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from lasersim.planners.plan import plan
from lasersim.planners.protocol import LOW_COST, MM, Protocol, draw_bowl

EXAMPLE_BOUNDARY = 2


def run_test2(protocol: Protocol) -> tuple[dict, dict, dict[str, Figure]]:
    """Run Test 2; return the JSON summary, the full results and the figures."""
    boundaries, angles, _ = protocol.initial_angles.shape
    n = len(protocol.points)
    initial = np.empty((boundaries, angles, n))
    final = np.empty((boundaries, angles, n))
    example = []  # point robot trajectories of the case drawn in the figure
    for b in range(boundaries):
        for a, theta0 in enumerate(protocol.initial_angles[b]):
            for i, point in enumerate(protocol.points):
                robot = protocol.objective(b, point[None, :])
                result = plan(robot, theta0, protocol.lower, protocol.upper, method="proj_gd")
                initial[b, a, i], final[b, a, i] = result.initial_cost, result.cost
                if (b, a) == (EXAMPLE_BOUNDARY, 0):
                    example.append(np.array([robot.ablated(theta)[0] for theta in result.theta_history]))
    low, initially_low = final <= LOW_COST, initial <= LOW_COST
    summary = {
        "test": "test2",
        "n_points": int(final.size),
        "fraction_initial_cost_le_0p5mm": float(initially_low.mean()),
        "fraction_final_cost_le_0p5mm": float(low.mean()),
        "final_cost_mm_median": float(np.median(final) / MM),
        "final_cost_mm_mean": float(final.mean() / MM),
        "initial_cost_mm_mean": float(initial.mean() / MM),
    }
    results = {
        **summary,
        "fraction_initial_cost_le_0p5mm_per_boundary": initially_low.mean(axis=(1, 2)).tolist(),
        "fraction_final_cost_le_0p5mm_per_boundary": low.mean(axis=(1, 2)).tolist(),
        "initial_cost_mm": (initial / MM).tolist(),
        "final_cost_mm": (final / MM).tolist(),
    }
    figures = {
        "final_cost_histogram": _histogram(initial, final),
        "trajectories_3d": _paths(example, protocol, EXAMPLE_BOUNDARY),
    }
    return summary, results, figures


def _histogram(initial: np.ndarray, final: np.ndarray) -> Figure:
    figure = Figure(figsize=(6, 4), layout="constrained")
    axes = figure.add_subplot()
    bins = np.linspace(0.0, max(initial.max(), final.max()) / MM, 40)
    for costs, label, colour, alpha in ((initial, "initial angles", "tab:gray", 0.5),
                                        (final, "after planning", "tab:blue", 0.8)):
        share = np.mean(costs <= LOW_COST)
        axes.hist(costs.ravel() / MM, bins=bins, alpha=alpha, color=colour, label=f"{label}: {share:.1%} <= 0.5 mm")
    axes.axvline(LOW_COST / MM, color="tab:red", ls="--", label="low cost, 0.5 mm")
    axes.set(xlabel="obstacle cost per point robot (mm)", ylabel="point robots", title="Test 2: final costs")
    axes.legend()
    return figure


def _paths(paths: list[np.ndarray], protocol: Protocol, boundary: int) -> Figure:
    figure = Figure(figsize=(7, 6), layout="constrained")
    axes = figure.add_subplot(projection="3d")
    draw_bowl(axes, protocol.bowls[boundary], alpha=0.6)
    for path in paths:
        path = path / MM
        axes.plot(path[:, 0], path[:, 1], path[:, 2], color="tab:blue", lw=0.9)
        axes.scatter(*path[0], s=5, color="tab:orange")
        axes.scatter(*path[-1], s=5, color="k")
    width = protocol.bowls[boundary].width / MM
    axes.set(xlabel="x (mm)", ylabel="y (mm)", zlabel="z (mm)",
             title=f"Test 2: point robots (orange start, black end), bowl w = {width:g} mm")
    return figure
