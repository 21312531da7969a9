"""The benchmark's figures: completeness against over-cut per episode and lesion, and a grid of final cross-sections.

:func:`plot_tradeoff` (``completeness_overcut.png``) has one panel per lesion, one point per
episode (colour and marker: the policy): completeness (x, from the tenth below the lowest) against over-cut as a fraction of the
target volume (y, symmetric-log: linear below :data:`OVERCUT_LINEAR`, so a clean margin at 0 and a
raster's 2 x the target are both readable).
:func:`plot_sections` (``sections.png``) has a row per lesion and a
column per policy: the cross-section through the lesion's middle row after the first seed's
episode (pristine surface, boundary of the reachable target, final surface; tissue frame, mm).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

MARKERS = "osD^vP*Xh<>"
OVERCUT_LINEAR = 1e-3
"""Over-cut fraction below which the trade-off figure's y axis is linear."""


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_tradeoff(path: Path, episodes: Sequence[dict], policies: Sequence[str], lesions: Sequence[str]) -> None:
    """Write the completeness / over-cut figure of the module docstring to ``path`` (PNG)."""
    plt = _pyplot()
    columns = min(6, len(lesions))
    rows = math.ceil(len(lesions) / columns)
    figure, axes = plt.subplots(rows, columns, figsize=(2.8 * columns, 2.4 * rows + 0.6), squeeze=False)
    ran = [e["completeness"] for e in episodes if e["status"] == "ok"]
    left = math.floor(10.0 * min(ran, default=0.0)) / 10.0  # every panel from the same tenth below the worst
    for ax, lesion in zip(axes.flat, lesions):
        for i, policy in enumerate(policies):
            points = [(e["completeness"], e["overcut_fraction"]) for e in episodes
                      if e["policy"] == policy and e["lesion"] == lesion and e["status"] == "ok"]
            if points:
                x, y = zip(*points)
                ax.scatter(x, y, s=18, marker=MARKERS[i % len(MARKERS)], color=f"C{i}", label=policy)
        ax.set_yscale("symlog", linthresh=OVERCUT_LINEAR)
        ax.set_ylim(bottom=0.0)
        ax.set_xlim(left - 0.02, 1.02)
        ax.set_title(lesion, fontsize=9)
        ax.tick_params(labelsize=7)
    for ax in axes.flat[len(lesions):]:
        ax.axis("off")
    for ax in axes[-1]:
        ax.set_xlabel("completeness", fontsize=8)
    for ax in axes[:, 0]:
        ax.set_ylabel("over-cut / target", fontsize=8)
    handles = [plt.Line2D([], [], linestyle="", marker=MARKERS[i % len(MARKERS)], color=f"C{i}")
               for i in range(len(policies))]
    figure.legend(handles, policies, loc="upper center", ncol=min(len(policies), 6), fontsize=8)
    figure.tight_layout(rect=(0, 0, 1, 1 - 0.5 / figure.get_figheight()))
    figure.savefig(path, dpi=90)
    plt.close(figure)


def plot_sections(path: Path, sections: dict[tuple[str, str], dict | None], policies: Sequence[str],
                  lesions: Sequence[str]) -> None:
    """Write the grid of final cross-sections; ``sections[(policy, lesion)]`` is a task's section or None (failed)."""
    plt = _pyplot()
    figure, axes = plt.subplots(len(lesions), len(policies), figsize=(3.0 * len(policies), 1.9 * len(lesions)),
                                squeeze=False, sharex="row", sharey="row")
    for r, lesion in enumerate(lesions):
        for c, policy in enumerate(policies):
            ax, section = axes[r, c], sections.get((policy, lesion))
            if section is None:
                ax.text(0.5, 0.5, "episode failed", ha="center", va="center", transform=ax.transAxes)
            else:
                x = section["x_mm"]
                ax.plot(x, section["pristine_mm"], color="0.6", lw=1, label="pristine")
                ax.plot(x, section["boundary_mm"], "k--", lw=1, label="boundary")
                ax.plot(x, section["final_mm"], color="tab:red", lw=1.2, label="final")
            ax.tick_params(labelsize=7)
            if r == 0:
                ax.set_title(policy, fontsize=9)
            if c == 0:
                ax.set_ylabel(f"{lesion}\nz (mm)", fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("x (mm)", fontsize=8)
    axes[0, 0].legend(fontsize=6, loc="lower left")
    figure.tight_layout()
    figure.savefig(path, dpi=80)
    plt.close(figure)


__all__ = ["plot_sections", "plot_tradeoff"]
