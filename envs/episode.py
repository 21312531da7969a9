r"""``lasersim episode``: one surgical episode in MuJoCo, its metrics, plots and video.

:func:`run_episode` fires the raster of a :class:`~lasersim.envs.surgery.LaserSurgery`
with one policy (``"planner"``: the paper's orientation planner on the current surface;
``"perpendicular"``: :math:`\theta = 0`), optionally filming it, and returns an
:class:`EpisodeResult`; :func:`episode_metrics` summarises it. :func:`run` is the command:

``lasersim episode [--config FILE] [--policy perpendicular|planner] --out DIR [--video]
[--compare] [--seed N]`` writes into ``DIR``

* ``metrics.json``: ``n_pulses``, ``beam_angle_error_deg_median``, ``center_error_mm_median``
  (delivered versus planned beam, medians over the pulses), ``removed_mm3``,
  ``removed_target_mm3``, ``overcut_mm3``, ``ik_failures``, ``wall_s``, timings, ``policy``,
  ``seed`` and the full ``config``;
* ``pulses.csv``: one row per pulse (planned and delivered beam, errors, volumes, timings);
* ``cavity.png`` (cross-section and depth map with the boundary and the damage) and
  ``pulses.png`` (per-pulse volumes and tilt);
* with ``--video``: ``video.mp4``, H.264 at 30 fps, the wide and close-up views side by
  side: the arm moving between pulses (frames every 17 physics steps, ~30 per simulated
  second), then the beam drawn over the fresh crater, over-cut coloured;
* with ``--compare``: the other policy is run too (headless, same seed):
  ``comparison.json`` and ``comparison.png`` (planner versus perpendicular).

``pulses_off_center`` counts pulses delivered more than 0.1 mm from their planned centre: a
steeply tilted beam can meet a crater ridge before the centre (what is carved is what was
delivered). ``ik_failures`` counts pulses whose IK stopped short of its tight tolerance (1 um, 1e-5 rad)
but within the delivery tolerance (:data:`DELIVERY_POSITION_TOL`, :data:`DELIVERY_ANGLE_TOL`:
0.1 mm, 0.1 deg); a pulse beyond it is out of reach and ends the episode with an error.

Everything is written into a temporary folder next to ``DIR`` and moved in only when the
episode succeeded: on an error (unknown config key, target off the tissue, a beam pose
out of reach: exit code 2) nothing is left in ``DIR``.
"""

from __future__ import annotations

import csv
import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lasersim.envs.output_folder import staged_output_folder
from lasersim.envs.surgery import POLICIES, EpisodeConfig, LaserSurgery, PulseRecord
from lasersim.errors import ConfigError, UnreachablePoseError
from lasersim.units import MM3_PER_M3, MM_PER_M

FRAME_SIZE = (640, 480)
"""Size of each of the two views in the video, pixels (the frame is twice as wide)."""

FIRING_FRAMES = 3
"""Video frames with the beam drawn after each pulse (0.1 s at 30 fps)."""

DELIVERY_POSITION_TOL = 1e-4
"""A pulse whose IK leaves the laser farther than this from its pose is out of reach, m (0.1 mm)."""

DELIVERY_ANGLE_TOL = np.radians(0.1)
"""... or whose beam is off by more than this, rad (0.1 deg)."""



@dataclass
class EpisodeResult:
    """A finished episode: its pulses, final surface and cost.

    Attributes:
        policy: ``"planner"`` or ``"perpendicular"``.
        seed: The reset seed.
        records: One :class:`PulseRecord` per pulse.
        heights: (nrow, ncol) final surface, m.
        pristine: (nrow, ncol) surface before the first pulse, m.
        damaged: (nrow, ncol) cells whose accumulated over-cut exceeds the tissue's damage threshold.
        wall_s: Wall time of the pulses (planning, IK, arm, ablation; and filming), s.
        frames: Video frames written.
    """

    policy: str
    seed: int
    records: list[PulseRecord]
    heights: np.ndarray
    pristine: np.ndarray
    damaged: np.ndarray
    wall_s: float
    frames: int = 0


def run_episode(
    surgery: LaserSurgery,
    policy: str,
    seed: int = 0,
    *,
    frame: Callable[[bool], None] | None = None,
    progress: bool = False,
) -> EpisodeResult:
    """Reset ``surgery`` with ``seed`` and fire its whole raster with ``policy``.

    Args:
        surgery: The episode's surgery (reset here).
        policy: ``"planner"`` or ``"perpendicular"``.
        seed: Reset seed.
        frame: Called with ``firing`` (False while the arm moves, True for
            :data:`FIRING_FRAMES` calls after each pulse) to grab a video frame.
        progress: Show a tqdm progress bar on stderr, if stderr is a terminal (in a log
            the bar would share its line with the next message).

    Raises:
        ConfigError: an unknown policy (from :meth:`LaserSurgery.plan`, at the first pulse).
        UnreachablePoseError: a pulse the arm cannot deliver within 0.1 mm and 0.1 deg.
    """
    from tqdm import tqdm

    surgery.reset(seed=seed)
    on_frame = None if frame is None else (lambda data: frame(False))
    records: list[PulseRecord] = []
    start = time.perf_counter()
    with tqdm(total=surgery.n_pulses, desc=f"episode ({policy})", unit="pulse", file=sys.stderr,
              disable=not (progress and sys.stderr.isatty()), leave=False) as bar:
        while not surgery.done:
            record = surgery.fire(surgery.plan(policy), on_frame=on_frame)
            ik = record.ik
            if not ik.converged and (
                ik.position_error_m > DELIVERY_POSITION_TOL or ik.angle_error_rad > DELIVERY_ANGLE_TOL
            ):
                raise UnreachablePoseError(
                    f"beam pose of pulse {record.index} out of reach: centre "
                    f"{np.round(record.planned_center * MM_PER_M, 3).tolist()} mm, direction "
                    f"{np.round(record.planned_direction, 4).tolist()}; the IK leaves "
                    f"{ik.position_error_mm:.3f} mm and {ik.angle_error_deg:.3f} deg",
                    ik.position_error_m,
                    ik.angle_error_rad,
                )
            records.append(record)
            if frame is not None:
                for _ in range(FIRING_FRAMES):
                    frame(True)
            bar.update()
    tissue = surgery.tissue
    return EpisodeResult(
        policy=policy,
        seed=seed,
        records=records,
        heights=tissue.heights.copy(),
        pristine=tissue.pristine.copy(),
        damaged=tissue.damage_mask,
        wall_s=time.perf_counter() - start,
    )


def _median(values) -> float:
    return float(np.median(values)) if len(values) else 0.0


def episode_metrics(result: EpisodeResult, config: EpisodeConfig, cell_area_m2: float) -> dict:
    """Summary of an episode: the keys of the module docstring (mm, mm^3, deg, s)."""
    records = result.records
    angle_deg = [np.degrees(r.beam_angle_error_rad) for r in records]
    center_mm = [r.center_error_m * MM_PER_M for r in records]
    tilt_deg = [np.degrees(r.tilt_rad) for r in records]
    timings = {key: [r.timings[key] for r in records] for key in ("plan_s", "ik_s", "settle_s", "ablate_s")}
    return {
        "policy": result.policy,
        "seed": result.seed,
        "n_pulses": len(records),
        "beam_angle_error_deg_median": _median(angle_deg),
        "beam_angle_error_deg_max": float(max(angle_deg, default=0.0)),
        "center_error_mm_median": _median(center_mm),
        "center_error_mm_max": float(max(center_mm, default=0.0)),
        "pulses_off_center": sum(error > DELIVERY_POSITION_TOL * MM_PER_M for error in center_mm),
        "removed_mm3": sum(r.removed_m3 for r in records) * MM3_PER_M3,
        "removed_target_mm3": sum(r.removed_target_m3 for r in records) * MM3_PER_M3,
        "overcut_mm3": sum(r.overcut_m3 for r in records) * MM3_PER_M3,
        "damaged_area_mm2": float(result.damaged.sum() * cell_area_m2 * MM_PER_M**2),
        "max_depth_mm": float((result.pristine - result.heights).max() * MM_PER_M),
        "tilt_deg_median": _median(tilt_deg),
        "tilt_deg_max": float(max(tilt_deg, default=0.0)),
        "contour_cost_mm_mean": float(np.mean([r.contour_cost_m for r in records]) * MM_PER_M) if records else 0.0,
        "ik_failures": sum(not r.ik.converged for r in records),
        "ik_iterations_mean": float(np.mean([r.ik.iterations for r in records])) if records else 0.0,
        "settle_steps_mean": float(np.mean([r.settle_steps for r in records])) if records else 0.0,
        "unsettled_moves": sum(not r.settled for r in records),
        **{f"{key[:-2]}_ms_mean": float(np.mean(values) * 1e3) if values else 0.0 for key, values in timings.items()},
        "pulses_per_s": len(records) / result.wall_s if result.wall_s > 0 else 0.0,
        "wall_s": result.wall_s,
        "video_frames": result.frames,
        "config": config.to_dict(),
    }


_CSV_COLUMNS = (
    "index", "planned_x_mm", "planned_y_mm", "planned_z_mm", "theta_x_deg", "theta_y_deg", "theta_z_deg",
    "tilt_deg", "delivered_x_mm", "delivered_y_mm", "delivered_z_mm", "beam_angle_error_deg", "center_error_mm",
    "ik_converged", "ik_iterations", "ik_position_error_mm", "ik_angle_error_deg", "settle_steps",
    "removed_mm3", "removed_target_mm3", "overcut_mm3", "contour_cost_mm", "plan_ms", "ik_ms", "settle_ms",
    "ablate_ms",
)


def write_pulses_csv(path: Path, records: list[PulseRecord]) -> None:
    """One row per pulse, the columns of :data:`_CSV_COLUMNS` (mm, mm^3, deg, ms)."""
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(_CSV_COLUMNS)
        for r in records:
            theta = np.degrees(r.planned_theta)
            writer.writerow([
                r.index, *(r.planned_center * MM_PER_M), *theta,
                np.degrees(r.tilt_rad),
                *(r.delivered_center * MM_PER_M), np.degrees(r.beam_angle_error_rad), r.center_error_m * MM_PER_M,
                int(r.ik.converged), r.ik.iterations, r.ik.position_error_mm, r.ik.angle_error_deg, r.settle_steps,
                r.removed_m3 * MM3_PER_M3, r.removed_target_m3 * MM3_PER_M3, r.overcut_m3 * MM3_PER_M3,
                r.contour_cost_m * MM_PER_M,
                *(r.timings[key] * 1e3 for key in ("plan_s", "ik_s", "settle_s", "ablate_s")),
            ])


class _Film:
    """Video frames of a surgery into a :class:`~lasersim.envs.video.VideoWriter`, with a caption banner.

    The banner (top 22 px) names the policy, the pulse and the running removed-target and
    over-cut volumes; drawn with Pillow (a dependency of imageio and matplotlib).
    """

    BANNER = 22

    def __init__(self, surgery: LaserSurgery, path: Path, policy: str) -> None:
        from PIL import ImageFont

        from lasersim.envs.video import VideoWriter

        self.surgery = surgery
        self.policy = policy
        self.video = VideoWriter(path, (2 * FRAME_SIZE[0], FRAME_SIZE[1]))
        try:
            self.font = ImageFont.load_default(size=15)
        except (TypeError, OSError):  # Pillow without FreeType: the small bitmap font
            self.font = ImageFont.load_default()

    def _caption(self, frame: np.ndarray, firing: bool) -> np.ndarray:
        from PIL import Image, ImageDraw

        surgery = self.surgery
        totals = surgery.tissue.totals
        shown = surgery.pulse_index if firing else surgery.pulse_index + 1
        text = (
            f"{self.policy}   pulse {min(shown, surgery.n_pulses)}/{surgery.n_pulses}"
            f"{'  FIRING' if firing else '  moving'}   removed target {totals.removed_target_mm3:7.2f} mm3"
            f"   over-cut (healthy) {totals.overcut_mm3:6.3f} mm3"
        )
        banner = Image.new("RGB", (frame.shape[1], self.BANNER), (16, 16, 16))
        draw = ImageDraw.Draw(banner)
        draw.text((8, 3), text, font=self.font, fill=(255, 235, 120) if firing else (235, 235, 235))
        draw.text((FRAME_SIZE[0] + FRAME_SIZE[0] - 150, 3), "close-up", font=self.font, fill=(170, 170, 170))
        frame[: self.BANNER] = np.asarray(banner)
        return frame

    def __call__(self, firing: bool) -> None:
        frame = self.surgery.render("side_by_side", firing=firing)
        self.video.append(self._caption(frame, firing))


def run(args) -> int:
    """The ``lasersim episode`` command (arguments in :mod:`lasersim.cli`); returns the exit code."""
    from lasersim.envs.plots import plot_cavity, plot_comparison, plot_pulses

    config = EpisodeConfig.from_json(args.config) if args.config else EpisodeConfig.default()
    if args.policy not in POLICIES:
        raise ConfigError(f"unknown policy {args.policy!r}; known: {', '.join(POLICIES)}")
    out = Path(args.out)
    with staged_output_folder(out) as staging:
        surgery = LaserSurgery(config, render=FRAME_SIZE if args.video else False)
        try:
            film = _Film(surgery, staging / "video.mp4", args.policy) if args.video else None
            try:
                result = run_episode(surgery, args.policy, args.seed, frame=film, progress=True)
            except BaseException:
                if film is not None:
                    film.video.abort()
                raise
            if film is not None:
                film.video.close()
                result.frames = film.video.frames
            metrics = episode_metrics(result, config, surgery.tissue.cell_area)
            (staging / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n", encoding="utf-8")
            write_pulses_csv(staging / "pulses.csv", result.records)
            plot_cavity(staging / "cavity.png", surgery, result)
            plot_pulses(staging / "pulses.png", result)
            results = {args.policy: (result, metrics)}
            if getattr(args, "compare", False):
                other = POLICIES[1 - POLICIES.index(args.policy)]
                other_result = run_episode(surgery, other, args.seed, progress=True)
                results[other] = (other_result, episode_metrics(other_result, config, surgery.tissue.cell_area))
                summary = comparison_summary(results["planner"][1], results["perpendicular"][1])
                (staging / "comparison.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
                plot_comparison(staging / "comparison.png", surgery, results["planner"][0], results["perpendicular"][0])
        finally:
            surgery.close()
    print(_summary_line(metrics, out))
    if getattr(args, "compare", False):
        print(json.dumps(summary))
    return 0


def comparison_summary(planner: dict, perpendicular: dict) -> dict:
    """Planner versus perpendicular on the same episode: volumes and their ratios."""
    keys = ("n_pulses", "removed_mm3", "removed_target_mm3", "overcut_mm3", "damaged_area_mm2",
            "beam_angle_error_deg_median", "center_error_mm_median", "pulses_off_center", "ik_failures",
            "tilt_deg_median")
    return {
        "planner": {key: planner[key] for key in keys},
        "perpendicular": {key: perpendicular[key] for key in keys},
        "overcut_ratio": planner["overcut_mm3"] / perpendicular["overcut_mm3"]
        if perpendicular["overcut_mm3"] > 0 else float("inf"),
        "removed_target_ratio": planner["removed_target_mm3"] / perpendicular["removed_target_mm3"]
        if perpendicular["removed_target_mm3"] > 0 else float("inf"),
    }


def _summary_line(metrics: dict, out: Path) -> str:
    return (
        f"{metrics['policy']}: {metrics['n_pulses']} pulses, removed target {metrics['removed_target_mm3']:.3f} mm^3, "
        f"over-cut {metrics['overcut_mm3']:.4f} mm^3, beam error {metrics['beam_angle_error_deg_median']:.2e} deg, "
        f"centre error {metrics['center_error_mm_median']:.2e} mm, {metrics['ik_failures']} IK failures, "
        f"{metrics['wall_s']:.1f} s -> {out}"
    )
