"""Input checks shared by every public function: shapes, finiteness, ranges.

Each check returns a float64 array (a copy only where a conversion is needed) or
raises a :class:`~lasersim.errors.LasersimError` subclass naming the argument.
"""

from __future__ import annotations

import numpy as np

from lasersim.errors import EmptyInputError, NonFiniteError, ParameterError, ShapeError


def as_array(value, name: str, shape: tuple[int | None, ...]) -> np.ndarray:
    """Return ``value`` as a finite float64 array of ``shape`` (``None`` = any length)."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{name} must be numeric, got {type(value).__name__}") from exc
    if array.ndim != len(shape) or any(
        want is not None and got != want for got, want in zip(array.shape, shape)
    ):
        wanted = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise ShapeError(f"{name} must have shape {wanted}, got {array.shape}")
    if not np.isfinite(array).all():
        raise NonFiniteError(f"{name} contains NaN or infinity")
    return array


def as_points(points, name: str = "points") -> np.ndarray:
    """Return a finite, non-empty (N, 3) float64 array."""
    array = as_array(points, name, (None, 3))
    if array.shape[0] == 0:
        raise EmptyInputError(f"{name} is empty")
    return array


def as_vector3(vector, name: str) -> np.ndarray:
    """Return a finite (3,) float64 array."""
    return as_array(vector, name, (3,))


def as_direction(vector, name: str) -> np.ndarray:
    """Return the unit vector along a finite, non-zero (3,) ``vector``."""
    array = as_vector3(vector, name)
    norm = float(np.linalg.norm(array))
    if norm < 1e-12:
        raise ParameterError(f"{name} has zero length")
    return array / norm


def as_positive(value, name: str) -> float:
    """Return ``value`` as a finite float > 0."""
    try:
        number = float(value)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"{name} must be a number, got {value!r}") from exc
    if not np.isfinite(number):
        raise NonFiniteError(f"{name} must be finite, got {number}")
    if number <= 0.0:
        raise ParameterError(f"{name} must be > 0, got {number}")
    return number
