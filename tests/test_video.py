"""Tests of lasersim.envs.video: a real H.264 MP4 that decodes to the frames written."""

from __future__ import annotations

import imageio.v2 as imageio
import numpy as np
import pytest

from lasersim.envs.video import VideoWriter
from lasersim.errors import ParameterError, ShapeError


def frames(count: int, width: int = 64, height: int = 48) -> list[np.ndarray]:
    """A bright square moving left to right over a dark background."""
    out = []
    for k in range(count):
        frame = np.full((height, width, 3), 20, np.uint8)
        frame[16:32, 4 * k : 4 * k + 16] = (240, 200, 40)
        out.append(frame)
    return out


def test_video_decodes_with_the_written_frames(tmp_path):
    path = tmp_path / "clip.mp4"
    written = frames(12)
    with VideoWriter(path, (64, 48)) as video:
        for frame in written:
            video.append(frame)
    assert video.frames == 12 and path.is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clip.mp4"]
    reader = imageio.get_reader(path, "ffmpeg")
    meta = reader.get_meta_data()
    assert meta["fps"] == pytest.approx(30.0) and meta["codec"] == "h264" and tuple(meta["size"]) == (64, 48)
    decoded = [np.asarray(f) for f in reader]
    reader.close()
    assert len(decoded) == 12
    for got, want in zip(decoded, written):
        assert got.shape == want.shape
        assert np.abs(got.astype(int) - want.astype(int)).mean() < 6  # lossy, but the same picture
    # the moving square is where it was drawn
    assert decoded[5][24, 20 + 8].mean() > 150 and decoded[5][24, 60].mean() < 60


def test_an_error_inside_the_block_leaves_nothing(tmp_path):
    path = tmp_path / "clip.mp4"
    with pytest.raises(RuntimeError):
        with VideoWriter(path, (64, 48)) as video:
            video.append(frames(1)[0])
            raise RuntimeError("render failed")
    assert list(tmp_path.iterdir()) == []


def test_an_existing_video_survives_an_aborted_rewrite(tmp_path):
    path = tmp_path / "clip.mp4"
    with VideoWriter(path, (64, 48)) as video:
        video.append(frames(1)[0])
    before = path.read_bytes()
    video = VideoWriter(path, (64, 48))
    video.append(frames(2)[1])
    video.abort()
    assert path.read_bytes() == before and len(list(tmp_path.iterdir())) == 1


def test_bad_frames_and_sizes_are_rejected(tmp_path):
    with pytest.raises(ParameterError, match="multiples of 16"):
        VideoWriter(tmp_path / "a.mp4", (65, 48))
    with pytest.raises(ParameterError, match="does not exist"):
        VideoWriter(tmp_path / "missing" / "a.mp4", (64, 48))
    video = VideoWriter(tmp_path / "a.mp4", (64, 48))
    with pytest.raises(ShapeError):
        video.append(np.zeros((48, 64, 3), np.float32))
    with pytest.raises(ShapeError):
        video.append(np.zeros((64, 48, 3), np.uint8))
    with pytest.raises(ParameterError, match="at least one frame"):
        video.close()
    assert list(tmp_path.iterdir()) == []
