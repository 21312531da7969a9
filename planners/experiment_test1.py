r"""Test 1 (paper section III.B): point robots follow fixed 3D reference vectors.

Each reference vector :math:`v_R = v_H + v_G` (horizontal angle uniform in [-180, 180] deg,
elevation in [-80, 80] deg: the paper's ranges) defines a linear field :math:`u \cdot x`.
Every point robot :math:`Q_i(\theta)` climbs it alone from the perpendicular pulse by
normalised gradient ascent, :math:`\theta^{k+1} = \theta^k + \delta\, g / \lVert g\rVert`,
:math:`g = \nabla_\theta\, u \cdot Q_i(\theta^k)` (the analytic Jacobian's rows from the
vector-Jacobian product; no box: the test checks the Jacobian, not the constraints). The
orientation error is the angle in the xy plane between each step :math:`Q^{k+1} - Q^k` and
:math:`v_H` (the paper: "we only need to consider the vector offset in XY-plane"). This project's choices: 54 reference
vectors (as many as the Test 2-3 cases), 1.5 degrees per step, 15 steps, the 49 point robots
of the protocol. Two setups, in the JSON and the figures:

- ``paper`` (the primary result): :math:`u = v_R`, the paper's: it steers with the full
  reference vector and restricts only the error measure to the plane.
- ``horizontal`` (an ablation, ours): :math:`u = v_H = (v_{R,x}, v_{R,y}, 0)`.

Why the paper's setup errs more. For :math:`v_0 = -z`, :math:`\theta_z` does nothing, so the
positions one point robot can reach form a surface, locally :math:`z = h(x, y)`: with
:math:`J = \partial Q / \partial(\theta_x, \theta_y)` split into its xy rows :math:`J_{xy}`
(2 x 2) and z row :math:`J_z`, the slope is :math:`\nabla h = J_{xy}^{-\top} J_z^\top`. A small
ascent step moves :math:`Q` by :math:`\delta\, J J^\top u / \lVert J^\top u\rVert`, whose xy part is

.. math::

    \Delta Q_{xy} \propto J_{xy} J_{xy}^\top \left(u_H + u_z \nabla h\right).

With :math:`u = v_H` the step deviates from :math:`v_H` only through the anisotropy of
:math:`J_{xy} J_{xy}^\top` (a tilt moves a point differently along and across its radius):
the ablation's small errors. With :math:`u = v_R` the vertical part adds :math:`v_{R,z}\nabla h`:
the robot also climbs (or descends) its sloped reachable surface, and in the plane it moves along
:math:`v_H + v_{R,z} \nabla h`. The slope is zero at the perpendicular pulse (every
:math:`r_i` lies in the surface, perpendicular to :math:`v`, so :math:`\partial d_i/\partial\theta = 0`)
and grows as the beam tilts (the point moves along the Gaussian's flank); over Test 1's steps it is
about 10 degrees (median) and up to about 38. The deviation grows with the coupling
:math:`\kappa = |v_{R,z}|\,\lVert\nabla h\rVert / \lVert v_H\rVert = |\tan(\text{elevation})|\,
\lVert\nabla h\rVert`, and :math:`\tan 80^\circ = 5.7`: a steep reference vector steers the
robot up or down the slope, at worst nearly against :math:`v_H`. The vertical part is not inert,
as the paper assumes: it cannot be followed, but it does steer. (No box or obstacle is involved:
Test 1 has neither.) ``results.json`` shows this per setup: the errors binned by
:math:`\kappa`, and the angle between each (finite) step and the linear prediction above, which
stays below a degree, so the prediction accounts for the errors.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from lasersim.errors import ConfigError
from lasersim.planners.protocol import MM, Protocol

STEPS = 15
STEP = np.radians(1.5)
SETUPS = {
    "paper": "steer with the full reference vector v_R = v_H + v_G (the paper's setup); error in the xy plane",
    "horizontal": "ablation (ours): steer with the horizontal part v_H only; error in the xy plane",
}
"""Test 1's setups: ``paper`` is the primary result, ``horizontal`` a named ablation."""
PAPER_LABEL = "paper's setup: steer with v_R"
ABLATION_LABEL = "ablation: steer with v_H only"
COUPLING_BINS = (0.0, 0.05, 0.2, 0.5, 1.0, np.inf)
"""Edges of the bins of the coupling kappa = |u_z| / |u_H| |grad h| the errors are reported in
(|tan(elevation)| |grad h| for the paper's setup, 0 for the ablation)."""
_UNITS = tuple(row[None, :] for row in np.eye(3))


def reference_vectors(count: int, seed: int) -> np.ndarray:
    """Return ``count`` unit reference vectors (count, 3) with seeded horizontal and vertical angles."""
    rng = np.random.default_rng([seed, 1])
    horizontal = rng.uniform(-np.pi, np.pi, count)
    vertical = rng.uniform(np.radians(-80.0), np.radians(80.0), count)
    return np.column_stack(
        (np.cos(vertical) * np.cos(horizontal), np.cos(vertical) * np.sin(horizontal), np.sin(vertical))
    )


def steering(setup: str, reference: np.ndarray) -> np.ndarray:
    """Return the vector u whose field u . x the point robots climb in ``setup`` (3,)."""
    if setup not in SETUPS:
        raise ConfigError(f"setup must be one of {sorted(SETUPS)}, got {setup!r}")
    if setup == "paper":
        return np.asarray(reference, dtype=float)
    return np.array([reference[0], reference[1], 0.0])


def _angle_xy(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angles (deg) between the xy vectors ``a`` (..., 2) and ``b`` (..., 2)."""
    cross = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return np.degrees(np.abs(np.arctan2(cross, np.sum(a * b, axis=-1))))


def trajectory(protocol: Protocol, point: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Climb u . Q from the perpendicular pulse (module docstring).

    The rows of J = dQ/d(theta_x, theta_y) are the pull-backs of the unit vectors; the ascent
    direction is u^T J.

    Returns:
        The positions (STEPS + 1, 3), m; per step the slope norm |grad h| of the reachable
        surface (STEPS,) and the linear prediction J_xy J_xy^T (u_H + u_z grad h) of the xy step's
        direction (STEPS, 2).
    """
    theta = np.zeros(3)
    ux, uy, uz = (float(c) for c in u)
    positions, slopes, predicted = [], [], []
    for step in range(STEPS + 1):
        ablated, pullback = protocol.beam.ablate_vjp(point, protocol.center, theta)
        positions.append(ablated[0])
        if step == STEPS:
            break
        (a, b, _), (c, d, _), (e, f, _) = (pullback(unit).tolist() for unit in _UNITS)
        determinant = a * d - b * c  # grad h = (gx, gy) solves J_xy^T grad h = J_z = (e, f)
        gx, gy = (d * e - c * f) / determinant, (a * f - b * e) / determinant
        wx, wy = ux + uz * gx, uy + uz * gy
        px, py = a * wx + c * wy, b * wx + d * wy  # J_xy^T w, then J_xy of it
        slopes.append(np.hypot(gx, gy))
        predicted.append((a * px + b * py, c * px + d * py))
        grad = np.array([ux * a + uy * c + uz * e, ux * b + uy * d + uz * f, 0.0])
        theta = theta + STEP * grad / max(np.linalg.norm(grad), 1e-300)
    return np.array(positions), np.array(slopes), np.array(predicted)


def _statistics(errors: np.ndarray) -> dict:
    return {
        "orientation_error_deg_median": float(np.median(errors)),
        "orientation_error_deg_p95": float(np.percentile(errors, 95)),
        "orientation_error_deg_max": float(errors.max()),
    }


def _run_setup(protocol: Protocol, setup: str, references: np.ndarray) -> dict:
    """Every point robot under every reference vector in ``setup``; arrays indexed (reference, point, step)."""
    shape = (len(references), len(protocol.points))
    trajectories = np.empty(shape + (STEPS + 1, 3))
    slopes = np.empty(shape + (STEPS,))
    predicted = np.empty(shape + (STEPS, 2))
    for case, reference in enumerate(references):
        u = steering(setup, reference)
        for index, point in enumerate(protocol.points):
            trajectories[case, index], slopes[case, index], predicted[case, index] = trajectory(
                protocol, point[None, :], u
            )
    steps = np.diff(trajectories[..., :2], axis=2)
    errors = _angle_xy(steps, references[:, None, None, :2])
    steered = np.array([steering(setup, reference) for reference in references])
    tangent = np.abs(steered[:, 2]) / np.hypot(steered[:, 0], steered[:, 1])  # |u_z| / |u_H|: 0 for v_H
    coupling = tangent[:, None, None] * slopes
    return {
        "trajectories": trajectories, "errors": errors, "coupling": coupling,
        "residual": _angle_xy(steps, predicted),
    }


def _by_coupling(errors: np.ndarray, coupling: np.ndarray) -> list[dict]:
    rows = []
    for low, high in zip(COUPLING_BINS[:-1], COUPLING_BINS[1:]):
        inside = errors[(coupling >= low) & (coupling < high)]
        rows.append({
            "coupling_from": low, "coupling_to": None if np.isinf(high) else high, "n_steps": int(inside.size),
            **({"orientation_error_deg_median": float(np.median(inside)),
                "orientation_error_deg_p95": float(np.percentile(inside, 95))} if inside.size else {}),
        })
    return rows


def run_test1(protocol: Protocol) -> tuple[dict, dict, dict[str, Figure]]:
    """Run Test 1 in both setups; return the JSON summary, the full results and the figures."""
    references = reference_vectors(protocol.initial_angles[..., 0].size, protocol.seed)
    runs = {setup: _run_setup(protocol, setup, references) for setup in SETUPS}
    paper, horizontal = runs["paper"], runs["horizontal"]
    summary = {
        "test": "test1",
        "setup": SETUPS["paper"],
        "n_cases": int(paper["errors"].shape[0] * paper["errors"].shape[1]),
        "n_reference_vectors": len(references),
        "n_steps": int(paper["errors"].size),
        **_statistics(paper["errors"]),
        "ablation_horizontal": {"setup": SETUPS["horizontal"], **_statistics(horizontal["errors"])},
    }
    results = {
        **summary,
        "step_deg": float(np.degrees(STEP)),
        "reference_vectors": references.tolist(),
        "elevation_deg": np.degrees(np.arcsin(references[:, 2])).tolist(),
        "setups": {
            setup: {
                "setup": SETUPS[setup],
                **_statistics(run["errors"]),
                "orientation_error_deg_by_coupling": _by_coupling(run["errors"], run["coupling"]),
                "linear_prediction_residual_deg_p95": float(np.percentile(run["residual"], 95)),
                "linear_prediction_residual_deg_max": float(run["residual"].max()),
                "orientation_error_deg_per_case_mean": run["errors"].mean(axis=2).tolist(),
            }
            for setup, run in runs.items()
        },
    }
    figures = {
        "orientation_error_histogram": _histogram(paper["errors"], horizontal["errors"]),
        "orientation_error_vs_coupling": _coupling_figure(runs, references),
        "trajectories_3d": _paths(paper["trajectories"], horizontal["trajectories"], references),
    }
    return summary, results, figures



def _histogram(paper: np.ndarray, horizontal: np.ndarray) -> Figure:
    figure = Figure(figsize=(7, 4), layout="constrained")
    axes = figure.add_subplot()
    bins = np.logspace(-3, np.log10(180.0), 70)
    for errors, label, colour in ((paper, PAPER_LABEL, "tab:blue"), (horizontal, ABLATION_LABEL, "tab:orange")):
        axes.hist(np.maximum(errors.ravel(), 1e-3), bins=bins, histtype="step", lw=1.6, color=colour,
                  label=f"{label}: median {np.median(errors):.2f}, 95 % {np.percentile(errors, 95):.1f}, "
                  f"max {errors.max():.0f} deg")
    axes.set_xscale("log")
    axes.set(xlabel="orientation error in the xy plane (deg; below 0.001 drawn at 0.001)", ylabel="steps",
             title="Test 1: following reference vectors")
    axes.legend(fontsize=8)
    return figure


def _coupling_figure(runs: dict[str, dict], references: np.ndarray) -> Figure:
    figure = Figure(figsize=(11, 4), layout="constrained")
    left, right = figure.add_subplot(1, 2, 1), figure.add_subplot(1, 2, 2)
    paper = runs["paper"]
    left.scatter(np.maximum(paper["coupling"].ravel(), 1e-4), np.maximum(paper["errors"].ravel(), 1e-3),
                 s=1, alpha=0.2, color="tab:blue")
    left.set(xscale="log", yscale="log", xlabel="coupling |tan(elevation)| |grad h|",
             ylabel="orientation error (deg)", title=f"{PAPER_LABEL}: error against the coupling")
    elevation = np.abs(np.degrees(np.arcsin(references[:, 2])))
    edges = np.arange(0.0, 81.0, 10.0)
    centres = 0.5 * (edges[:-1] + edges[1:])
    for setup, label, colour in (("paper", PAPER_LABEL, "tab:blue"), ("horizontal", ABLATION_LABEL, "tab:orange")):
        errors = runs[setup]["errors"]
        inside = [errors[(elevation >= lo) & (elevation < hi)] for lo, hi in zip(edges[:-1], edges[1:])]
        right.plot(centres, [np.median(e) if e.size else np.nan for e in inside], color=colour,
                   label=f"{label}, median")
        right.plot(centres, [np.percentile(e, 95) if e.size else np.nan for e in inside], color=colour, ls="--",
                   label=f"{label}, 95 %")
    right.set(yscale="log", xlabel="|elevation of v_R| (deg)", ylabel="orientation error (deg)",
              title="error against the reference vector's elevation")
    right.legend(fontsize=7)
    return figure


def _paths(paper: np.ndarray, horizontal: np.ndarray, references: np.ndarray) -> Figure:
    figure = Figure(figsize=(10, 8), layout="constrained")
    for panel in range(4):
        axes = figure.add_subplot(2, 2, panel + 1, projection="3d")
        for solid, dashed in zip(paper[panel] / MM, horizontal[panel] / MM):
            axes.plot(*dashed.T, lw=0.8, ls="--", color="tab:orange")
            axes.plot(*solid.T, lw=1.0, color="tab:blue")
            axes.scatter(*solid[-1], s=4, color="k")
        start = paper[panel, :, 0].mean(axis=0) / MM
        axes.quiver(*start, *references[panel], length=0.6, color="tab:red", lw=2)
        elevation = np.degrees(np.arcsin(references[panel, 2]))
        axes.set(xlabel="x (mm)", ylabel="y (mm)", zlabel="z (mm)",
                 title=f"reference vector {panel} (red), elevation {elevation:.0f} deg")
    figure.suptitle(f"Test 1: solid blue {PAPER_LABEL} (primary), dashed orange {ABLATION_LABEL}")
    return figure
