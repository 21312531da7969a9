"""Tests of lasersim.grid_window."""

from __future__ import annotations

import pytest

from lasersim.errors import ParameterError
from lasersim.grid_window import unit_window


def test_a_window_is_clipped_to_the_grid_and_open_ends_filled():
    assert unit_window((slice(None, 5), slice(-3, 100)), (10, 20)) == (slice(0, 5, 1), slice(17, 20, 1))
    assert unit_window((slice(4, 2), slice(0, 0)), (10, 20)) == (slice(4, 2, 1), slice(0, 0, 1))  # empty stays empty


@pytest.mark.parametrize("window", [(3, 4), (slice(0, 3),), [slice(0, 2), slice(0, 2)], (slice(0, 4, 2), slice(0, 4)),
                                    (slice(0.5, 3), slice(0, 2))])
def test_anything_but_two_unit_step_integer_slices_is_refused_by_name(window):
    with pytest.raises(ParameterError, match="window"):
        unit_window(window, (10, 20))
