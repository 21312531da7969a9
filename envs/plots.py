"""Figures of an episode (matplotlib, Agg, PNG written atomically).

* :func:`plot_cavity`: the final cavity as a depth map and a cross-section through the
  raster's middle row, with the obstacle boundary (depth below the pristine surface where
  :math:`\\phi = 0`) and the over-cut (healthy tissue removed) in colour;
* :func:`plot_pulses`: per-pulse removed-target and over-cut volumes and beam tilt;
* :func:`plot_comparison`: planner versus perpendicular on the same episode.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

_MM, _MM3 = 1e3, 1e9
_DAMAGE_M = 1e-5  # over-cut depth drawn as damage, m (the tissue's damage threshold)


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(figure, path: Path) -> None:
    """Save a figure whole or not at all (temporary name, then os.replace)."""
    path = Path(path)
    temporary = path.with_name(f".{path.stem}.{os.getpid()}.partial.png")
    try:
        figure.savefig(temporary, dpi=110, bbox_inches="tight")
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)
        figure.clf()
        _pyplot().close(figure)


def _window(surgery) -> tuple[slice, slice]:
    """Grid rows and columns around the raster (its footprint plus 2 mm)."""
    tissue = surgery.tissue
    low = surgery.raster[:, :2].min(axis=0) - 2e-3 - 4 * surgery.beam.sigma
    high = surgery.raster[:, :2].max(axis=0) + 2e-3 + 4 * surgery.beam.sigma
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


def _section(axes, surgery, result, row: int, label: str, color: str) -> None:
    tissue = surgery.tissue
    x = (tissue.x - surgery.raster[:, 0].mean()) * _MM
    top = result.pristine[row] * _MM
    surface = result.heights[row] * _MM
    bound = top - boundary_depth(surgery, tissue.x, tissue.y[row : row + 1])[0] * _MM
    axes.plot(x, surface, color=color, lw=1.4, label=f"{label} surface")
    axes.fill_between(x, surface, np.minimum(bound, top), where=surface < bound, color="crimson", alpha=0.55,
                      label=f"{label} over-cut" if label else "over-cut", interpolate=True)
    return x, top, bound


def _depth_map(axes, surgery, result, title: str):
    plt = _pyplot()
    rows, cols = _window(surgery)
    tissue = surgery.tissue
    cx, cy = surgery.raster[:, :2].mean(axis=0)
    extent = [(tissue.x[cols][0] - cx) * _MM, (tissue.x[cols][-1] - cx) * _MM,
              (tissue.y[rows][0] - cy) * _MM, (tissue.y[rows][-1] - cy) * _MM]
    depth = (result.pristine - result.heights)[rows, cols] * _MM
    image = axes.imshow(depth, origin="lower", extent=extent, cmap="viridis")
    bound = boundary_depth(surgery, tissue.x[cols][::3], tissue.y[rows][::3]) * _MM
    lines = axes.contour((tissue.x[cols][::3] - cx) * _MM, (tissue.y[rows][::3] - cy) * _MM, bound,
                         colors="white", linewidths=0.7, levels=6)
    axes.clabel(lines, fontsize=6, fmt="%.1f")
    damaged = result.damage[rows, cols] > _DAMAGE_M
    if damaged.any():
        axes.contourf(damaged.astype(float), levels=[0.5, 1.5], colors=["crimson"], alpha=0.6, extent=extent)
    axes.plot((surgery.raster[:, 0] - cx) * _MM, (surgery.raster[:, 1] - cy) * _MM, ".", color="k", ms=2)
    axes.set_title(title, fontsize=9)
    axes.set_xlabel("x (mm)")
    axes.set_ylabel("y (mm)")
    plt.colorbar(image, ax=axes, label="cut depth (mm)", shrink=0.8)


def _middle_row(surgery) -> int:
    return int(np.argmin(np.abs(surgery.tissue.y - np.median(surgery.raster[:, 1]))))


def plot_cavity(path: Path, surgery, result) -> None:
    """Depth map (boundary depth contours in white, over-cut in red) and the middle cross-section."""
    plt = _pyplot()
    figure, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2))
    _depth_map(left, surgery, result, f"{result.policy}: cut depth, boundary depth (white, mm), over-cut (red)")
    row = _middle_row(surgery)
    x, top, bound = _section(right, surgery, result, row, "", "tab:blue")
    right.plot(x, top, color="0.5", lw=1, ls="--", label="pristine surface")
    right.plot(x, bound, color="k", lw=1.2, label="boundary (phi = 0)")
    rows, cols = _window(surgery)
    right.set_xlim(x[cols][0], x[cols][-1])
    right.set_ylim(top.max() - surgery.scene.config.max_depth * _MM * 0.75, top.max() + 0.3)
    right.set_xlabel("x (mm)")
    right.set_ylabel("z (mm)")
    right.set_title(f"cross-section at y = {(surgery.tissue.y[row] - surgery.raster[:, 1].mean()) * _MM:.1f} mm",
                    fontsize=9)
    right.legend(fontsize=7, loc="lower right")
    _save(figure, path)


def plot_pulses(path: Path, result) -> None:
    """Per-pulse removed-target and over-cut volume (bars) and beam tilt (line)."""
    plt = _pyplot()
    records = result.records
    index = np.array([r.index for r in records])
    target = np.array([r.removed_target_m3 for r in records]) * _MM3
    overcut = np.array([r.overcut_m3 for r in records]) * _MM3
    tilt = np.degrees(np.arccos(np.clip([-r.planned_direction[2] for r in records], -1, 1)))
    figure, axes = plt.subplots(figsize=(9, 3.6))
    axes.bar(index, target, color="tab:green", label="removed target")
    axes.bar(index, overcut, bottom=target, color="crimson", label="over-cut")
    axes.set_xlabel("pulse")
    axes.set_ylabel("volume (mm$^3$)")
    twin = axes.twinx()
    twin.plot(index, tilt, "k.-", lw=0.8, ms=3, label="tilt")
    twin.set_ylabel("beam tilt from vertical (deg)")
    axes.set_title(f"{result.policy}: {target.sum():.2f} mm$^3$ target, {overcut.sum():.3f} mm$^3$ over-cut",
                   fontsize=9)
    handles = axes.get_legend_handles_labels()
    more = twin.get_legend_handles_labels()
    axes.legend(handles[0] + more[0], handles[1] + more[1], fontsize=7, loc="upper right")
    _save(figure, path)


def plot_comparison(path: Path, surgery, planner, perpendicular) -> None:
    """Planner versus perpendicular: both depth maps, both cross-sections, the volume totals."""
    plt = _pyplot()
    figure = plt.figure(figsize=(13, 7.5))
    grid = figure.add_gridspec(2, 3)
    for column, result in enumerate((perpendicular, planner)):
        _depth_map(figure.add_subplot(grid[0, column]), surgery, result, f"{result.policy}: cut depth (mm)")
    section = figure.add_subplot(grid[1, :2])
    row = _middle_row(surgery)
    _section(section, surgery, perpendicular, row, "perpendicular", "tab:orange")
    x, top, bound = _section(section, surgery, planner, row, "planner", "tab:blue")
    section.plot(x, top, color="0.5", lw=1, ls="--", label="pristine surface")
    section.plot(x, bound, color="k", lw=1.2, label="boundary (phi = 0)")
    rows, cols = _window(surgery)
    section.set_xlim(x[cols][0], x[cols][-1])
    section.set_ylim(top.max() - surgery.scene.config.max_depth * _MM * 0.75, top.max() + 0.3)
    section.set_xlabel("x (mm)")
    section.set_ylabel("z (mm)")
    section.set_title(f"cross-section at y = {(surgery.tissue.y[row] - surgery.raster[:, 1].mean()) * _MM:.1f} mm",
                      fontsize=9)
    section.legend(fontsize=7, loc="lower right", ncol=2)
    bars = figure.add_subplot(grid[1, 2])
    names = ("perpendicular", "planner")
    totals = {
        name: (sum(r.removed_target_m3 for r in res.records) * _MM3, sum(r.overcut_m3 for r in res.records) * _MM3)
        for name, res in zip(names, (perpendicular, planner))
    }
    positions = np.arange(2)
    bars.bar(positions - 0.2, [totals[n][0] for n in names], 0.4, color="tab:green", label="removed target")
    over = bars.twinx()
    over.bar(positions + 0.2, [totals[n][1] for n in names], 0.4, color="crimson", label="over-cut")
    bars.set_xticks(positions, names)
    bars.set_ylabel("removed target (mm$^3$)", color="tab:green")
    over.set_ylabel("over-cut (mm$^3$)", color="crimson")
    for k, name in enumerate(names):
        over.annotate(f"{totals[name][1]:.3f}", (k + 0.2, totals[name][1]), ha="center", va="bottom", fontsize=8)
        bars.annotate(f"{totals[name][0]:.1f}", (k - 0.2, totals[name][0]), ha="center", va="bottom", fontsize=8)
    bars.set_title("totals over the episode", fontsize=9)
    figure.suptitle("planner versus perpendicular pulses, same raster and seed", fontsize=11)
    _save(figure, path)
