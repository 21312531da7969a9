"""The compiled heightfield write-back (lasersim.envs.heightfield_kernel) against numpy's formulas.

in_range (four running minima and maxima) against the normalised range check of every height, with a single
out-of-range or NaN height at each column position; write_window of a window of a whole grid against numpy's
normalisation, clipping and float32 cast, the rest of the block untouched.
"""

from __future__ import annotations

import numpy as np
import pytest

from lasersim.envs import heightfield_kernel as kernel

Z_FRAME, SCALE, TOLERANCE = 0.7, 0.2, 1e-9


def _expected_in_range(heights: np.ndarray) -> bool:
    normalised = (heights - Z_FRAME) / SCALE
    return bool(np.isfinite(heights).all() and (normalised >= -TOLERANCE).all() and (normalised <= 1 + TOLERANCE).all())


@pytest.mark.parametrize("shape", [(1, 1), (3, 4), (5, 7), (6, 13)])
def test_in_range_is_every_heights_check(shape):
    rng = np.random.default_rng(shape[1])
    heights = rng.uniform(Z_FRAME, Z_FRAME + SCALE, shape)
    assert kernel.in_range(heights, Z_FRAME, SCALE, TOLERANCE) == _expected_in_range(heights) is True
    for value in (Z_FRAME - 1e-3, Z_FRAME + SCALE + 1e-3, np.nan, np.inf, Z_FRAME, Z_FRAME + SCALE):
        for j in range(shape[1]):  # at each column position (each running extreme and the remainder)
            bad = heights.copy()
            bad[rng.integers(shape[0]), j] = value
            assert kernel.in_range(bad, Z_FRAME, SCALE, TOLERANCE) == _expected_in_range(bad)


def test_a_window_of_a_grid_is_written_normalised_clipped_and_cast():
    rng = np.random.default_rng(5)
    heights = rng.uniform(Z_FRAME - 1e-10, Z_FRAME + SCALE + 1e-10, (30, 40))  # some just outside [0, 1]
    block = rng.uniform(0.0, 1.0, (30, 40)).astype(np.float32)
    expected = block.copy()
    rows, cols = slice(4, 21), slice(7, 38)
    expected[rows, cols] = np.clip((heights[rows, cols] - Z_FRAME) / SCALE, 0.0, 1.0).astype(np.float32)
    none = np.zeros((0, 0), np.float32)
    assert kernel.write_window(block, heights, 4, 7, 17, 31, Z_FRAME, SCALE, TOLERANCE, none, 1, 1, none, 0, 0)
    assert np.array_equal(block, expected)
    heights[10, 20] = np.nan  # rejected whole: nothing written
    assert not kernel.write_window(block, heights, 4, 7, 17, 31, Z_FRAME, SCALE, TOLERANCE, none, 1, 1, none, 0, 0)
    assert np.array_equal(block, expected)
