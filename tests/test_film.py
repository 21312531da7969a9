"""Tests of lasersim.envs.film: the episode video with its banner and cross-section inset."""

import imageio.v2 as imageio
import numpy as np
import pytest

from lasersim.envs.cross_section import BOUNDARY_LINE, depth_row
from lasersim.envs.episode import FIRING_FRAMES, run_episode
from lasersim.envs.film import FRAME_SIZE, INSET_SIZE, EpisodeFilm, caption, pulse_section
from lasersim.envs.surgery import EpisodeConfig, LaserSurgery

SHORT = {"raster_size": [2.4e-3, 1.2e-3]}  # 6 pulses
"""A 6-pulse raster of the default episode (its 30-degree plane boundary)."""


@pytest.fixture(scope="module")
def filmed(tmp_path_factory):
    surgery = LaserSurgery(EpisodeConfig.from_dict(SHORT), arm="kinematic", render=FRAME_SIZE)
    path = tmp_path_factory.mktemp("film") / "video.mp4"
    film = EpisodeFilm(surgery, path, "perpendicular")
    result = run_episode(surgery, "perpendicular", 0, frame=film)
    film.video.close()
    yield surgery, film, path, result
    surgery.close()


def test_the_video_is_an_h264_mp4_with_a_frame_per_call(filmed):
    surgery, film, path, _ = filmed
    reader = imageio.get_reader(path, "ffmpeg")
    meta = reader.get_meta_data()
    frames = [np.asarray(f) for f in reader]
    reader.close()
    assert meta["codec"] == "h264" and meta["fps"] == pytest.approx(30.0)
    assert tuple(meta["size"]) == (2 * FRAME_SIZE[0], FRAME_SIZE[1])
    assert len(frames) == film.video.frames == surgery.n_pulses * FIRING_FRAMES  # kinematic arm: no move frames
    assert frames[-1].shape == (FRAME_SIZE[1], 2 * FRAME_SIZE[0], 3)
    assert np.abs(frames[-1].astype(int) - frames[0].astype(int)).mean() > 0.5  # the tissue changed


def test_the_inset_shows_the_boundary_of_the_pulse_row(filmed):
    surgery, film, _, _ = filmed
    y, x, surface, boundary = pulse_section(surgery, surgery.n_pulses - 1)
    # the default boundary: a 30-degree plane meeting the surface 6 mm left of the raster, 0.5 mm floor
    offset = x - (surgery.raster[:, 0].mean() - 0.006)
    want = np.maximum(np.tan(0.5236) * offset, 0.0005)
    np.testing.assert_allclose(boundary[want < 0.0075], want[want < 0.0075], atol=6e-5)  # 50 um field samples
    frame = film.frame(True)
    top, left = FRAME_SIZE[1] - INSET_SIZE[0] - 8, FRAME_SIZE[0] + 8
    inset = frame[top : top + INSET_SIZE[0], left : left + INSET_SIZE[1]]
    column = INSET_SIZE[1] // 8  # 1/8 across: the boundary is 0.5-1 mm down there
    depth = np.interp(x[0] + (x[-1] - x[0]) * column / (INSET_SIZE[1] - 1), x, want)
    row = round(depth_row(depth, INSET_SIZE[0], surgery.renderer.depth_range_m))
    white = np.flatnonzero((inset[:, column] == BOUNDARY_LINE).all(axis=1))
    assert white.size and np.abs(white - row).min() <= 1


def test_the_caption_counts_pulses_and_volumes(filmed):
    surgery, *_ = filmed
    text = caption(surgery, "planner", True, target_m3=2 * surgery.tissue.totals.removed_target)
    assert f"pulse {surgery.n_pulses} of {surgery.n_pulses}  FIRING" in text
    assert f"removed target {surgery.tissue.totals.removed_target_mm3:6.2f} mm3" in text
    assert "50.0 % of the target" in text and f"over-cut {surgery.tissue.totals.overcut_mm3:6.3f} mm3" in text


def test_a_resection_caption_reads_its_metrics_against_the_budget(filmed):
    surgery, *_ = filmed
    metrics = {"n_pulses": 12, "budget": 400, "completeness": 0.4321, "overcut_mm3": 0.0123, "overcut_fraction": 0.004}
    assert caption(surgery, "resect", True, metrics=metrics) == (
        "resect   pulse 12 (budget 400)  FIRING   completeness  43.2 %   over-cut  0.012 mm3 (0.4 % of the target)"
    )
    assert "pulse 13 (budget 400)  moving" in caption(surgery, "resect", False, metrics=metrics)
    assert "pulse 400 (budget 400)  moving" in caption(surgery, "resect", False, metrics={**metrics, "n_pulses": 400})


def test_the_cached_banner_and_inset_are_the_ones_a_fresh_film_draws(filmed):
    """Frames re-use the last banner and inset while their inputs stay; after a pulse both are redrawn."""
    surgery, film, _, _ = filmed
    surgery.reset(seed=0)
    fresh = EpisodeFilm(surgery, None, "perpendicular")
    for pulses in range(3):
        for firing in (False, True, True):
            np.testing.assert_array_equal(film.frame(firing), EpisodeFilm(surgery, None, "perpendicular").frame(firing))
            np.testing.assert_array_equal(fresh.frame(firing), film.frame(firing))
        surgery.fire(np.zeros(3))
    assert film.frame(True)[: EpisodeFilm.BANNER].std() > 5  # a banner with text, not a blank
