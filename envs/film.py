"""The episode video: side-by-side frames of a surgery with a caption banner, into an MP4."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lasersim.envs.surgery import LaserSurgery

FRAME_SIZE = (640, 480)
"""Size of each of the two views in the video, pixels (the frame is twice as wide)."""


class EpisodeFilm:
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
