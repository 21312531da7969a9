"""lasersim.resection_kernel: the window scoring skips only unchanged columns, refuses a non-finite window first."""

import numba
import numpy as np
import pytest

from lasersim.lesion_generators import generate
from lasersim.pairwise_sum import PairwiseSum, buffer_chunk, tree_layout
from lasersim.resection_kernel import (book_cut, bucket_select, candidate_pair, cut_book, grid_state, score_window,
                                      select_between, values_from)
from lasersim.resection_metrics import ResectionGrid

MM = 1e-3


def table():
    axis = np.arange(-3 * MM, 3.05 * MM, 0.1 * MM)
    return axis, ResectionGrid(axis, axis, np.zeros((len(axis), len(axis))), generate("near_critical", 5), depth=6 * MM)


def arguments(grid, heights, window):
    return (heights, window, grid._heights, grid._top, grid._starts, grid._classes, grid.depth, grid._reach,
            grid._healthy_below, grid._footprint_index, grid._footprint_floor, grid._columns, grid._errors, grid._layout)


def test_only_the_changed_columns_are_scored_and_they_hold_a_full_scoring():
    axis, grid = table()
    rng = np.random.default_rng(3)
    heights = -rng.uniform(0.0, 2 * MM, (len(axis), len(axis)))
    grid.metrics(heights)
    for _ in range(6):
        r0, c0 = rng.integers(0, 50, 2)
        window = (r0, r0 + rng.integers(1, 12), c0, c0 + rng.integers(1, 12))
        changed = np.zeros(heights.shape, dtype=bool)
        changed[window[0]:window[1], window[2]:window[3]] = rng.uniform(size=(window[1] - r0, window[3] - c0)) < 0.5
        heights[changed] -= rng.uniform(0.0, 1 * MM, changed.sum())
        state = grid._columns.copy(), grid._errors.copy()
        nodes, moved, deep, footprint, finite = score_window(*arguments(grid, heights, window))
        assert finite and np.array_equal(nodes, np.flatnonzero(changed))  # row-major, only where the height moved
        assert np.array_equal(footprint, grid._footprint_index[nodes][grid._footprint_index[nodes] >= 0])
        kept = ~changed.ravel()
        assert np.array_equal(grid._columns[:, kept], state[0][:, kept])
        bits = state[0][:, nodes].view(np.int64) != grid._columns[:, nodes].view(np.int64)  # per row, bit for bit
        bits[0] = True  # the cut's bit is always set
        assert np.array_equal(moved, (bits * (1 << np.arange(4))[:, None]).sum(axis=0))
        assert not bits.all()  # not every row moved
        fresh = ResectionGrid(axis, axis, np.zeros(heights.shape), generate("near_critical", 5), depth=6 * MM)
        fresh.metrics(heights)
        assert np.array_equal(grid._columns, fresh._columns) and np.array_equal(grid._errors, fresh._errors)
        assert deep.size == 0


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_non_finite_height_is_refused_before_anything_is_written(bad):
    axis, grid = table()
    heights = np.full((len(axis), len(axis)), -0.5 * MM)
    grid.metrics(heights)
    state = grid._heights.copy(), grid._columns.copy(), grid._errors.copy()
    heights[10:20, 10:20] -= 0.1 * MM
    heights[19, 19] = bad  # the window's last node: every other changed column comes first
    nodes, moved, deep, footprint, finite = score_window(*arguments(grid, heights, (10, 20, 10, 20)))
    assert not finite and nodes.size == moved.size == deep.size == footprint.size == 0
    for before, after in zip(state, (grid._heights, grid._columns, grid._errors)):
        assert np.array_equal(before, after, equal_nan=True)


def test_values_from_counts_below_and_keeps_the_rest_in_order():
    rng = np.random.default_rng(0)
    values = np.round(rng.normal(size=1000), 1)  # ties at the bound
    for low in (-np.inf, -1.0, 0.0, 0.3, 5.0):
        below, upper = values_from(values, low)
        assert below == int((values < low).sum()) and np.array_equal(upper, values[values >= low])


@pytest.mark.parametrize("kind", ["spread", "ties", "equal", "mostly_zero", "tiny", "one_outlier", "nested_outliers",
                                  "overflow"])
def test_bucket_select_is_np_partitions_pair_and_its_floor_has_at_most_low_values_below(kind):
    """Draws of 2 to 3000 values (fewer and more than the buckets), with ties, one value, zeros, a huge scale, crowded
    buckets (below outliers: bucketed again)."""
    rng = np.random.default_rng(len(kind))
    for _ in range(200):
        n = int(rng.integers(2, 3000))
        values = np.abs(rng.normal(size=n)) * 10.0 ** rng.uniform(-3, 3)
        if kind == "ties":
            values = np.round(values, 1)
        elif kind == "equal":
            values[:] = values[0]
        elif kind == "mostly_zero":
            values[rng.uniform(size=n) < 0.8] = 0.0
        elif kind == "tiny":  # both signs, extremes 1e-300 apart: a huge but finite scale
            values = rng.normal(size=n) * 1e-300
        elif kind == "one_outlier":  # every other value in the lowest bucket
            values[rng.integers(n)] = 1e6 * values.max()
        elif kind == "nested_outliers":  # crowds within crowds: the buckets of the pair bucketed again, several times
            values *= 10.0 ** rng.choice([0, 3, 6, 9], size=n, p=[0.7, 0.2, 0.07, 0.03])
        elif kind == "overflow":  # a span of inf (finite extremes), or an infinite value
            values[rng.integers(n)] = -1e308
            values[rng.integers(n)] = 1e308 if rng.uniform() < 0.5 else np.inf
        rank = int(rng.integers(0, n - 1))
        low = int(rng.integers(0, rank + 1))
        a, b, floor = bucket_select(values, rank, low)
        expected = np.partition(values, (low, rank, rank + 1))
        assert (a, b) == (expected[rank], expected[rank + 1])
        assert floor in values and (values < floor).sum() <= low and floor <= expected[low]


def test_book_cut_keeps_the_cut_and_its_inner_windows_sums_as_np_sum():
    """Random pulse windows (inside, across and outside an inner window): the grid's cut and the inner view's np.sum
    (through numpy's buffer) after each, as the resection task books a cut outside its metrics window."""
    rng = np.random.default_rng(5)
    pristine = rng.normal(size=(120, 130)) * 1e-3
    heights = pristine.copy()
    rows, cols = slice(20, 90), slice(15, 100)
    cut = pristine - heights
    inner = cut[rows, cols]
    inner_cut = inner.ravel().copy()
    sums = PairwiseSum(cut.reshape(-1)), PairwiseSum(inner_cut, buffer_chunk(inner.shape[1]))
    book = cut_book(cut, sums[0].arrays, (rows.start, rows.stop, cols.start, cols.stop), inner_cut, sums[1].arrays)
    for _ in range(25):
        r0, c0 = rng.integers(0, 110), rng.integers(0, 120)
        window = (r0, min(r0 + rng.integers(1, 40), 120), c0, min(c0 + rng.integers(1, 40), 130))
        heights[window[0]:window[1], window[2]:window[3]] -= rng.uniform(0.0, 1e-4, (window[1] - window[0],
                                                                                     window[3] - window[2]))
        book_cut(book, pristine, heights, window)
        expected = pristine - heights
        assert np.array_equal(cut, expected) and np.array_equal(inner_cut, expected[rows, cols].ravel())
        assert sums[0].total == float(np.sum(expected)) and sums[1].total == float(np.sum(expected[rows, cols]))


def test_candidate_pair_is_np_partitions_pair_as_errors_change_where_told():
    """Errors that drift up and down at the indices told, tie, and all fall past the floor at once (the fallback to
    every error): the pair the candidates give is np.partition's every time (the floor is kept across calls)."""
    rng = np.random.default_rng(8)
    n = 6000
    errors = np.zeros((3, n))
    errors[2] = np.abs(rng.normal(size=n))
    k = int(np.floor((n - 1) * 0.95))
    sums = PairwiseSum(np.zeros((4, 4))).arrays
    state = grid_state(np.zeros(1), np.zeros(1), np.zeros((1, 2)), np.zeros((1, 2), dtype=np.int8), 1.0, np.zeros(1),
                       np.zeros(1, dtype=bool), np.zeros(1, dtype=np.int64), np.zeros(n), np.zeros((4, 1)), errors,
                       tree_layout((2,)), sums, sums, k, -np.inf, 64)
    counts, fallbacks = [], 0
    for step in range(60):
        _, floor, _ = candidates(state)
        if step % 15 == 14:
            told = np.arange(n)
            errors[2] *= 0.1  # every error below the floor
        else:
            told = np.unique(rng.integers(0, n, rng.integers(0, 2000)))
            scale = rng.choice([0.5, 1.0, 2.0, 4.0])
            errors[2, told] = (np.abs(rng.normal(size=len(told))) * scale).round(step % 3 + 1)
        expected = np.partition(errors[2], (k, k + 1))
        low, high = candidate_pair(state, told.astype(np.int64))
        assert (low, high) == (expected[k], expected[k + 1])
        count, next_floor, kept = candidates(state)
        if (errors[2] < floor).sum() > k:  # the fallback: every error a candidate, the floor from all of them
            fallbacks += 1
            assert count == n
        else:  # exactly the errors at or above the floor they were selected above, no more
            assert np.array_equal(np.sort(kept), np.flatnonzero(errors[2] >= floor))
            counts.append(count)
        assert next_floor >= floor or (errors[2] < floor).sum() > k  # the floor only rises, but for the fallback
        assert next_floor <= low and (errors[2] < next_floor).sum() <= k
    assert fallbacks >= 4 and np.median(counts) < n // 4  # the candidates are a small part of the errors


@numba.njit
def candidates(state):
    """A GridState's candidate count, floor and candidates (a copy)."""
    return state.count, state.floor, state.candidates[:state.count].copy()


def test_select_between_is_bucket_select_given_the_extremes():
    values = np.abs(np.random.default_rng(9).normal(size=3000)).round(2)
    for rank, low in ((10, 0), (1500, 1200), (2998, 2990)):
        assert select_between(values, rank, low, values.min(), values.max()) == bucket_select(values, rank, low)
