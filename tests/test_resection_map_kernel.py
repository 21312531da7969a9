"""lasersim.resection_map_kernel.observe against the numpy formulas of the resection task's observation, bit for bit."""

import numpy as np
import pytest

from lasersim.pairwise_sum import tree_layout
from lasersim.resection_map_kernel import clip, map_state, observe
from lasersim.tissue import TissueState

LIMIT = 10.0


class Healthy:
    """A signed field that is healthy everywhere."""

    def value(self, points):
        return -np.ones(len(points))


def numpy_maps(cut, reach, critical, target, fraction):
    """The task's observation as numpy computed it before the kernel (np.clip into float32 bounds)."""
    remaining = np.maximum(reach - np.maximum(cut, 0.0), 0.0)
    below = np.where(np.isnan(critical), np.inf, critical - cut)
    done = 1.0 - float(remaining.sum()) / target if target > 0.0 else 1.0
    raw = [cut * 1e3, remaining * 1e3, below * 1e3, np.array([fraction]), np.array([done])]
    bounds = [(-LIMIT, LIMIT), (0.0, LIMIT), (-LIMIT, LIMIT), (0.0, 1.0), (0.0, 1.0)]
    return [np.clip(value, np.full(value.shape, low, np.float32), np.full(value.shape, high, np.float32))
            .astype(np.float32) for value, (low, high) in zip(raw, bounds)]


def case(rng, n):
    """A carved tissue, an n x n lattice over part of it, and the lattice's scan maps (some nodes without target or
    critical tissue, depths beyond the maps' limit)."""
    axis = np.arange(151) * 1e-4
    heights = -rng.uniform(0.0, 12e-3, (151, 151)) * (rng.uniform(size=(151, 151)) < 0.7)
    heights[rng.uniform(size=heights.shape) < 0.05] = 0.0  # untouched nodes: a zero cut
    map_x, map_y = np.sort(rng.uniform(0.001, 0.014, n)), np.linspace(0.002, 0.013, n)
    reach = rng.uniform(0.0, 13e-3, n * n) * (rng.uniform(size=n * n) < 0.6)
    critical = np.where(rng.uniform(size=n * n) < 0.5, np.nan, rng.uniform(-1e-3, 14e-3, n * n))
    cells = tuple(np.minimum((lattice / 1e-4).astype(np.intp), 149) for lattice in (map_y, map_x))
    return axis, heights, map_x, map_y, cells, reach, critical


@pytest.mark.parametrize("n", [2, 8, 16, 32])
def test_observe_gives_the_numpy_maps_and_samples_only_where_windows_reach(n):
    rng = np.random.default_rng(n)
    axis, heights, map_x, map_y, cells, reach, critical = case(rng, n)
    grid = (0.0, 0.0, 1e-4, 1e-4)
    top, target = 0.0, float(reach.sum())
    layout = tree_layout((n * n,))
    gx, gy = np.meshgrid(map_x, map_y)
    points = np.column_stack((gx.ravel(), gy.ravel()))

    def sampled(h):  # TissueState.height_at's numpy bilinear (a tissue whose surface is h)
        return top - TissueState(axis, axis, h, Healthy(), kernel="numpy").height_at(points)

    cut = np.empty(n * n)
    state = map_state(grid, map_x, map_y, cells, top, cut, reach, critical, target, LIMIT, layout)
    maps = observe(state, heights, None, 0.25)
    assert np.array_equal(cut, sampled(heights))
    for got, want in zip(maps, numpy_maps(cut, reach, critical, target, 0.25)):
        assert got.dtype == np.float32 and np.array_equal(got, want) and np.array_equal(np.signbit(got), np.signbit(want))
    for _ in range(5):  # a few pulse windows: the nodes whose stencil (with a node's margin) meets one sampled again
        windows = []
        before = heights.copy()
        for _ in range(rng.integers(0, 3)):
            r0, c0 = rng.integers(0, 140, 2)
            r1, c1 = r0 + rng.integers(1, 30), c0 + rng.integers(1, 30)
            heights[r0:r1, c0:c1] -= rng.uniform(0.0, 1e-3)
            windows.append((r0, r1, c0, c1))
        old = cut.copy()
        previous, kept = maps, [m.copy() for m in maps]
        maps = observe(state, heights, np.array(windows, dtype=np.int64).reshape(-1, 4), 1.0)
        assert np.array_equal(cut, sampled(heights))  # every changed node's stencil was reached
        assert np.array_equal(cut[sampled(before) == sampled(heights)], old[sampled(before) == sampled(heights)])
        for got, want in zip(maps, numpy_maps(cut, reach, critical, target, 1.0)):
            assert np.array_equal(got, want) and np.array_equal(np.signbit(got), np.signbit(want))
        assert all(np.array_equal(a, b) for a, b in zip(previous, kept))  # fresh arrays: a kept observation stays


def test_clip_is_np_clip_into_float32_bound_arrays():
    """As the observation's bounds (float32 arrays) clip: a value equal to a bound becomes it (a zero takes its sign)."""
    values = [np.nan, np.inf, -np.inf, -0.0, 0.0, 1.0, -1.0, 10.0, -10.0, 1e300, 5e-324, 3.25]
    for value in values:
        for low, high in ((-10.0, 10.0), (0.0, 10.0), (0.0, 1.0), (-1.0, -0.0), (-0.0, 1.0)):
            want = np.clip(np.array([value]), np.array([low], np.float32), np.array([high], np.float32))[0]
            got = clip(value, low, high)
            assert (np.isnan(got) and np.isnan(want)) or (got == want and np.signbit(got) == np.signbit(want))
