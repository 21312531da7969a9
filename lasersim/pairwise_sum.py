r"""``np.sum`` of an array kept up to date as parts of it change, bit for bit (compiled with numba).

NumPy sums float64 by pairwise summation: an array of n contiguous or evenly strided values is split
at :math:`n_2 = \lfloor n/2 \rfloor - (\lfloor n/2 \rfloor \bmod 8)` down to blocks of at most 128,
each summed with 8 interleaved accumulators combined as
:math:`((r_0 + r_1) + (r_2 + r_3)) + ((r_4 + r_5) + (r_6 + r_7))` plus the rest in turn (blocks under
8: in turn from 0), and the total is :math:`0 + s`. A 2-D view that is not one contiguous block is
summed through numpy's buffer, :func:`buffer_chunk` values at a time (whole rows), each chunk summed
pairwise, the chunks added in turn from 0. :class:`PairwiseSum` keeps that tree's sums over a
contiguous array's rows (for a view: a contiguous copy of its values): after values change, only the
blocks that hold them are summed again and the tree above them re-added, so ``total`` is the float
``np.sum`` gives, in microseconds instead of a pass over every value. The tests compare it with
``np.sum`` after random updates, for each layout (contiguous, strided, 2-D views).
"""

from __future__ import annotations

from functools import lru_cache

import numba
import numpy as np

from lasersim.errors import ParameterError
from lasersim.grid_window import unit_window

BLOCK = 128
"""Largest block numpy sums without splitting (``PW_BLOCKSIZE``)."""
UNROLL = 8
"""Accumulators of numpy's pairwise block sum."""


@numba.njit(cache=True)
def block_sum(values: np.ndarray, start: int, count: int) -> float:
    """numpy's pairwise block sum of ``values[start:start + count]`` (count <= :data:`BLOCK`)."""
    if count < UNROLL:
        total = 0.0
        for k in range(start, start + count):
            total += values[k]
        return total
    r0, r1, r2, r3 = values[start], values[start + 1], values[start + 2], values[start + 3]
    r4, r5, r6, r7 = values[start + 4], values[start + 5], values[start + 6], values[start + 7]
    whole = start + count - count % UNROLL
    for i in range(start + UNROLL, whole, UNROLL):
        r0 += values[i]
        r1 += values[i + 1]
        r2 += values[i + 2]
        r3 += values[i + 3]
        r4 += values[i + 4]
        r5 += values[i + 5]
        r6 += values[i + 6]
        r7 += values[i + 7]
    total = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    for k in range(whole, start + count):
        total += values[k]
    return total


@numba.njit(cache=True)
def tree_sum(line: np.ndarray, starts: np.ndarray, counts: np.ndarray, left: np.ndarray, right: np.ndarray,
             roots: np.ndarray, tree: np.ndarray, blocks: np.ndarray) -> float:
    """Sum the ``blocks`` (leaf indices) of ``line`` again into ``tree``, re-add its inner nodes; return the total.

    The tree (leaf ``starts`` and ``counts``, inner nodes' ``left`` and ``right`` children in
    post-order after the leaves, chunk ``roots``) is :func:`tree_layout`'s.
    """
    n_leaves = len(starts)
    for leaf in blocks:
        tree[leaf] = block_sum(line, starts[leaf], counts[leaf])
    for node in range(n_leaves, len(tree)):
        tree[node] = tree[left[node - n_leaves]] + tree[right[node - n_leaves]]
    total = 0.0
    for root in roots:
        total += tree[root]
    return total


@numba.njit(cache=True)
def _refresh(values: np.ndarray, starts: np.ndarray, counts: np.ndarray, left: np.ndarray, right: np.ndarray,
             roots: np.ndarray, sums: np.ndarray, blocks: np.ndarray, totals: np.ndarray) -> None:
    """:func:`tree_sum` of each row of ``values`` into its row of ``sums`` and ``totals``."""
    for row in range(values.shape[0]):
        totals[row] = tree_sum(values[row], starts, counts, left, right, roots, sums[row], blocks)


@numba.njit(cache=True)
def _blocks_of(leaf_of: np.ndarray, indices: np.ndarray, mark: np.ndarray) -> tuple[np.ndarray, bool]:
    """The distinct leaves holding the flat ``indices`` (``mark``: a zeroed scratch flag per leaf, left zeroed), and
    True; or no leaves and False if an index lies outside ``leaf_of``."""
    for index in indices:
        if index < 0 or index >= len(leaf_of):
            return indices[:0], False
    found = np.empty(len(indices), dtype=np.int64)
    n = 0
    for index in indices:
        leaf = leaf_of[index]
        if not mark[leaf]:
            mark[leaf] = True
            found[n] = leaf
            n += 1
    for k in range(n):
        mark[found[k]] = False
    return found[:n], True


@numba.njit(cache=True)
def _window_blocks(starts: np.ndarray, counts: np.ndarray, window: tuple[int, int, int, int], width: int
                   ) -> np.ndarray:
    """The leaves (``starts``, ``counts``: consecutive ranges covering the values in order) holding the nodes of
    ``window`` (r0, r1, c0, c1: unit-step bounds within rows of ``width``), each once: a row's nodes are consecutive
    values, so their leaves are the run from its first node's to its last's, found walking the leaves forward
    from the first node's (a binary search), row after row (a few leaves in cache, not a leaf index per value)."""
    r0, r1, c0, c1 = window
    if c1 <= c0 or r1 <= r0:
        return np.empty(0, dtype=np.int64)
    found = np.empty(len(starts), dtype=np.int64)  # at most every leaf
    n, last = 0, -1
    leaf = np.searchsorted(starts, r0 * width + c0, side="right") - 1
    for row in range(r0, r1):
        first, final = row * width + c0, row * width + c1 - 1
        while starts[leaf] + counts[leaf] <= first:
            leaf += 1
        while True:  # the leaves from first's to final's, those not yet found
            if leaf > last:
                found[n] = leaf
                n += 1
                last = leaf
            if starts[leaf] + counts[leaf] > final:
                break
            leaf += 1
    return found[:n]


@numba.njit(cache=True)
def refresh_nodes(arrays: tuple, nodes: np.ndarray) -> None:
    """:meth:`PairwiseSum.update` of the flat ``nodes`` (valid column indices) in compiled code (``arrays``:
    :attr:`PairwiseSum.arrays`)."""
    values, starts, counts, left, right, roots, sums, leaf_of, mark, totals = arrays
    blocks, _ = _blocks_of(leaf_of, nodes, mark)
    _refresh(values, starts, counts, left, right, roots, sums, blocks, totals)


@numba.njit(cache=True)
def refresh_rows(arrays: tuple, nodes: np.ndarray, changed: np.ndarray) -> None:
    """:func:`refresh_nodes` row by row: row r sums again only the blocks holding the flat ``nodes`` (valid column
    indices) whose bit r of ``changed`` (one uint8 per node: at most 8 rows) is set, a row with none keeps its sums
    (its values did not change).

    Raises:
        ValueError: more than 8 rows, or ``changed`` not one per node.
    """
    values, starts, counts, left, right, roots, sums, leaf_of, _, totals = arrays
    if values.shape[0] > 8 or len(changed) != len(nodes):
        raise ValueError("refresh_rows: at most 8 rows and one uint8 of changed rows per node")
    bits = np.zeros(len(starts), dtype=np.uint8)  # per leaf, the rows in which one of its nodes changed
    first, last = len(starts), -1
    held, rows = -1, np.uint8(0)  # a run of nodes in one leaf (a window's row) gathers its rows, then one store
    for i in range(len(nodes)):
        leaf = leaf_of[nodes[i]]
        if leaf != held:
            if held >= 0:
                bits[held] |= rows
            held, rows = leaf, np.uint8(0)
            first, last = min(first, leaf), max(last, leaf)
        rows |= changed[i]
    if held >= 0:
        bits[held] |= rows
    found = np.empty(max(last + 1 - first, 0), dtype=np.int64)
    for row in range(values.shape[0]):
        n = 0
        for leaf in range(first, last + 1):
            if bits[leaf] >> row & 1:
                found[n] = leaf
                n += 1
        if n:
            totals[row] = tree_sum(values[row], starts, counts, left, right, roots, sums[row], found[:n])


@numba.njit(cache=True)
def refresh_window(arrays: tuple, window: tuple[int, int, int, int], width: int) -> None:
    """:meth:`PairwiseSum.update_window` of ``window`` (r0, r1, c0, c1 within rows of ``width``) in compiled code."""
    values, starts, counts, left, right, roots, sums, _, _, totals = arrays
    _refresh(values, starts, counts, left, right, roots, sums, _window_blocks(starts, counts, window, width), totals)


@lru_cache(maxsize=16)
def tree_layout(chunks: tuple[int, ...]) -> tuple[np.ndarray, ...]:
    """numpy's pairwise trees of consecutive chunks of these sizes: leaf starts and counts, inner nodes' left and
    right children (post-order), chunk roots, and the leaf of each value (read-only arrays)."""
    starts, counts, inner = [], [], []

    def build(start: int, count: int) -> tuple[str, int]:
        if count <= BLOCK:
            starts.append(start)
            counts.append(count)
            return ("leaf", len(starts) - 1)
        half = count // 2
        half -= half % UNROLL
        children = build(start, half), build(start + half, count - half)
        inner.append(children)
        return ("inner", len(inner) - 1)

    roots, offset = [], 0
    for chunk in chunks:
        roots.append(build(offset, chunk))
        offset += chunk
    n_leaves = len(starts)

    def node(ref: tuple[str, int]) -> int:
        return ref[1] if ref[0] == "leaf" else n_leaves + ref[1]

    left = np.array([node(a) for a, _ in inner], dtype=np.int64)
    right = np.array([node(b) for _, b in inner], dtype=np.int64)
    starts_a, counts_a = np.array(starts, dtype=np.int64), np.array(counts, dtype=np.int64)
    leaf_of = np.repeat(np.arange(n_leaves, dtype=np.int64), counts_a)
    arrays = starts_a, counts_a, left, right, np.array([node(r) for r in roots], dtype=np.int64), leaf_of
    for array in arrays:  # shared by every sum of these chunks
        array.flags.writeable = False
    return arrays


def buffer_chunk(width: int) -> int:
    """Values numpy's buffer sums at a time in ``np.sum`` of a non-contiguous 2-D view with rows of ``width``.

    Raises:
        ParameterError: rows wider than the buffer (numpy would split them).
    """
    if not 0 < width <= np.getbufsize():
        raise ParameterError(f"width {width}: rows of 1 to numpy's buffer size (np.getbufsize() = "
                             f"{np.getbufsize()}) values")
    return np.getbufsize() // width * width


class PairwiseSum:
    """The floats ``np.sum`` gives of a float64 array's rows, the array watched by reference, updated where it changed.

    Args:
        values: A C-contiguous float64 array, (n,) or (k, n) (k sums sharing one tree); the object
            keeps it and reads it again on :meth:`update`.
        chunk: None: each total is ``np.sum`` of its row; else each row holds the values of a
            non-contiguous 2-D view, row-major (a contiguous copy), and ``chunk`` is their
            :func:`buffer_chunk`: the total is ``np.sum`` of that view.

    Raises:
        ParameterError: not a C-contiguous 1-D or 2-D float64 array, or a chunk < 1.
    """

    def __init__(self, values: np.ndarray, chunk: int | None = None) -> None:
        if not (isinstance(values, np.ndarray) and values.dtype == np.float64 and values.ndim in (1, 2)
                and values.flags.c_contiguous):
            raise ParameterError("values must be a C-contiguous 1-D or 2-D float64 array")
        if chunk is not None and chunk < 1:
            raise ParameterError(f"chunk must be >= 1, got {chunk}")
        self._single = values.ndim == 1
        self._values = values[None, :] if self._single else values
        n = self._values.shape[1]
        chunks = (n,) if chunk is None else tuple(min(chunk, n - start) for start in range(0, n, chunk))
        self._starts, self._counts, self._left, self._right, self._roots, self._leaf_of = tree_layout(chunks)
        self._sums = np.zeros((len(self._values), len(self._starts) + len(self._left)))
        self._mark = np.zeros(len(self._starts), dtype=np.bool_)
        self.totals = np.zeros(len(self._values))
        """The sum of each row as of the last :meth:`update`, (k,)."""
        self.update()

    @property
    def arrays(self) -> tuple[np.ndarray, ...]:
        """The watched values (as rows), the tree's layout and sums, the leaves' scratch flags and the totals: what
        :func:`refresh_nodes` and :func:`refresh_window` update from compiled code (the same arrays for life)."""
        return (self._values, self._starts, self._counts, self._left, self._right, self._roots, self._sums,
                self._leaf_of, self._mark, self.totals)

    @property
    def total(self) -> float:
        """The sum (of the first row) as of the last :meth:`update`."""
        return float(self.totals[0])

    def update(self, indices: np.ndarray | None = None) -> None:
        """Sum again the blocks holding the (column) ``indices`` of the values that changed (None: all).

        Raises:
            ParameterError: indices that are not integers in [0, n), n the row length (nothing changes).
        """
        if indices is None:
            blocks = np.arange(len(self._starts))
        else:
            index = np.asarray(indices)
            inside = not index.size or index.dtype.kind in "iu"
            if inside:
                blocks, inside = _blocks_of(self._leaf_of, index.astype(np.int64, copy=False).ravel(), self._mark)
            if not inside:
                raise ParameterError(f"indices must be integers in [0, {self._values.shape[1]}), got {index.dtype} "
                                     f"from {index.min()} to {index.max()}")
        self._refresh(blocks)

    def update_window(self, window: tuple[slice, slice], width: int) -> None:
        """:meth:`update` of the nodes of a 2-D ``window`` (row slice, column slice) of a row's values as rows of
        ``width``.

        Raises:
            ParameterError: a width that is not a positive divisor of the row length, or a window that is not two
                slices with unit steps (:func:`~lasersim.grid_window.unit_window`; nothing changes).
        """
        n = self._values.shape[1]
        if isinstance(width, bool) or not isinstance(width, (int, np.integer)) or width < 1 or n % width:
            raise ParameterError(f"width must be a positive divisor of the row length {n}, got {width!r}")
        rows, cols = unit_window(window, (n // width, width))
        self._refresh(_window_blocks(self._starts, self._counts, (rows.start, rows.stop, cols.start, cols.stop),
                                     int(width)))

    def _refresh(self, blocks: np.ndarray) -> None:
        _refresh(self._values, self._starts, self._counts, self._left, self._right, self._roots, self._sums, blocks,
                 self.totals)


__all__ = ["BLOCK", "UNROLL", "PairwiseSum", "block_sum", "buffer_chunk", "refresh_nodes", "refresh_rows",
           "refresh_window", "tree_layout", "tree_sum"]
