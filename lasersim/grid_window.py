"""A window of a grid: a (row slice, column slice) pair of unit-step slices of its nodes."""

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


__all__ = ["unit_window"]
