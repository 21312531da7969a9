"""A window of a grid: a (row slice, column slice) pair of unit-step slices of its nodes; the box around several."""

from __future__ import annotations

from lasersim.errors import ParameterError


def unit_window(window, shape: tuple[int, int]) -> tuple[slice, slice]:
    """``window`` as two ``start:stop`` slices within ``shape`` (unit steps, clipped to the grid).

    Raises:
        ParameterError: not a pair of slices, a slice with other than integer bounds, or a step other than 1.
    """
    if not (isinstance(window, tuple) and len(window) == 2 and all(isinstance(w, slice) for w in window)):
        raise ParameterError(f"window must be a (row slice, column slice) pair, got {window!r}")
    try:
        spans = [slice(*w.indices(n)) for w, n in zip(window, shape)]
    except TypeError:
        raise ParameterError(f"window slices must have integer bounds, got {window}") from None
    if any(span.step != 1 for span in spans):
        raise ParameterError(f"window slices must have unit steps, got {window}")
    return spans[0], spans[1]


class WindowBox:
    """The box around the windows of a (nrow, ncol) grid noted since it was last cleared (e.g. the nodes a
    reset must restore).

    Args:
        shape: (nrow, ncol) of the grid.
    """

    __slots__ = ("shape", "_box")

    def __init__(self, shape: tuple[int, int]) -> None:
        self.shape = (int(shape[0]), int(shape[1]))
        self._box = [self.shape[0], 0, self.shape[1], 0]  # rows r0:r1, columns c0:c1 (empty)

    @property
    def window(self) -> tuple[slice, slice] | None:
        """The (row slice, column slice) box around every window noted since :meth:`clear` (None: none)."""
        r0, r1, c0, c1 = self._box
        return (slice(r0, r1), slice(c0, c1)) if r0 < r1 else None

    def add(self, window: tuple[slice, slice] | None = None) -> None:
        """Widen the box to hold ``window`` (checked and clipped by :func:`unit_window`; None: the whole grid).

        Raises:
            ParameterError: as :func:`unit_window`.
        """
        self.widen(None if window is None else unit_window(window, self.shape))

    def widen(self, window: tuple[slice, slice] | None) -> None:
        """:meth:`add` of a window known to be good (unit-step slices with their bounds, inside the grid: a
        pulse's), unchecked; None: the whole grid."""
        box = self._box
        if window is None:
            box[:] = 0, self.shape[0], 0, self.shape[1]
            return
        rows, cols = window
        r0, r1, c0, c1 = rows.start, rows.stop, cols.start, cols.stop
        if r0 < r1 and c0 < c1:  # in place, without min() and max(): a pulse's bookkeeping
            if r0 < box[0]:
                box[0] = r0
            if r1 > box[1]:
                box[1] = r1
            if c0 < box[2]:
                box[2] = c0
            if c1 > box[3]:
                box[3] = c1

    def clear(self) -> None:
        """Forget every window noted."""
        self._box[:] = self.shape[0], 0, self.shape[1], 0


__all__ = ["WindowBox", "unit_window"]
