"""Figures of an episode (matplotlib, Agg, PNG written atomically).

* :func:`plot_cavity`: the final cavity as a depth map and a cross-section through the
  raster's middle row, with the obstacle boundary (depth below the pristine surface where
  :math:`\\phi = 0`) and the over-cut (healthy tissue removed) in colour;
* :func:`plot_pulses`: per-pulse removed-target and over-cut volumes and beam tilt;
* :func:`plot_comparison`: one policy versus another (the planner versus perpendicular) on the same episode;
* :func:`plot_mismatch`: ``lasersim experiment mismatch``: crater profiles, over-cut and contour cost per true
  profile, and the cross-sections of the primary case.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lasersim.output_folder import staged_file
from lasersim.units import MM3_PER_M3, MM_PER_M


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(figure, path: Path) -> None:
    """Save a figure as PNG, whole or not at all (:func:`lasersim.output_folder.staged_file`)."""
    try:
        with staged_file(path, binary=True) as stream:
            figure.savefig(stream, format="png", dpi=110, bbox_inches="tight")
    finally:
        figure.clf()
        _pyplot().close(figure)


def _window(surgery) -> tuple[slice, slice]:
    """Grid rows and columns around the raster (its footprint plus 2 mm)."""
    tissue = surgery.tissue
    low = surgery.raster[:, :2].min(axis=0) - 2e-3 - surgery.beam.footprint_radius()
    high = surgery.raster[:, :2].max(axis=0) + 2e-3 + surgery.beam.footprint_radius()
    cols = np.flatnonzero((tissue.x >= low[0]) & (tissue.x <= high[0]))
    rows = np.flatnonzero((tissue.y >= low[1]) & (tissue.y <= high[1]))
    return slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1)


def boundary_depth(surgery, x: np.ndarray, y: np.ndarray, samples: int = 161) -> np.ndarray:
    """Depth below the pristine surface of the first phi = 0 crossing under each (x, y), m.

    Columns are sampled every ``max_depth / (samples - 1)`` and the crossing located by
    linear interpolation; ``nan`` where the column holds no boundary within ``max_depth``.
    """
    top = surgery.tissue.pristine.max()
    depths = np.linspace(0.0, surgery.scene.config.max_depth, samples)
    gx, gy = np.meshgrid(x, y)
    points = np.column_stack((np.repeat(gx.ravel(), samples), np.repeat(gy.ravel(), samples),
                              np.tile(top - depths, gx.size)))
    phi = surgery.field.value(points).reshape(gx.size, samples)
    negative = phi <= 0.0
    first = np.argmax(negative, axis=1)
    found = negative.any(axis=1) & (first > 0)
    rows = np.arange(gx.size)
    a, b = phi[rows, first - 1], phi[rows, first]
    depth = depths[first - 1] + (depths[1] - depths[0]) * a / np.where(found, a - b, 1.0)
    depth[~found] = np.where(negative[~found, 0], 0.0, np.nan)
    return depth.reshape(gx.shape)


def _section(axes, surgery, result, row: int, label: str, color: str):
    """Draw one policy's surface and over-cut on the cross-section at grid ``row``; z in mm from the surface."""
    tissue = surgery.tissue
    x = (tissue.x - surgery.raster[:, 0].mean()) * MM_PER_M
    top = result.pristine[row]
    surface = (result.heights[row] - top) * MM_PER_M
    bound = -boundary_depth(surgery, tissue.x, tissue.y[row : row + 1])[0] * MM_PER_M
    axes.plot(x, surface, color=color, lw=1.4, label=f"{label} surface".strip())
    axes.fill_between(x, surface, np.minimum(bound, 0.0), where=surface < bound, color=color, alpha=0.45,
                      hatch="///", label=f"{label} over-cut".strip(), interpolate=True)
    return x, bound


def _finish_section(axes, surgery, x, bound, row: int) -> None:
    axes.axhline(0.0, color="0.5", lw=1, ls="--", label="pristine surface")
    axes.plot(x, bound, color="k", lw=1.2, label="boundary (phi = 0)")
    _, cols = _window(surgery)
    axes.set_xlim(x[cols][0], x[cols][-1])
    axes.set_ylim(-0.75 * surgery.scene.config.max_depth * MM_PER_M, 0.4)
    axes.set_xlabel("x (mm, from the raster centre)")
    axes.set_ylabel("z (mm, from the surface)")
    offset = (surgery.tissue.y[row] - surgery.raster[:, 1].mean()) * MM_PER_M
    axes.set_title(f"cross-section at y = {offset:.1f} mm: healthy tissue lies below the boundary", fontsize=9)
    axes.legend(fontsize=7, loc="lower right", ncol=2)


def _depth_map(axes, surgery, result, title: str):
    plt = _pyplot()
    rows, cols = _window(surgery)
    tissue = surgery.tissue
    cx, cy = surgery.raster[:, :2].mean(axis=0)
    extent = [(tissue.x[cols][0] - cx) * MM_PER_M, (tissue.x[cols][-1] - cx) * MM_PER_M,
              (tissue.y[rows][0] - cy) * MM_PER_M, (tissue.y[rows][-1] - cy) * MM_PER_M]
    depth = (result.pristine - result.heights)[rows, cols] * MM_PER_M
    image = axes.imshow(depth, origin="lower", extent=extent, cmap="viridis")
    bound = boundary_depth(surgery, tissue.x[cols][::3], tissue.y[rows][::3]) * MM_PER_M
    lines = axes.contour((tissue.x[cols][::3] - cx) * MM_PER_M, (tissue.y[rows][::3] - cy) * MM_PER_M, bound,
                         colors="white", linewidths=0.7, levels=6)
    axes.clabel(lines, fontsize=6, fmt="%.1f")
    damaged = result.damaged[rows, cols]
    if damaged.any():
        axes.contourf(damaged.astype(float), levels=[0.5, 1.5], colors=["crimson"], alpha=0.6, extent=extent)
    centers = np.array([r.planned_center[:2] for r in result.records])
    tilts = np.array([r.planned_direction[:2] for r in result.records])
    axes.plot((centers[:, 0] - cx) * MM_PER_M, (centers[:, 1] - cy) * MM_PER_M, ".", color="k", ms=2)
    if np.abs(tilts).max() > 1e-6:  # beam tilts: arrows along v_xy, 1 mm per unit sin(tilt)
        axes.quiver((centers[:, 0] - cx) * MM_PER_M, (centers[:, 1] - cy) * MM_PER_M, tilts[:, 0], tilts[:, 1],
                    angles="xy", scale_units="xy", scale=1.0, color="white", width=0.004)
    axes.set_title(title, fontsize=9)
    axes.set_xlabel("x (mm)")
    axes.set_ylabel("y (mm)")
    plt.colorbar(image, ax=axes, label="cut depth (mm)", shrink=0.8)


def _middle_row(surgery) -> int:
    return int(np.argmin(np.abs(surgery.tissue.y - np.median(surgery.raster[:, 1]))))


def plot_cavity(path: Path, surgery, result) -> None:
    """Depth map (boundary depth contours in white, over-cut in red, beam tilts as arrows) and the middle section."""
    plt = _pyplot()
    figure, (left, right) = plt.subplots(1, 2, figsize=(12, 4.4), layout="constrained")
    _depth_map(left, surgery, result, f"{result.policy}: cut depth; boundary depth (white, mm); over-cut (red)")
    row = _middle_row(surgery)
    x, bound = _section(right, surgery, result, row, "", "crimson")
    _finish_section(right, surgery, x, bound, row)
    _save(figure, path)


def plot_pulses(path: Path, result) -> None:
    """Per-pulse removed-target and over-cut volume (bars) and beam tilt (line)."""
    plt = _pyplot()
    records = result.records
    index = np.array([r.index for r in records])
    target = np.array([r.volumes.removed_target for r in records]) * MM3_PER_M3
    overcut = np.array([r.volumes.overcut for r in records]) * MM3_PER_M3
    tilt = np.degrees([r.tilt_rad for r in records])
    figure, axes = plt.subplots(figsize=(9, 3.6), layout="constrained")
    axes.bar(index, target, color="tab:green", label="removed target")
    axes.bar(index, overcut, bottom=target, color="crimson", label="over-cut")
    axes.set_xlabel("pulse")
    axes.set_ylabel("volume (mm$^3$)")
    axes.set_ylim(0.0, 1.35 * max(float((target + overcut).max(initial=0.0)), 1e-9))
    twin = axes.twinx()
    twin.plot(index, tilt, "k.-", lw=0.8, ms=3, label="tilt")
    twin.set_ylabel("beam tilt from vertical (deg)")
    axes.set_title(f"{result.policy}: {target.sum():.2f} mm$^3$ target, {overcut.sum():.3f} mm$^3$ over-cut",
                   fontsize=9)
    handles = axes.get_legend_handles_labels()
    more = twin.get_legend_handles_labels()
    axes.legend(handles[0] + more[0], handles[1] + more[1], fontsize=7, loc="upper right", ncol=3)
    _save(figure, path)


def plot_comparison(path: Path, surgery, planner, perpendicular) -> None:
    """One policy's episode (``planner``) versus a baseline's (``perpendicular``): both depth maps, cross-sections, volume totals."""
    plt = _pyplot()
    figure = plt.figure(figsize=(12, 8.5), layout="constrained")
    grid = figure.add_gridspec(2, 2, width_ratios=(1.6, 1.0))
    maps = grid[0, :].subgridspec(1, 2)
    for column, result in enumerate((perpendicular, planner)):
        _depth_map(figure.add_subplot(maps[0, column]), surgery, result,
                   f"{result.policy}: cut depth; over-cut (red); tilt (arrows)")
    section = figure.add_subplot(grid[1, 0])
    row = _middle_row(surgery)
    _section(section, surgery, perpendicular, row, perpendicular.policy, "tab:orange")
    x, bound = _section(section, surgery, planner, row, planner.policy, "tab:blue")
    _finish_section(section, surgery, x, bound, row)
    bars = figure.add_subplot(grid[1, 1])
    names = (perpendicular.policy, planner.policy)
    totals = [
        (sum(r.volumes.removed_target for r in res.records) * MM3_PER_M3,
         sum(r.volumes.overcut for r in res.records) * MM3_PER_M3)
        for res in (perpendicular, planner)
    ]
    positions = np.arange(2)
    bars.bar(positions - 0.2, [t[0] for t in totals], 0.4, color="tab:green", label="removed target")
    over = bars.twinx()
    over.bar(positions + 0.2, [t[1] for t in totals], 0.4, color="crimson", label="over-cut")
    bars.set_xticks(positions, names)
    bars.set_ylabel("removed target (mm$^3$)", color="tab:green")
    over.set_ylabel("over-cut: healthy tissue removed (mm$^3$)", color="crimson")
    for k, (target, overcut) in enumerate(totals):
        bars.annotate(f"{target:.1f}", (k - 0.2, target), ha="center", va="bottom", fontsize=8)
        over.annotate(f"{overcut:.3f}", (k + 0.2, overcut), ha="center", va="bottom", fontsize=8)
    ratio = totals[1][1] / totals[0][1] if totals[0][1] > 0 else float("nan")
    bars.set_title(f"{len(planner.records)} pulses each; {planner.policy} over-cut = {100 * ratio:.1f} % of "
                   f"{perpendicular.policy}", fontsize=9)
    figure.suptitle(f"{planner.policy} versus {perpendicular.policy}: same raster, same pulses, same seed",
                    fontsize=11)
    _save(figure, path)


def plot_mismatch(path: Path, surgery, document: dict, results: dict) -> None:
    """The model-mismatch experiment (:mod:`lasersim.envs.mismatch`).

    Args:
        path: The PNG to write.
        surgery: The experiment's surgery (its grid, raster and field).
        document: The experiment's ``metrics.json`` document.
        results: The :class:`~lasersim.envs.episode.EpisodeResult` of each run of the primary true profile.
    """
    from lasersim.profiles import make_profile

    plt = _pyplot()
    figure, ((profiles, overcut), (section, cost)) = plt.subplots(2, 2, figsize=(12, 8.5), layout="constrained")
    cases = document["sensitivity"]
    s = np.linspace(0.0, 2.5, 251)
    for case in cases:
        true = case["true"]
        beam = make_profile(true["model"], true["parameters_mm"])
        profiles.plot(s, -beam.radial_depth((s / MM_PER_M) ** 2) * MM_PER_M, lw=1.3,
                      label=f"p = {case['shape_exponent']:.2f}: {true['source']}")
    profiles.set_xlabel("distance from the beam axis s (mm)")
    profiles.set_ylabel("crater depth d(s) (mm)")
    profiles.set_title("true crater profiles (the planner's nominal is p = 1); same peak and pulse volume",
                       fontsize=9)
    profiles.legend(fontsize=7)
    positions = np.arange(len(cases))
    colors = {"planner_nominal": "tab:red", "planner_true": "tab:blue", "perpendicular": "tab:orange"}
    labels = [f"p = {case['shape_exponent']:.2f}" for case in cases]
    for k, (name, color) in enumerate(colors.items()):
        offset = (k - 1) * 0.27
        volumes = [case[name]["overcut_mm3"] for case in cases]
        overcut.bar(positions + offset, volumes, 0.27, color=color, label=name)
        cost.bar(positions + offset, [case[name]["contour_cost_mm_mean"] for case in cases], 0.27, color=color,
                 label=name)
        for x, volume in zip(positions + offset, volumes):
            overcut.annotate(f"{volume:.3g}", (x, volume), ha="center", va="bottom", fontsize=6)
    overcut.set_yscale("symlog", linthresh=1e-3)
    overcut.set_ylabel("over-cut: healthy tissue removed (mm$^3$, symlog)")
    cost.set_ylabel("mean contour cost under the true profile (mm)")
    for axes, title in ((overcut, "over-cut per true profile"), (cost, "contour cost of the commanded angles")):
        axes.set_xticks(positions, labels)
        axes.set_title(title, fontsize=9)
        axes.legend(fontsize=7)
    row = _middle_row(surgery)
    for name, color in colors.items():
        x, bound = _section(section, surgery, results[name], row, name, color)
    _finish_section(section, surgery, x, bound, row)
    true = document["true"]
    figure.suptitle(f"planning on the Gaussian while the tissue is a super-Gaussian ({true['source']}, p = "
                    f"{true['parameters_mm']['shape_exponent']:.2f}): {document['planner_nominal']['n_pulses']} "
                    "pulses, same raster and seed", fontsize=11)
    _save(figure, path)
