"""Lesion generators: deterministic under a seed, within the stated ranges measured on the generated geometry."""

import json

import numpy as np
import pytest

from lasersim.errors import ConfigError, ParameterError
from lasersim.lesion import lesion_from_config
from lasersim.lesion_generators import (
    DEPTH_RANGE,
    FOOTPRINT_RANGE,
    GENERATORS,
    generate,
    register_generator,
    sample_config,
)
from lasersim.lesion_splits import SPLIT_GENERATORS
from lasersim.resection_metrics import ResectionGrid

MM = 1e-3
PITCH = 0.2 * MM


def measured(lesion):
    """Footprint size across (larger side of its bounding box) and deepest reach, from the lesion's phi."""
    axis = np.arange(-8 * MM, 8 * MM + 0.5 * PITCH, PITCH)
    table = ResectionGrid(axis, axis, np.zeros((len(axis), len(axis))), lesion)
    rows, cols = np.nonzero(table.footprint)
    assert 0 < rows.min() and rows.max() < len(axis) - 1 and 0 < cols.min() and cols.max() < len(axis) - 1
    across = max(axis[rows.max()] - axis[rows.min()], axis[cols.max()] - axis[cols.min()]) + PITCH
    return across, table.reach.max(), table


def test_every_split_generator_is_registered():
    assert set(SPLIT_GENERATORS) <= set(GENERATORS)


@pytest.mark.parametrize("generator", SPLIT_GENERATORS)
def test_generators_are_deterministic_and_configs_round_trip_through_json(generator):
    first = sample_config(generator, np.random.default_rng(11))
    assert json.dumps(first) == json.dumps(sample_config(generator, np.random.default_rng(11)))
    assert json.dumps(first) != json.dumps(sample_config(generator, np.random.default_rng(12)))
    lesion = lesion_from_config(json.loads(json.dumps(first)))
    points = np.random.default_rng(0).uniform(-5 * MM, 5 * MM, (200, 3)) * [1, 1, 0.5] - [0, 0, 1 * MM]
    np.testing.assert_array_equal(lesion.signed_distance(points), generate(generator, 11).signed_distance(points))


@pytest.mark.parametrize("generator", ["bowl", "sloped_margin", "blob", "terraced"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_footprint_and_depth_are_in_range(generator, seed):
    across, depth, _ = measured(generate(generator, seed))
    assert FOOTPRINT_RANGE[0] <= across <= FOOTPRINT_RANGE[1]
    assert DEPTH_RANGE[0] <= depth <= DEPTH_RANGE[1]


def test_terraced_has_a_thin_layer_beside_a_deep_pocket():
    lesion = generate("terraced", 4)
    _, depth, table = measured(lesion)
    reach = table.reach[table.footprint]
    assert depth >= 1.0 * MM
    assert np.mean((reach > 0.15 * MM) & (reach < 0.5 * MM)) > 0.3  # much of the footprint is the thin layer


def test_blob_footprint_is_not_convex():
    # A multi-lobed footprint: its area falls short of its convex hull's.
    from scipy.spatial import ConvexHull

    _, _, table = measured(generate("blob", 0))
    rows, cols = np.nonzero(table.footprint)
    hull = ConvexHull(np.column_stack((rows, cols)).astype(float))
    assert table.footprint.sum() < 0.97 * hull.volume


def test_unknown_generator_and_duplicate_registration_are_named_errors():
    with pytest.raises(ConfigError, match="lesion generator"):
        sample_config("nope", np.random.default_rng(0))
    with pytest.raises(ParameterError, match="bowl"):
        register_generator("bowl")(lambda rng: {})
