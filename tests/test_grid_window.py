"""Tests of lasersim.grid_window."""

from __future__ import annotations

import numpy as np
import pytest

from lasersim.errors import ParameterError
from lasersim.grid_window import WindowBox, unit_window


def test_a_window_is_clipped_to_the_grid_and_open_ends_filled():
    assert unit_window((slice(None, 5), slice(-3, 100)), (10, 20)) == (slice(0, 5, 1), slice(17, 20, 1))
    assert unit_window((slice(4, 2), slice(0, 0)), (10, 20)) == (slice(4, 2, 1), slice(0, 0, 1))  # empty stays empty


@pytest.mark.parametrize("window", [(3, 4), (slice(0, 3),), [slice(0, 2), slice(0, 2)], (slice(0, 4, 2), slice(0, 4)),
                                    (slice(0.5, 3), slice(0, 2))])
def test_anything_but_two_unit_step_integer_slices_is_refused_by_name(window):
    with pytest.raises(ParameterError, match="window"):
        unit_window(window, (10, 20))


def test_a_box_holds_every_window_noted_since_it_was_cleared():
    """Against the bounding box of the nodes of random windows (a boolean mask), through add and widen alike."""
    rng = np.random.default_rng(1)
    box = WindowBox((30, 40))
    assert box.window is None
    nodes = np.zeros((30, 40), bool)
    for k in range(20):
        r0, c0 = rng.integers(0, 30), rng.integers(0, 40)
        window = (slice(r0, r0 + rng.integers(0, 6)), slice(c0, c0 + rng.integers(0, 6)))
        (box.add if k % 2 else box.widen)(unit_window(window, box.shape))
        nodes[window] = True
        rows, cols = np.nonzero(nodes)
        expected = (slice(rows.min(), rows.max() + 1), slice(cols.min(), cols.max() + 1)) if rows.size else None
        assert box.window == expected
    box.add((slice(-3, None), slice(None, 2)))  # clipped as unit_window clips: rows 27:30, columns 0:2
    assert box.window == (slice(min(27, expected[0].start), 30), slice(0, max(2, expected[1].stop)))
    box.add(None)
    assert box.window == (slice(0, 30), slice(0, 40))
    box.clear()
    assert box.window is None
    box.add((slice(5, 5), slice(0, 40)))  # an empty window widens nothing
    assert box.window is None
    with pytest.raises(ParameterError, match="window"):
        box.add((slice(0, 4, 2), slice(0, 4)))
