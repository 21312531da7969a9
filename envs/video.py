"""MP4 video (H.264, yuv420p, 30 fps by default) written whole or not at all.

Frames go to ffmpeg (through ``imageio-ffmpeg``) into a temporary file next to the
target; :meth:`VideoWriter.close` finishes the stream and renames it onto the target
(``os.replace``, atomic on one file system), :meth:`VideoWriter.abort` (or an exception
inside a ``with`` block) deletes it. A reader never sees a half-written video.

Example::

    with VideoWriter("out/video.mp4", (1280, 480)) as video:
        for frame in frames:  # (480, 1280, 3) uint8
            video.append(frame)
"""

from __future__ import annotations

import os
from pathlib import Path

import imageio_ffmpeg
import numpy as np

from lasersim.errors import ParameterError, ShapeError
from lasersim.signals import deferred_signals

_MACRO_BLOCK = 16  # H.264 macro-block: frame sides must be multiples of it (no resampling)


class VideoWriter:
    """H.264 MP4 writer with atomic completion.

    Args:
        path: Target file (its folder must exist).
        size: Frame ``(width, height)`` in pixels, each a positive multiple of 16.
        fps: Frames per second.
        quality: ffmpeg/imageio quality 0-10 (10 best).

    Raises:
        ParameterError: a frame size that is not a multiple of 16, a bad fps or quality,
            a missing folder.
    """

    def __init__(self, path: str | os.PathLike, size: tuple[int, int], fps: int = 30, quality: float = 7) -> None:
        width, height = (int(v) for v in size)
        if width <= 0 or height <= 0 or width % _MACRO_BLOCK or height % _MACRO_BLOCK:
            raise ParameterError(f"frame size must be positive multiples of {_MACRO_BLOCK}, got {size}")
        if not 1 <= int(fps) <= 240 or not 0 <= quality <= 10:
            raise ParameterError(f"fps must be in [1, 240] and quality in [0, 10], got {fps} and {quality}")
        self.path = Path(path)
        if not self.path.parent.is_dir():
            raise ParameterError(f"folder {self.path.parent} does not exist")
        self.size = (width, height)
        self.fps = int(fps)
        self.frames = 0
        self._temporary = self.path.with_name(f".{self.path.stem}.{os.getpid()}.partial.mp4")
        self._writer = imageio_ffmpeg.write_frames(
            str(self._temporary),
            self.size,
            fps=self.fps,
            codec="libx264",
            pix_fmt_out="yuv420p",
            quality=quality,
            macro_block_size=_MACRO_BLOCK,
            ffmpeg_log_level="error",
        )
        self._writer.send(None)  # start ffmpeg

    def append(self, frame) -> None:
        """Add one RGB frame, (height, width, 3) uint8."""
        if self._writer is None:
            raise ParameterError("the video is closed")
        array = np.asarray(frame)
        if array.shape != (self.size[1], self.size[0], 3) or array.dtype != np.uint8:
            raise ShapeError(
                f"frame must be ({self.size[1]}, {self.size[0]}, 3) uint8, got {array.shape} {array.dtype}"
            )
        with deferred_signals():  # a frame goes to ffmpeg whole: a cut one makes ffmpeg print errors on abort
            self._writer.send(np.ascontiguousarray(array))
        self.frames += 1

    def close(self) -> Path:
        """Finish the stream and move it onto :attr:`path`; returns the path.

        Raises:
            ParameterError: no frame was written (an empty video is not written at all).
        """
        if self._writer is None:
            return self.path
        if self.frames == 0:
            self.abort()
            raise ParameterError("a video needs at least one frame")
        writer, self._writer = self._writer, None
        writer.close()
        os.replace(self._temporary, self.path)
        return self.path

    def abort(self) -> None:
        """Stop ffmpeg and delete the partial file; :attr:`path` is left untouched."""
        writer, self._writer = self._writer, None
        if writer is not None:
            writer.close()
        self._temporary.unlink(missing_ok=True)

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, exc_type, exc, traceback) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()
