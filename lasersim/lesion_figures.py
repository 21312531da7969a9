"""``lasersim lesions``: draw the lesions of a split, one PNG each plus a gallery of all, written whole or not at all.

Each lesion is tabled by :class:`~lasersim.resection_metrics.ResectionGrid` on a
:data:`FIGURE_PITCH` grid over :data:`FIGURE_HALF_EXTENT` of the origin; its figure shows the
footprint (reach > :data:`~lasersim.lesion_generators.FOOTPRINT_DEPTH`), the depth map of the
reachable target, and the depth of critical structures. matplotlib is imported here only
when drawing.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from lasersim.lesion import Lesion
from lasersim.lesion_splits import split_lesions
from lasersim.output_folder import staged_output_folder
from lasersim.resection_metrics import ResectionGrid
from lasersim.units import M_PER_MM, MM_PER_M

FIGURE_HALF_EXTENT = 8.0 * M_PER_MM
"""Half side of the square drawn, metres."""
FIGURE_PITCH = 0.15 * M_PER_MM
"""Grid pitch of the depth maps, metres."""


def lesion_maps(lesion: Lesion) -> tuple[np.ndarray, ResectionGrid]:
    """Return the grid axis (mm) and the lesion's :class:`ResectionGrid` on the figure grid (flat pristine surface)."""
    axis = np.arange(-FIGURE_HALF_EXTENT, FIGURE_HALF_EXTENT + 0.5 * FIGURE_PITCH, FIGURE_PITCH)
    return axis * MM_PER_M, ResectionGrid(axis, axis, np.zeros((len(axis), len(axis))), lesion)


def _draw(axes_row, name: str, axis_mm: np.ndarray, grid: ResectionGrid) -> None:
    extent = (axis_mm[0], axis_mm[-1], axis_mm[0], axis_mm[-1])
    depth_mm = np.where(grid.footprint, grid.reach * MM_PER_M, np.nan)
    critical_mm = grid.critical_depth() * MM_PER_M
    panels = (("footprint", grid.footprint.astype(float), "Greys", (0, 1)),
              ("depth (mm)", depth_mm, "viridis", (0, 3)),
              ("critical depth (mm)", critical_mm, "magma", (0, 6)))
    for ax, (title, image, cmap, limits) in zip(axes_row, panels):
        shown = ax.imshow(image, origin="lower", extent=extent, cmap=cmap, vmin=limits[0], vmax=limits[1])
        if title != "footprint":
            ax.figure.colorbar(shown, ax=ax, shrink=0.8)
        ax.contour(axis_mm, axis_mm, grid.footprint.astype(float), [0.5], colors="C1", linewidths=0.8)
        ax.set_title(f"{name}: {title}", fontsize=8)
        ax.set_xlabel("x (mm)", fontsize=7)
        ax.set_ylabel("y (mm)", fontsize=7)
        ax.tick_params(labelsize=6)


def run(args: argparse.Namespace) -> int:
    """Entry point of ``lasersim lesions --split S [--count N] [--seed K] --out DIR``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lesions = split_lesions(args.split, args.count, args.seed)
    summary = []
    gallery, cells = plt.subplots(int(np.ceil(len(lesions) / 6)), 6, figsize=(15, 2.6 * np.ceil(len(lesions) / 6)),
                                  squeeze=False)
    outputs = {f"{name}.png" for name, _ in lesions} | {"gallery.png", "lesions.json"}
    with staged_output_folder(Path(args.out), outputs) as staging:
        for k, (name, lesion) in enumerate(lesions):
            axis_mm, grid = lesion_maps(lesion)
            figure, row = plt.subplots(1, 3, figsize=(11, 3.2))
            _draw(row, name, axis_mm, grid)
            figure.tight_layout()
            figure.savefig(staging / f"{name}.png", dpi=90)
            plt.close(figure)
            ax = cells.flat[k]
            depth_mm = np.where(grid.footprint, grid.reach * MM_PER_M, np.nan)
            ax.imshow(depth_mm, origin="lower", cmap="viridis", vmin=0.0, vmax=3.0,
                      extent=(axis_mm[0], axis_mm[-1], axis_mm[0], axis_mm[-1]))
            critical = grid.critical_depth()
            if np.isfinite(critical).any():
                ax.contourf(axis_mm, axis_mm, np.isfinite(critical).astype(float), [0.5, 1.5], colors="red", alpha=0.5)
            ax.set_title(f"{name} ({grid.target_mm3:.1f} mm$^3$)", fontsize=8)
            ax.set_xticks([])
            ax.set_yticks([])
            summary.append({"name": name, "target_mm3": grid.target_mm3,
                            "unreachable_target_mm3": grid.unreachable_target_mm3,
                            "max_depth_mm": float(grid.reach.max() * MM_PER_M)})
        for ax in cells.flat[len(lesions):]:
            ax.axis("off")
        gallery.suptitle(f"lasersim {args.split} lesions: reachable depth 0-3 mm (viridis), critical tubes (red), "
                         f"{FIGURE_HALF_EXTENT * 2 * MM_PER_M:.0f} mm squares")
        gallery.tight_layout()
        gallery.savefig(staging / "gallery.png", dpi=80)
        plt.close(gallery)
        (staging / "lesions.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(f"wrote {len(lesions)} lesions to {args.out}")
    return 0

