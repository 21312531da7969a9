"""The memory budget: counts from sizes, refusals that name the key, value and limit, no overflow."""

import math

import pytest

from lasersim.budget import ARRAY_BUDGET_BYTES, check_budget, implied_count
from lasersim.errors import ConfigError


def test_counts_multiply_as_floats_and_non_finite_is_infinite():
    assert implied_count([3, 4.0, 2]) == 24.0
    assert implied_count([1e200, 1e200]) == math.inf  # float overflow: refused, never an OverflowError
    assert implied_count([float("nan"), 1]) == math.inf
    assert implied_count([]) == 1.0


def test_the_limit_is_inclusive_and_the_error_names_key_value_and_limit():
    largest = ARRAY_BUDGET_BYTES // 8
    assert check_budget("n", 1, (largest,)) == largest
    with pytest.raises(ConfigError, match=r"field_spacing = 2e-05 implies an array of .* over the limit of 256 MiB"):
        check_budget("field_spacing", 2e-5, (largest + 1,))
    with pytest.raises(ConfigError, match="hfield_shape"):
        check_budget("hfield_shape", [30001, 30001], (30001, 30001))
    with pytest.raises(ConfigError, match="inf elements"):
        check_budget("spacing", 5e-324, (0.006 / 5e-324, 3))
