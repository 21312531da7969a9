"""The shared input checks: accepted values come back as float64, bad ones raise named LasersimErrors."""

import numpy as np
import pytest

from lasersim import EmptyInputError, LasersimError, NonFiniteError, ParameterError, ShapeError
from lasersim.validation import as_array, as_direction, as_points, as_positive, as_vector3


def test_as_array_converts_once_and_checks_every_fixed_axis():
    floats = np.arange(6.0).reshape(2, 3)
    assert as_array(floats, "a", (None, 3)) is floats  # already float64: no copy
    ints = as_array([[1, 2, 3]], "a", (1, None))
    assert ints.dtype == np.float64 and ints.tolist() == [[1.0, 2.0, 3.0]]
    assert as_array(2, "scalar", ()).shape == ()
    with pytest.raises(ShapeError, match=r"a must have shape \(N, 3\), got \(3, 2\)"):
        as_array(floats.T, "a", (None, 3))
    with pytest.raises(ShapeError, match=r"got \(6,\)"):
        as_array(floats.ravel(), "a", (None, 3))
    with pytest.raises(ShapeError, match="a must be numeric, got list"):
        as_array([["x", "y", "z"]], "a", (None, 3))
    with pytest.raises(ShapeError, match="numeric"):
        as_array([[1.0, 2.0], [3.0]], "a", (None, 2))  # ragged
    for bad in (np.nan, np.inf, -np.inf):
        with pytest.raises(NonFiniteError, match="a contains NaN or infinity"):
            as_array([[0.0, bad, 0.0]], "a", (None, 3))


def test_small_float64_vectors_pass_as_they_are_and_every_bad_one_is_still_refused():
    """The fast path for float64 vectors (their sum's finiteness): the array itself back, the same errors as the
    generic checks for NaN, infinities (also of opposite signs) and wrong shapes, and a sum that overflows is fine."""
    vector = np.array([1.0, -2.0, 3.0])
    assert as_array(vector, "v", (3,)) is vector
    huge = np.array([1.7e308, 1.7e308, 0.0])  # the sum overflows: the full checks accept it
    assert as_array(huge, "v", (3,)) is huge
    for bad in ([np.nan, 0.0, 0.0], [np.inf, -np.inf, 0.0], [0.0, 0.0, -np.inf]):
        with pytest.raises(NonFiniteError, match="v contains"):
            as_array(np.array(bad), "v", (3,))
    with pytest.raises(ShapeError, match=r"shape \(4\), got \(3,\)"):
        as_array(vector, "v", (4,))
    tagged = vector.astype(np.dtype(np.float64, metadata={"unit": "m"}))  # float64, another descriptor object
    assert tagged.dtype == np.float64 and tagged.dtype is not vector.dtype
    checked = as_array(tagged, "v", (3,))  # the full checks: numpy's view, not the object itself
    assert checked is not tagged and np.array_equal(checked, vector)
    with pytest.raises(NonFiniteError, match="v contains"):
        as_array(np.array([0.0, np.nan, 0.0]).astype(tagged.dtype), "v", (3,))
    rng = np.random.default_rng(0)
    for _ in range(1000):  # as_direction's norm: np.linalg.norm's, to the bit
        v = rng.normal(size=3) * 10.0 ** rng.uniform(-6, 6)
        np.testing.assert_array_equal(as_direction(v, "v"), v / np.linalg.norm(v))


def test_points_vectors_and_directions():
    assert as_points([[1, 2, 3]]).shape == (1, 3)
    with pytest.raises(EmptyInputError, match="cloud is empty"):
        as_points(np.zeros((0, 3)), "cloud")
    with pytest.raises(ShapeError, match="points"):
        as_points(np.zeros(3))
    assert as_vector3([1, 2, 3], "v").tolist() == [1.0, 2.0, 3.0]
    with pytest.raises(ShapeError, match="v"):
        as_vector3([1.0, 2.0], "v")
    unit = as_direction([3.0, 0.0, -4.0], "v")
    np.testing.assert_array_equal(unit, [0.6, 0.0, -0.8])
    tiny = as_direction([0.0, 1e-11, 0.0], "v")
    np.testing.assert_array_equal(tiny, [0.0, 1.0, 0.0])
    with pytest.raises(ParameterError, match="v has zero length"):
        as_direction([0.0, 1e-13, 0.0], "v")


def test_as_positive():
    assert as_positive(np.float32(0.5), "sigma") == 0.5
    assert type(as_positive(3, "sigma")) is float
    assert as_positive(5e-324, "sigma") == 5e-324
    assert as_positive(1.7976931348623157e308, "sigma") == 1.7976931348623157e308  # the largest float passes
    for bad, error, words in [
        (0.0, ParameterError, "sigma must be > 0, got 0.0"),
        (-0.0, ParameterError, "sigma must be > 0, got -0.0"),
        (-1e-3, ParameterError, "> 0"),
        ("wide", ParameterError, "sigma must be a number, got 'wide'"),
        (None, ParameterError, "a number"),
        (np.nan, NonFiniteError, "sigma must be finite"),
        (np.inf, NonFiniteError, "finite"),
    ]:
        with pytest.raises(error, match=words):
            as_positive(bad, "sigma")


def test_every_error_is_a_lasersim_error_and_a_value_error():
    for error in (ShapeError, NonFiniteError, ParameterError, EmptyInputError):
        assert issubclass(error, LasersimError) and issubclass(error, ValueError)


def test_booleans_and_text_are_not_numbers():
    from lasersim.validation import is_number

    for value in (True, np.True_, [1.0, False], ((0.0,), (True,)), "0.5", ["0", 1.0]):
        with pytest.raises(ShapeError, match="a must be numeric"):
            as_array(value, "a", (None,) * np.ndim(value))
    with pytest.raises(ParameterError, match="eps must be a number, got True"):
        as_positive(True, "eps")
    assert as_array(np.zeros(3, dtype=bool), "mask", (3,)).tolist() == [0.0, 0.0, 0.0]  # a mask array passes
    assert [is_number(v) for v in (1, 2.5, np.int64(3), np.float32(1), True, np.bool_(0), "1", None)] == [
        True, True, True, True, False, False, False, False]


def test_seeds_and_counts():
    from lasersim.validation import MAX_SEED, as_count, as_seed

    assert as_seed("0") == 0 and as_seed(" 42 ") == 42 and as_seed(MAX_SEED) == MAX_SEED and as_seed(np.int64(7)) == 7
    for bad in ("-1", "1.5", "abc", "", "\u00b2", str(MAX_SEED + 1), -1, 1.0, True, None):
        with pytest.raises(ParameterError, match=r"--seed must be an integer in \[0, "):
            as_seed(bad, "--seed")
    assert as_count(3, "n") == 3 and as_count(np.int32(2), "seeds", 2) == 2
    for bad in (0, 2.0, True, "3", None):
        with pytest.raises(ParameterError, match="n must be an integer >= 1"):
            as_count(bad, "n")
