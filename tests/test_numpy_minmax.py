"""lasersim.numpy_minmax against numpy's own minimum and maximum, sign of zero and NaN included."""

import itertools
import math

import numba
import numpy as np
import pytest

from lasersim.numpy_minmax import first_least, maximum, minimum

VALUES = (-0.0, 0.0, 1.0, -1.0, math.inf, -math.inf, math.nan, 5e-324)


@numba.njit
def _both(a, b):
    return minimum(a, b), maximum(a, b)


def test_ties_and_nans_follow_numpy_scalar_and_array_alike():
    pairs = list(itertools.product(VALUES, repeat=2))
    a, b = np.array(pairs).T
    for function, reference in ((0, np.minimum), (1, np.maximum)):
        got = np.array([_both(x, y)[function] for x, y in pairs])
        for expected in (reference(a, b), np.array([reference(x, y) for x, y in pairs])):  # numpy's array and scalar
            assert got.tobytes() == expected.tobytes()  # bit for bit: the sign of a zero and NaN's place
    assert math.copysign(1.0, _both(-0.0, 0.0)[0]) == 1.0 and math.copysign(1.0, min(-0.0, 0.0)) == -1.0


def test_the_carving_kernel_keeps_the_references_signed_zeros():
    """A -0.0 surface under a lit floor above it (the moved sheet clamped to the surface): the reference's bytes."""
    from lasersim import carving_kernel
    from lasersim.tissue import _QUERY_OFFSET, _image_heights

    m = n = 6
    dx = dy = 1e-4
    xs, ys = dx * np.arange(n), dy * np.arange(m)
    v = np.array([math.sin(0.3), 0.0, -math.cos(0.3)])
    old = np.full((m, n), -0.0)
    args = (xs, ys, np.full((m, n), 1e-5), np.full((m, n), 1e-6), v, old, dx, dy, _QUERY_OFFSET)
    kernel, reference = carving_kernel.image_heights(*args), _image_heights(*args)
    assert reference[2, 2] == 0.0 and not np.signbit(reference[2, 2])  # a tie of the -0.0 surface and a +0.0 sheet
    assert kernel.tobytes() == reference.tobytes()


@numba.njit
def _numba_min(values: np.ndarray) -> float:
    return values.min()


def _bits(value: float) -> int:
    return int(np.array(value).view(np.int64))


def test_first_least_is_numbas_min_of_a_c_ordered_array():
    """A NaN at every place (each running minimum, the columns past the last multiple of 4), two NaNs of other
    bits (the first in row order is returned, its payload and sign), equal zeros of either sign (the first), random
    values: the bits of numba's ``ndarray.min``."""
    rng = np.random.default_rng(0)
    quiet, payload, negative = np.array([0x7FF8000000000000, 0x7FF8000000000001, -0x0008000000000000],
                                        dtype=np.int64).view(np.float64)
    cases = [rng.normal(size=shape) for shape in ((1, 1), (3, 4), (2, 9), (5, 7))]
    for shape in ((1, 5), (2, 9), (3, 4)):
        base = rng.uniform(1.0, 2.0, shape)
        for k in range(base.size):
            for first, second in ((quiet, None), (payload, negative), (negative, payload)):
                values = base.copy()
                values.flat[k] = first
                if second is not None:
                    values.flat[(k + 3) % base.size] = second
                cases.append(values)
    cases += [np.array(values) for values in ([[1.0, -0.0, 1.0, 1.0], [0.0, 1.0, 1.0, 1.0]],
                                              [[1.0, 0.0, 1.0, 1.0], [-0.0, 1.0, 1.0, 1.0]],
                                              [[1.0, 1.0, 1.0, 1.0, 0.0], [1.0, 1.0, 1.0, 1.0, -0.0]])]
    for values in cases:
        assert _bits(first_least(values)) == _bits(_numba_min(values)), values


def test_first_least_refuses_an_empty_array_as_numbas_min():
    for shape in ((0, 3), (2, 0), (0, 0)):
        with pytest.raises(ValueError, match="zero-size"):
            _numba_min(np.empty(shape))
        with pytest.raises(ValueError, match="zero-size"):
            first_least(np.empty(shape))
