"""Tests of lasersim.envs.resection_pulse_kernel: commit_window is TissueState.commit's arrays and the writer's write."""

from __future__ import annotations

import numpy as np
import pytest

from lasersim.envs.resection_pulse_kernel import commit_window
from lasersim.envs.surgery import LaserSurgery


@pytest.fixture(scope="module")
def surgery():
    return LaserSurgery(arm="none")


def _arguments(surgery, heights, overcut, row_top, r0, c0, new, healthy):
    writer = surgery._heightfield
    return (heights, overcut, row_top, r0, c0, new, healthy, writer._block, writer._z_frame, writer._scale,
            1e-9 / writer._scale, *writer._twin, *writer._patch)


def test_a_commit_is_the_tissues_arrays_and_the_heightfields_write(surgery):
    """On a rough surface (each row's highest node anywhere), windows cut down and, now and then, raised above their
    row's highest node: heights, each row's highest node, the over-cut record and MuJoCo's heightfield (and twin)
    as TissueState.commit's formulas and HeightfieldWriter.write give them."""
    rng = np.random.default_rng(3)
    tissue, writer = surgery.tissue, surgery._heightfield
    heights = tissue.pristine - rng.uniform(5e-4, 2e-3, tissue.pristine.shape)  # room above for a raised node
    writer.write(heights)
    expected = {"heights": heights.copy(), "overcut": np.zeros_like(heights)}
    row_top, overcut = heights.max(axis=1), np.zeros_like(heights)
    for step in range(30):
        r0, c0 = rng.integers(0, heights.shape[0] - 40), rng.integers(0, heights.shape[1] - 40)
        m, n = rng.integers(1, 40, 2)
        old = expected["heights"][r0:r0 + m, c0:c0 + n]
        new = old - rng.uniform(0.0, 1e-4, (m, n))
        if step % 5 == 4:  # a node above its row's highest one (heights only fall in a pulse; the commit still holds)
            new[m // 2, n // 2] = expected["heights"][r0 + m // 2].max() + 1e-5
        healthy = rng.uniform(0.0, 1e-5, (m, n))
        reference = np.array(surgery.model.hfield_data)
        expected["heights"][r0:r0 + m, c0:c0 + n] = new
        expected["overcut"][r0:r0 + m, c0:c0 + n] += healthy
        writer.write(expected["heights"], (slice(r0, r0 + m), slice(c0, c0 + n)))
        written = np.array(surgery.model.hfield_data)
        surgery.model.hfield_data[:] = reference
        assert commit_window(*_arguments(surgery, heights, overcut, row_top, r0, c0, new, healthy))
        assert np.array_equal(heights, expected["heights"])
        assert np.array_equal(row_top, heights.max(axis=1))
        assert np.array_equal(overcut, expected["overcut"])
        assert np.array_equal(np.array(surgery.model.hfield_data), written)
    surgery.reset()


def test_a_height_outside_the_heightfields_range_changes_nothing(surgery):
    heights = surgery.tissue.pristine.copy()
    overcut, row_top = np.zeros_like(heights), heights.max(axis=1)
    new = heights[10:14, 20:25] - 1e-4
    new[2, 3] = surgery._heightfield._z_frame - 1.0  # far below the heightfield's floor
    before = [heights.copy(), overcut.copy(), row_top.copy(), np.array(surgery.model.hfield_data)]
    assert not commit_window(*_arguments(surgery, heights, overcut, row_top, 10, 20, new, np.ones_like(new)))
    after = [heights, overcut, row_top, np.array(surgery.model.hfield_data)]
    assert all(np.array_equal(a, b) for a, b in zip(before, after))


def test_an_empty_window_writes_nothing(surgery):
    heights = surgery.tissue.pristine.copy()
    overcut, row_top = np.zeros_like(heights), heights.max(axis=1)
    before = np.array(surgery.model.hfield_data)
    for shape in ((0, 4), (3, 0)):
        assert commit_window(*_arguments(surgery, heights, overcut, row_top, 5, 5, np.empty(shape), np.empty(shape)))
    assert np.array_equal(heights, surgery.tissue.pristine) and not overcut.any()
    assert np.array_equal(np.array(surgery.model.hfield_data), before)
