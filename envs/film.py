"""The episode video: side-by-side frames of a surgery with a caption banner and a cross-section inset, into an MP4.

Reusable by any episode runner built on :class:`~lasersim.envs.surgery.LaserSurgery`:
:class:`EpisodeFilm` is called with ``firing`` for every frame; :func:`pulse_section`
(the section through a pulse), :func:`caption` (the banner's text) and
:mod:`lasersim.envs.cross_section` (the inset) are the pieces; :func:`episode_still` is one
frame of an episode's video (the README's stills).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from lasersim.envs.cross_section import paste, section_inset
from lasersim.envs.surgery import LaserSurgery
from lasersim.envs.tissue_colours import colormap_table
from lasersim.errors import ConfigError

FRAME_SIZE = (640, 480)
"""Size of each of the two views in the video, pixels (the frame is twice as wide)."""

INSET_SIZE = (112, 256)
"""Cross-section inset (height, width) in the close-up view, pixels."""


def pulse_section(
    surgery: LaserSurgery, index: int, boundaries: dict[int, np.ndarray] | None = None
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """The section along x through raster pulse ``index``, over the work patch's columns (all without one).

    Args:
        surgery: The surgery.
        index: Raster pulse.
        boundaries: Cache of boundary depths by grid row (the target field does not change).

    Returns:
        (the section's y, x (n,) m, surface cut depth (n,) m, boundary depth (n,) m or NaN).
    """
    from lasersim.envs.plots import boundary_depth

    tissue = surgery.tissue
    row = int(np.argmin(np.abs(tissue.y - surgery.raster[index, 1])))
    work = surgery.scene.config.work_nodes()
    cols = slice(None) if work is None else work[1]
    x = tissue.x[cols]
    boundaries = {} if boundaries is None else boundaries
    if row not in boundaries:
        boundaries[row] = boundary_depth(surgery, x, tissue.y[row : row + 1])[0]
    return tissue.y[row], x, tissue.pristine[row, cols] - tissue.heights[row, cols], boundaries[row]


def caption(
    surgery: LaserSurgery, policy: str, firing: bool, target_m3: float | None = None,
    metrics: Mapping[str, float] | None = None,
) -> str:
    """The banner's text: policy, pulse count, completeness and over-cut.

    Args:
        surgery: The surgery filmed.
        policy: Its policy's name.
        firing: The current pulse is firing (counted), else the arm moves to the next one.
        target_m3: A raster episode's target volume: completeness is removed target over it
            (None: the removed target and its share of all removed tissue only).
        metrics: A resection's metrics (:attr:`lasersim.envs.resection_task.ResectionTask.metrics`:
            ``n_pulses``, ``completeness``, ``overcut_mm3``, ``overcut_fraction``) and its pulse
            ``budget``: the pulse is counted against the budget, completeness and over-cut are
            those metrics (as ``metrics.json`` reports them); None: a raster episode's.

    The pulse shown is the one firing, or while the arm moves the next one.
    """
    state = "FIRING" if firing else "moving"
    if metrics is not None:
        shown = min(int(metrics["n_pulses"]) + (0 if firing else 1), int(metrics["budget"]))
        return (
            f"{policy}   pulse {shown} (budget {int(metrics['budget'])})  {state}"
            f"   completeness {100 * metrics['completeness']:5.1f} %"
            f"   over-cut {metrics['overcut_mm3']:6.3f} mm3 ({100 * metrics['overcut_fraction']:.1f} % of the target)"
        )
    shown = min(surgery.pulse_index if firing else surgery.pulse_index + 1, surgery.n_pulses)
    totals = surgery.tissue.totals
    share = 100 * totals.removed_target / totals.removed if totals.removed > 0 else 0.0
    complete = "" if target_m3 is None else f" = {100 * totals.removed_target / target_m3:5.1f} % of the target"
    return (
        f"{policy}   pulse {shown} of {surgery.n_pulses}  {state}"
        f"   removed target {totals.removed_target_mm3:6.2f} mm3 ({share:4.1f} % of removed){complete}"
        f"   over-cut {totals.overcut_mm3:6.3f} mm3"
    )


class EpisodeFilm:
    """Video frames of a surgery into a :class:`~lasersim.envs.video.VideoWriter`.

    Each frame: wide | close-up (:meth:`LaserSurgery.render`), a banner (top
    :attr:`BANNER` px: :func:`caption`, the cut-depth colour bar, the section's y), and in
    the close-up's lower left the cross-section through the current pulse (the one fired
    while ``firing``, else the next). Text drawn with Pillow (a dependency of imageio and
    matplotlib); the inset with numpy.

    Args:
        surgery: The surgery being filmed (made with ``render=FRAME_SIZE``).
        path: The MP4 to write; None: no video (:meth:`frame` only).
        policy: Named in the banner.
        target_m3: Target volume for the completeness figure; None: not shown.
        metrics: For a resection: returns the task's current metrics and its ``budget`` (:func:`caption`);
            None: a raster episode.
    """

    BANNER = 40

    def __init__(
        self, surgery: LaserSurgery, path: Path | None, policy: str, target_m3: float | None = None,
        metrics: Callable[[], Mapping[str, float]] | None = None,
    ) -> None:
        from PIL import ImageFont

        from lasersim.envs.video import VideoWriter

        self.surgery = surgery
        self.policy = policy
        self.target_m3 = target_m3
        self.metrics = metrics
        self.video = None if path is None else VideoWriter(path, (2 * FRAME_SIZE[0], FRAME_SIZE[1]))
        self._boundaries: dict[int, np.ndarray] = {}  # grid row -> boundary depth (the field is fixed)
        # The last inset and banner, re-used while their inputs stay (the frames of one arm move).
        self._inset: tuple[tuple, tuple[np.ndarray, float]] | None = None
        self._banner: tuple[tuple[str, str], np.ndarray] | None = None
        try:
            self.font = ImageFont.load_default(size=13)
        except (TypeError, OSError):  # Pillow without FreeType: the small bitmap font
            self.font = ImageFont.load_default()

    def inset(self, firing: bool) -> tuple[np.ndarray, float]:
        """The cross-section inset of the current pulse and the section's y about the raster centre, m."""
        surgery = self.surgery
        index = min(max(surgery.pulse_index - 1 if firing else surgery.pulse_index, 0), surgery.n_pulses - 1)
        key = (index, surgery.tissue.n_pulses, id(surgery.tissue), float(surgery.raster[index, 0]))
        if self._inset is None or self._inset[0] != key:
            y, x, surface, boundary = pulse_section(surgery, index, self._boundaries)
            image = section_inset(
                x, surface, boundary, depth_range_m=surgery.renderer.depth_range_m, size=INSET_SIZE,
                pulse_x_m=surgery.raster[index, 0],
            )
            self._inset = key, (image, y - surgery.raster[:, 1].mean())
        return self._inset[1]

    def banner(self, firing: bool, section_y: float) -> np.ndarray:
        """The banner, (:attr:`BANNER`, 2 * FRAME_SIZE[0], 3) uint8: :func:`caption`, the colour bar and the legend."""
        from PIL import Image, ImageDraw

        metrics = None if self.metrics is None else self.metrics()
        text = caption(self.surgery, self.policy, firing, self.target_m3, metrics)
        depth_mm = self.surgery.renderer.depth_range_m * 1e3
        legend = (
            f"0-{depth_mm:g} mm deep | crimson over-cut | white critical | "
            f"inset: y {section_y * 1e3:+.1f} mm, surface, boundary"
        )
        if self._banner is None or self._banner[0] != (text, legend):
            banner = Image.new("RGB", (2 * FRAME_SIZE[0], self.BANNER), (16, 16, 16))
            draw = ImageDraw.Draw(banner)
            draw.text((8, 3), text, font=self.font, fill=(255, 235, 120) if firing else (235, 235, 235))
            draw.text((FRAME_SIZE[0] + 112, 21), legend, font=self.font, fill=(190, 190, 190))
            draw.text((8, 21), "wide", font=self.font, fill=(150, 150, 150))
            image = np.asarray(banner).copy()
            bar = colormap_table()[np.linspace(0, 255, 96).astype(int)]
            image[24:34, FRAME_SIZE[0] + 8 : FRAME_SIZE[0] + 8 + bar.shape[0]] = bar
            self._banner = (text, legend), image
        return self._banner[1]

    def frame(self, firing: bool) -> np.ndarray:
        """One video frame, (FRAME_SIZE[1], 2 * FRAME_SIZE[0], 3) uint8."""
        frame = self.surgery.render("side_by_side", firing=firing)
        inset, section_y = self.inset(firing)
        height, width = inset.shape[:2]
        paste(frame, inset, FRAME_SIZE[1] - height - 8, FRAME_SIZE[0] + 8)
        frame[: self.BANNER] = self.banner(firing, section_y)
        return frame

    def __call__(self, firing: bool) -> None:
        self.video.append(self.frame(firing))


def episode_still(config=None, policy: str = "planner", pulse: int = 31, seed: int = 0, arm: str = "physics") -> np.ndarray:
    """The first frame of an episode's video showing ``pulse`` (1-based, as the banner counts) firing.

    Args:
        config: The episode (:func:`~lasersim.envs.episode_config.episode_config`; None: the default).
        policy: Its policy. pulse: Which pulse. seed: Reset seed. arm: ``"physics"`` or ``"kinematic"``.

    Returns:
        (FRAME_SIZE[1], 2 * FRAME_SIZE[0], 3) uint8.
    """
    from lasersim.envs.episode import run_episode

    surgery = LaserSurgery(config, arm=arm, render=FRAME_SIZE)
    try:
        film, stills = EpisodeFilm(surgery, None, policy), []

        def grab(firing: bool) -> None:
            if firing and surgery.pulse_index == pulse and not stills:
                stills.append(film.frame(True))

        run_episode(surgery, policy, seed, frame=grab)
    finally:
        surgery.close()
    if not stills:
        raise ConfigError(f"pulse must be in 1..{surgery.n_pulses}, got {pulse}")
    return stills[0]
