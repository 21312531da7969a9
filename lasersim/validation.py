"""Input checks shared by every public function: shapes, finiteness, ranges.

Each check returns a float64 array (a copy only where a conversion is needed) or
raises a :class:`~lasersim.errors.LasersimError` subclass naming the argument.
"""

from __future__ import annotations

import math

import numpy as np

from lasersim.errors import EmptyInputError, NonFiniteError, ParameterError, ShapeError


_SMALL = 16
"""Longest vector :func:`as_array` checks by its sum alone."""
_FLOAT64 = np.dtype(np.float64)
"""numpy's float64 descriptor: an array's own is this object (another equal one takes the full checks)."""

MAX_SEED = 2**63 - 1
"""Largest seed accepted (any integer in [0, MAX_SEED] seeds :func:`numpy.random.default_rng`)."""


def _holds_non_number(value) -> bool:
    """Whether ``value`` is a boolean or text, or a (nested) list or tuple holding one: neither is a number.

    (NumPy would read ``True`` as 1 and ``"0.5"`` as 0.5. Boolean NumPy arrays, such as masks,
    are the caller's choice and pass.)
    """
    if isinstance(value, (bool, np.bool_, str, bytes)):
        return True
    return isinstance(value, (list, tuple)) and any(_holds_non_number(item) for item in value)


def is_number(value) -> bool:
    """Whether ``value`` is a real Python or NumPy number (int or float, not a boolean)."""
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


def is_finite_number(value) -> bool:
    """Whether ``value`` is a number (:func:`is_number`) that is finite as a float (not NaN, inf or > 1.8e308)."""
    try:
        return is_number(value) and math.isfinite(value)
    except OverflowError:  # an int too large for a float
        return False


def as_array(value, name: str, shape: tuple[int | None, ...]) -> np.ndarray:
    """Return ``value`` as a finite float64 array of ``shape`` (``None`` = any length); booleans and text are refused.

    A float64 vector of up to :data:`_SMALL` entries of the exact ``shape`` is returned after one test, that its
    sum is finite (it is only if every entry is; one that overflows takes the full checks): the hot paths pass
    such vectors several times a pulse, where the generic checks would cost a few microseconds each.
    """
    if (type(value) is np.ndarray and value.dtype is _FLOAT64 and value.shape == shape and len(shape) == 1
            and shape[0] <= _SMALL and math.isfinite(sum(value.tolist()))):
        return value
    if _holds_non_number(value):
        raise ShapeError(f"{name} must be numeric, got {type(value).__name__} {repr(value)[:60]}")
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as exc:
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
    array = as_array(vector, name, (3,))
    norm = math.sqrt(float(array.dot(array)))  # np.linalg.norm's own operations, without its dispatch
    if norm < 1e-12:
        raise ParameterError(f"{name} has zero length")
    return array / norm


def as_positive(value, name: str) -> float:
    """Return ``value`` as a finite float > 0 (a boolean or text is not a number)."""
    if type(value) is float and 0.0 < value < math.inf:  # the hot paths' case (NaN fails the test), checks done
        return value
    if _holds_non_number(value):
        raise ParameterError(f"{name} must be a number, got {repr(value)[:60]}")
    try:
        number = float(value)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ParameterError(f"{name} must be a number, got {value!r}") from exc
    if not math.isfinite(number):
        raise NonFiniteError(f"{name} must be finite, got {number}")
    if number <= 0.0:
        raise ParameterError(f"{name} must be > 0, got {number}")
    return number


def as_count(value, name: str, minimum: int = 1) -> int:
    """Return ``value`` as an int >= ``minimum`` (an integral int or NumPy integer; not a boolean or a float)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ParameterError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def as_seed(value, name: str = "seed") -> int:
    """Return ``value`` (an int, or its decimal text) as a seed in [0, :data:`MAX_SEED`]."""
    if isinstance(value, str):
        text = value.strip()
        if not (text.isascii() and text.isdigit()) or len(text) > len(str(MAX_SEED)):
            raise ParameterError(f"{name} must be an integer in [0, {MAX_SEED}], got {value!r}")
        value = int(text)
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or not 0 <= value <= MAX_SEED:
        raise ParameterError(f"{name} must be an integer in [0, {MAX_SEED}], got {value!r}")
    return int(value)
