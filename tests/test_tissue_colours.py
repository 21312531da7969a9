"""Tests of lasersim.envs.tissue_colours: cut depth on viridis, over-cut and critical structures."""

import numpy as np
import pytest
from matplotlib import colormaps

from lasersim.envs.scene import TISSUE_RGB
from lasersim.envs.tissue_colours import (
    CRITICAL_RGB,
    OVERCUT_RGB,
    UNCUT_DEPTH,
    colormap_table,
    tissue_colours,
)
from lasersim.errors import ParameterError


def _u8(rgb):
    return np.round(np.asarray(rgb) * 255).astype(np.uint8)


def test_uncut_is_tissue_and_cut_follows_viridis():
    depth = np.zeros((4, 5))
    depth[1, 1:] = [0.5e-3, 1.5e-3, 3e-3, 9e-3]  # beyond the range: the top of the map
    image = tissue_colours(depth, depth_range_m=3e-3)
    assert image.shape == (4, 5, 3) and image.dtype == np.uint8
    assert (image[depth < UNCUT_DEPTH] == _u8(TISSUE_RGB)).all()
    for col, fraction in zip(range(1, 5), (1 / 6, 0.5, 1.0, 1.0)):
        want = np.asarray(colormaps["viridis"](fraction)[:3]) * 255
        assert np.abs(image[1, col].astype(float) - want).max() <= 2.5  # 256 levels
    assert not np.array_equal(image[1, 1], image[1, 2])  # deeper looks different
    assert colormap_table().shape == (256, 3)


def test_overcut_colour_exactly_on_the_mask():
    rng = np.random.default_rng(0)
    depth = rng.uniform(0.0, 3e-3, (30, 40))
    mask = rng.random((30, 40)) < 0.2
    image = tissue_colours(depth, mask)
    is_overcut = (image == _u8(OVERCUT_RGB)).all(axis=2)
    np.testing.assert_array_equal(is_overcut, mask)


def test_critical_structures_striped_beneath_and_solid_where_exposed():
    depth = np.zeros((20, 20))
    depth[:, 10:] = 2e-3
    critical = np.full((20, 20), np.inf)
    critical[5:15, :] = 1e-3  # a vessel 1 mm down along x: exposed where the cut is 2 mm deep
    plain = tissue_colours(depth)
    image = tissue_colours(depth, np.ones((20, 20), bool), critical)
    white = (image == _u8(CRITICAL_RGB)).all(axis=2)
    exposed = depth >= critical
    assert white[exposed].all()
    beneath = (critical < np.inf) & ~exposed
    stripes = ((np.indices((20, 20)).sum(axis=0)) // 3) % 2 == 0
    no_damage = tissue_colours(depth, None, critical)
    # beneath: half-way to white on the stripes, untouched between them; no structure: untouched
    want = (plain[beneath & stripes].astype(int) + 255) // 2
    np.testing.assert_array_equal(no_damage[beneath & stripes], want)
    np.testing.assert_array_equal(no_damage[beneath & ~stripes], plain[beneath & ~stripes])
    np.testing.assert_array_equal(no_damage[critical == np.inf], plain[critical == np.inf])
    assert (image[~exposed] == _u8(OVERCUT_RGB)).all()  # the over-cut wins over the stripes


def test_a_block_coloured_at_its_origin_is_the_block_of_the_whole_image():
    rng = np.random.default_rng(3)
    depth = rng.uniform(0.0, 4e-3, (30, 40))
    damage = rng.random((30, 40)) < 0.2
    critical = np.where(rng.random((30, 40)) < 0.5, rng.uniform(1e-3, 3e-3, (30, 40)), np.inf)
    whole = tissue_colours(depth, damage, critical)
    block = (slice(7, 23), slice(6, 36))  # 7 + 6: not a multiple of the stripes' period (2 STRIPE)
    part = tissue_colours(depth[block], damage[block], critical[block], origin=(7, 6))
    np.testing.assert_array_equal(part, whole[block])
    assert not np.array_equal(tissue_colours(depth[block], damage[block], critical[block]), whole[block])


def test_bad_inputs_are_named():
    with pytest.raises(ValueError, match="depth_m"):
        tissue_colours(np.zeros(3))
    with pytest.raises(ValueError, match="depth_m"):
        tissue_colours(np.full((2, 2), np.nan))
    with pytest.raises(ParameterError, match="depth_range_m"):
        tissue_colours(np.zeros((2, 2)), depth_range_m=0.0)
    with pytest.raises(ParameterError, match="critical_depth_m"):
        tissue_colours(np.zeros((2, 2)), critical_depth_m=np.zeros((3, 2)))
    with pytest.raises(ValueError, match="damage"):
        tissue_colours(np.zeros((2, 2)), np.zeros((2, 3)))


def test_critical_depth_of_a_tube_is_its_top_in_closed_form():
    from lasersim.envs.tissue_colours import critical_depth

    c, r = 1.5e-3, 0.5e-3  # a tube along x, axis 1.5 mm down at y = 0.2 mm, radius 0.5 mm
    tube = lambda p: r - np.hypot(p[:, 1] - 2e-4, p[:, 2] + c)  # noqa: E731
    x, y = np.linspace(-2e-3, 2e-3, 5), np.linspace(-1e-3, 1e-3, 41)
    depth = critical_depth(tube, x, y, max_depth=4e-3, samples=161)
    assert depth.shape == (41, 5)
    over = np.abs(y - 2e-4) < r - 1e-9
    want = c - np.sqrt(r**2 - (y[over] - 2e-4) ** 2)
    np.testing.assert_allclose(depth[over], np.repeat(want[:, None], 5, axis=1), atol=2e-6)  # linear refinement
    assert np.isinf(depth[np.abs(y - 2e-4) > r + 1e-9]).all()
    assert (critical_depth(lambda p: np.ones(len(p)), x, y, 4e-3) == 0).all()  # starts inside
