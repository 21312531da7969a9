"""PairwiseSum against np.sum itself after random updates, for every layout it models."""

import numpy as np
import pytest

from lasersim.errors import ParameterError
from lasersim.pairwise_sum import (PairwiseSum, _window_blocks, block_sum, buffer_chunk, refresh_nodes, refresh_rows,
                                   refresh_window, tree_layout, tree_sum)


def _window_indices(window: tuple[slice, slice], shape: tuple[int, int]) -> np.ndarray:
    """Flat row-major indices of ``window``'s nodes in an array of ``shape`` (the oracle of ``update``)."""
    return np.arange(shape[0] * shape[1]).reshape(shape)[window].ravel()


def values(rng, shape):
    """Values over many magnitudes and both signs: any change of summation order shows in the last bits."""
    return rng.normal(size=shape) * 10.0 ** rng.uniform(-12, 3, shape)


@pytest.mark.parametrize("n", [1, 5, 7, 8, 9, 127, 128, 129, 1000, 8191, 8193, 47960, 90601])
def test_a_contiguous_array_sums_as_np_sum_after_each_update(n):
    rng = np.random.default_rng(n)
    a = values(rng, n)
    total = PairwiseSum(a)
    assert total.total == float(np.sum(a))
    for _ in range(5):
        changed = rng.integers(0, n, rng.integers(1, 40))
        a[changed] = values(rng, len(changed))
        total.update(changed)
        assert total.total == float(np.sum(a))


def test_rows_share_one_tree_and_a_strided_column_sums_as_its_copy():
    rng = np.random.default_rng(1)
    table = values(rng, (5000, 3))
    rows = np.ascontiguousarray(table.T)
    total = PairwiseSum(rows)
    for _ in range(5):
        changed = rng.integers(0, 5000, 30)
        table[changed] = values(rng, (30, 3))
        rows[:, changed] = table[changed].T
        total.update(changed)
        assert list(total.totals) == [float(np.sum(table[:, k])) for k in range(3)]  # strided views


@pytest.mark.parametrize("shape, corner", [((220, 218), (48, 30)), ((50, 400), (3, 5)), ((7, 33), (0, 1)),
                                           ((2, 9000), (0, 10))])
def test_a_2d_view_sums_through_numpys_buffer_in_chunks_of_whole_rows(shape, corner):
    rng = np.random.default_rng(shape[1])
    window = tuple(slice(start, start + size) for start, size in zip(corner, shape))
    if shape[1] > np.getbufsize():
        with pytest.raises(ParameterError, match="buffer"):
            buffer_chunk(shape[1])
        return
    base = values(rng, (shape[0] + 60, shape[1] + 40))
    view = base[window]
    assert not view.flags.c_contiguous
    copy = view.ravel().copy()
    total = PairwiseSum(copy, buffer_chunk(shape[1]))
    assert total.total == float(np.sum(view))
    for _ in range(5):
        r, c = rng.integers(0, shape[0]), rng.integers(0, shape[1])
        part = (slice(r, r + 30), slice(c, c + 25))
        view[part] = values(rng, view[part].shape)
        copy.reshape(shape)[part] = view[part]
        total.update_window(part, shape[1])
        assert total.total == float(np.sum(view))


def test_tree_sum_and_block_sum_are_numpys_row_sums():
    rng = np.random.default_rng(3)
    for width in (1, 3, 8, 12, 128, 129, 300, 1000):
        rows = values(rng, (20, width))
        starts, counts, left, right, roots, _ = tree_layout((width,))
        tree, blocks = np.empty(len(starts) + len(left)), np.arange(len(starts))
        expected = rows.sum(axis=1)
        assert [0.0 + tree_sum(row, starts, counts, left, right, roots, tree, blocks) for row in rows] == list(expected)
        if width <= 128:
            assert [0.0 + block_sum(row, 0, width) for row in rows] == list(expected)


def test_window_indices_and_bad_arrays():
    np.testing.assert_array_equal(_window_indices((slice(1, 3), slice(2, 4)), (4, 5)), [7, 8, 12, 13])
    assert _window_indices((slice(0, 0), slice(0, 0)), (4, 5)).size == 0
    for bad in (np.zeros(4, np.float32), np.zeros((4, 4))[:, 0], np.zeros((2, 2, 2)), [1.0, 2.0]):
        with pytest.raises(ParameterError, match="values"):
            PairwiseSum(bad)
    with pytest.raises(ParameterError, match="chunk"):
        PairwiseSum(np.zeros(4), 0)


@pytest.mark.parametrize("indices", [[1000], [-1], [10_000_000], [0.5], [3, 1000]])
def test_indices_outside_the_row_are_refused_and_change_nothing(indices):
    data = values(np.random.default_rng(5), (1000,))
    sums = PairwiseSum(data)
    total = sums.total
    data[3] += 1.0
    with pytest.raises(ParameterError, match="indices"):
        sums.update(indices)
    assert sums.total == total


@pytest.mark.parametrize("width", [0, 7, -10, 2.5, True])
def test_a_window_width_that_does_not_divide_the_row_is_refused(width):
    sums = PairwiseSum(values(np.random.default_rng(6), (1000,)))
    with pytest.raises(ParameterError, match="width"):
        sums.update_window((slice(0, 2), slice(0, 3)), width)


@pytest.mark.parametrize("rows, shape", [(1, (301, 301)), (4, (220, 218)), (1, (3, 50)), (2, (40, 7))])
def test_a_window_update_sums_as_np_sum_and_as_the_update_of_its_nodes(rows, shape):
    """A window's blocks (found from its bounds) give the np.sum of each row and the sums of an update by its nodes."""
    rng = np.random.default_rng(shape[0])
    data = values(rng, (rows, shape[0] * shape[1]))
    by_window, by_nodes = PairwiseSum(data if rows > 1 else data[0]), PairwiseSum(data.copy())
    for _ in range(8):
        r, c = rng.integers(0, shape[0]), rng.integers(0, shape[1])
        part = (slice(r, r + rng.integers(0, 60)), slice(c, c + rng.integers(0, 60)))  # may be empty or clipped
        for row in data:
            row.reshape(shape)[part] = values(rng, row.reshape(shape)[part].shape)
        by_window.update_window(part, shape[1])
        by_nodes._values[:] = data
        by_nodes.update(_window_indices(part, shape))
        assert list(by_window.totals) == list(by_nodes.totals) == [float(np.sum(row)) for row in data]


@pytest.mark.parametrize("chunks, width", [((90601,), 301), ((8066,) * 5 + (7630,), 218), ((150,), 50), ((280,), 7),
                                           ((128,), 128), ((4096,), 1)])
def test_a_windows_blocks_are_the_leaves_of_its_nodes_each_once_in_order(chunks, width):
    """_window_blocks (a walk over the leaves' starts) against the leaf index of every node of the window."""
    starts, counts, _, _, _, leaf_of = tree_layout(chunks)
    rows, rng = sum(chunks) // width, np.random.default_rng(width)
    for _ in range(60):
        r, c = rng.integers(0, rows), rng.integers(0, width)
        part = (slice(r, min(r + rng.integers(0, 70), rows)), slice(c, min(c + rng.integers(0, 70), width)))
        expected = np.unique(leaf_of[_window_indices(part, (rows, width))])
        found = _window_blocks(starts, counts, (part[0].start, part[0].stop, part[1].start, part[1].stop), width)
        np.testing.assert_array_equal(found, expected)
    whole = _window_blocks(starts, counts, (0, rows, 0, width), width)
    np.testing.assert_array_equal(whole, np.arange(len(starts)))


@pytest.mark.parametrize("window", [(slice(0, 4, 2), slice(0, 3)), (slice(0, 2),), (slice(0, 2.5), slice(0, 3))])
def test_a_malformed_window_is_refused_and_changes_nothing(window):
    data = values(np.random.default_rng(7), (1000,))
    sums = PairwiseSum(data)
    total = sums.total
    data[:] += 1.0
    with pytest.raises(ParameterError, match="window"):
        sums.update_window(window, 10)
    assert sums.total == total


@pytest.mark.parametrize("shape, chunk", [((301, 301), None), ((220, 218), 8066), ((3, 50), None)])
def test_the_compiled_refreshes_are_the_updates_they_stand_for(shape, chunk):
    """refresh_nodes and refresh_window on a sum's arrays give the totals of update and update_window (and np.sum)."""
    rng = np.random.default_rng(9)
    data = values(rng, (2, shape[0] * shape[1]))
    compiled, by_method = PairwiseSum(data, chunk), PairwiseSum(data.copy(), chunk)
    for step in range(10):
        r, c = rng.integers(0, shape[0]), rng.integers(0, shape[1])
        part = (slice(r, min(r + rng.integers(0, 60), shape[0])), slice(c, min(c + rng.integers(0, 60), shape[1])))
        for row in data:
            row.reshape(shape)[part] = values(rng, row.reshape(shape)[part].shape)
        by_method._values[:] = data
        if step % 2:
            refresh_window(compiled.arrays, (part[0].start, part[0].stop, part[1].start, part[1].stop), shape[1])
            by_method.update_window(part, shape[1])
        else:
            refresh_nodes(compiled.arrays, _window_indices(part, shape))
            by_method.update(_window_indices(part, shape))
        assert list(compiled.totals) == list(by_method.totals)
        if chunk is None:
            assert list(compiled.totals) == [float(np.sum(row)) for row in data]


def test_refresh_rows_sums_again_each_rows_changed_blocks_only():
    """Nodes whose bits name the rows they changed in: each row's total is np.sum of it; a row's block holding only
    nodes that changed elsewhere keeps its stale sum (the values it held when last summed)."""
    rng = np.random.default_rng(4)
    data = values(rng, (4, 47960))
    total = PairwiseSum(data)
    for _ in range(10):
        nodes = np.unique(rng.integers(0, data.shape[1], rng.integers(1, 3000)))
        changed = rng.integers(0, 16, len(nodes)).astype(np.uint8)
        for row in range(4):
            moved = nodes[changed >> row & 1 == 1]
            data[row, moved] = values(rng, len(moved))
        refresh_rows(total.arrays, nodes, changed)
        assert list(total.totals) == [float(np.sum(row)) for row in data]
    for _ in range(10):  # nodes in any order and repeated (node 0 first: the first run starts at the first leaf): each leaf gathers every row named
        nodes = np.concatenate(([0], rng.integers(0, data.shape[1], rng.integers(1, 3000))))
        changed = rng.integers(0, 16, len(nodes)).astype(np.uint8)
        for row in range(4):
            moved = nodes[changed >> row & 1 == 1]
            data[row, moved] = values(rng, len(moved))
        order = np.concatenate(([0], 1 + rng.permutation(len(nodes) - 1)))
        refresh_rows(total.arrays, nodes[order], changed[order])
        assert list(total.totals) == [float(np.sum(row)) for row in data]
    stale = total.totals.copy()
    data[2, 5] += 1.0  # changed, but not named as changed in row 2: that row's total stays
    refresh_rows(total.arrays, np.array([5]), np.array([0b1011], dtype=np.uint8))
    assert total.totals[2] == stale[2] != float(np.sum(data[2]))
    with pytest.raises(ValueError, match="8 rows"):
        refresh_rows(PairwiseSum(values(rng, (9, 50))).arrays, np.array([1]), np.array([1], dtype=np.uint8))
