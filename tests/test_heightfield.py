"""Tests of lasersim.envs.heightfield: world heights <-> model.hfield_data."""

import numpy as np
import pytest

from lasersim.envs.heightfield import hfield_geom, node_texrepeat, read_heights, visual_twin, write_heights
from lasersim.errors import NonFiniteError, ParameterError, ShapeError


def test_round_trip_within_float32_resolution(fresh):
    rng = np.random.default_rng(0)
    top = fresh.config.tissue_center[2]
    heights = top - rng.uniform(0.0, fresh.config.max_depth, fresh.pristine_heights.shape)
    write_heights(fresh.model, fresh.hfield_id, heights)
    np.testing.assert_allclose(read_heights(fresh.model, fresh.hfield_id), heights, atol=1e-9)


def test_row_is_y_and_column_is_x(fresh, ray_down):
    """A pit at node (row, col) is where a ray at (grid_x[col], grid_y[row]) finds it."""
    row, col = 40, 250  # y below the centre, x above: an asymmetric node
    heights = fresh.pristine_heights.copy()
    heights[row, col] -= 0.002
    write_heights(fresh.model, fresh.hfield_id, heights)
    x, y = fresh.grid_x, fresh.grid_y
    assert ray_down(fresh, x[col], y[row]) == pytest.approx(heights[row, col], abs=1e-8)
    # the transposed node is untouched
    assert ray_down(fresh, x[row], y[col]) == pytest.approx(fresh.pristine_heights[0, 0], abs=1e-8)


def test_visual_twin_is_the_subsampled_field(fresh):
    twin = visual_twin(fresh.model, fresh.hfield_id)
    assert twin == fresh.visual_hfield_id
    rng = np.random.default_rng(1)
    heights = fresh.pristine_heights - rng.uniform(0.0, 0.005, fresh.pristine_heights.shape)
    write_heights(fresh.model, fresh.hfield_id, heights)
    stride = (fresh.config.hfield_shape[0] - 1) // (fresh.config.visual_shape[0] - 1)
    np.testing.assert_allclose(read_heights(fresh.model, twin), heights[::stride, ::stride], atol=1e-9)
    assert visual_twin(fresh.model, twin) is None


@pytest.mark.parametrize(
    "rows, cols", [(slice(100, 131), slice(7, 40)), (slice(0, 2), slice(299, 301)), (slice(5, 5), slice(0, 9))]
)
def test_a_window_write_equals_the_full_write_there_and_leaves_the_rest(fresh, rows, cols):
    """Writing only a window gives the field and its twin the bits a full write would, there only."""
    twin = visual_twin(fresh.model, fresh.hfield_id)
    rng = np.random.default_rng(2)
    heights = fresh.pristine_heights - rng.uniform(0.0, 0.005, fresh.pristine_heights.shape)
    write_heights(fresh.model, fresh.hfield_id, heights)
    full = read_heights(fresh.model, fresh.hfield_id), read_heights(fresh.model, twin)
    fresh.reset()
    before = read_heights(fresh.model, fresh.hfield_id), read_heights(fresh.model, twin)
    write_heights(fresh.model, fresh.hfield_id, heights, window=(rows, cols))
    after = read_heights(fresh.model, fresh.hfield_id), read_heights(fresh.model, twin)
    inside = np.zeros(heights.shape, bool)
    inside[rows, cols] = True
    stride = (fresh.config.hfield_shape[0] - 1) // (fresh.config.visual_shape[0] - 1)
    for field, whole, pristine, mask in zip(after, full, before, (inside, inside[::stride, ::stride])):
        np.testing.assert_array_equal(field[mask], whole[mask])
        np.testing.assert_array_equal(field[~mask], pristine[~mask])


def test_a_strided_window_is_rejected(fresh):
    with pytest.raises(ParameterError, match="unit steps"):
        write_heights(fresh.model, fresh.hfield_id, fresh.pristine_heights, window=(slice(0, 10, 2), slice(0, 5)))


def test_bad_heights_are_rejected_and_leave_the_field_alone(fresh):
    model, hfield = fresh.model, fresh.hfield_id
    before = model.hfield_data.copy()
    too_deep = fresh.pristine_heights - fresh.config.max_depth - 1e-4
    with pytest.raises(ParameterError, match="range"):
        write_heights(model, hfield, too_deep)
    with pytest.raises(ParameterError, match="range"):
        write_heights(model, hfield, fresh.pristine_heights + 1e-4)
    with pytest.raises(ShapeError):
        write_heights(model, hfield, fresh.pristine_heights[:-1])
    nan = fresh.pristine_heights.copy()
    nan[3, 3] = np.nan
    with pytest.raises(NonFiniteError):
        write_heights(model, hfield, nan)
    np.testing.assert_array_equal(model.hfield_data, before)


def test_hfield_geom_lookup(fresh):
    assert hfield_geom(fresh.model, fresh.hfield_id) == fresh.tissue_geom_id
    with pytest.raises(ParameterError):
        hfield_geom(fresh.model, 99)


@pytest.fixture(scope="module")
def worked():
    """A scene with a work patch over field rows 90..150 and columns 120..210 (twin stride 10)."""
    from lasersim.envs.scene import SceneConfig, build_scene

    return build_scene(SceneConfig(visual_shape=(31, 31), work_box=(-0.0025, 0.006, -0.006, 0.0)))


def test_the_work_patch_copies_its_block_and_the_twin_ducks_under_it(worked):
    from lasersim.envs.heightfield import work_patch

    patch, rows, cols = work_patch(worked.model, worked.hfield_id)
    assert (rows, cols) == (slice(90, 151), slice(120, 211))  # the box snapped outward to 1 mm twin nodes
    rng = np.random.default_rng(2)
    heights = worked.pristine_heights - rng.uniform(0.0, 0.005, worked.pristine_heights.shape)
    write_heights(worked.model, worked.hfield_id, heights)
    np.testing.assert_allclose(read_heights(worked.model, patch), heights[rows, cols], atol=1e-9)
    twin = read_heights(worked.model, visual_twin(worked.model, worked.hfield_id))
    floor = worked.config.tissue_center[2] - worked.config.max_depth
    inside = np.zeros(twin.shape, bool)
    inside[10:15, 13:21] = True  # twin nodes strictly inside rows 9..15 and columns 12..21
    np.testing.assert_allclose(twin[inside], floor, atol=1e-12)
    np.testing.assert_allclose(twin[~inside], heights[::10, ::10][~inside], atol=1e-9)
    # a window write updates the patch there too
    cut = heights.copy()
    cut[100:110, 130:140] -= 0.001
    write_heights(worked.model, worked.hfield_id, cut, (slice(100, 110), slice(130, 140)))
    np.testing.assert_allclose(read_heights(worked.model, patch), cut[rows, cols], atol=1e-9)
    worked.reset()


def test_a_kept_writer_writes_what_write_heights_writes_and_rejects_a_bad_window_whole(worked):
    """Pulses' windows across the work patch's edge, through one writer and through write_heights: the same bits;
    a window with a NaN, too deep or too high a node is rejected by the writer (which checks only the window), changing
    nothing."""
    from lasersim.envs.heightfield import HeightfieldWriter

    model, hfield = worked.model, worked.hfield_id
    writer = HeightfieldWriter(model, hfield)
    rng = np.random.default_rng(5)
    heights = worked.pristine_heights.copy()
    for row, col in rng.integers(60, 200, (12, 2)):
        window = (slice(row, row + 37), slice(col, col + 41))
        heights[window] -= rng.uniform(0.0, 4e-4, (37, 41))
        writer.write(heights, window)
        by_writer = model.hfield_data.copy()
        write_heights(model, hfield, heights, window)
        np.testing.assert_array_equal(model.hfield_data, by_writer)
    for bad in (np.nan, worked.pristine_heights.min() - worked.config.max_depth - 1e-3,
                worked.pristine_heights.max() + 1e-3):
        spoiled = heights.copy()
        spoiled[100, 150] = bad
        with pytest.raises(ParameterError, match="range"):
            writer.write(spoiled, (slice(90, 120), slice(140, 170)))
        np.testing.assert_array_equal(model.hfield_data, by_writer)
    writer.write(spoiled, (slice(0, 5), slice(0, 5)))  # the bad node lies outside this window: not read
    worked.reset()


def test_each_texel_is_drawn_centred_on_its_node():
    """A painted node's colour is drawn centred on where the node projects, to a tenth of a cell;
    MuJoCo's default texrepeat (1, 1) puts it about half a cell off near the patch's corner."""
    from lasersim.envs.episode_config import EpisodeConfig
    from lasersim.envs.rendering import OffscreenRenderer, project
    from lasersim.envs.scene import build_scene

    scene = build_scene(EpisodeConfig.default().scene_config())
    rows, cols = scene.config.work_nodes()
    material = scene.model.geom_matid[scene.model.geom("tissue_work").id]
    patch_shape = (rows.stop - rows.start, cols.stop - cols.start)
    assert np.allclose(scene.model.mat_texrepeat[material], node_texrepeat(patch_shape))
    twin_material = scene.model.geom_matid[scene.model.geom("tissue_visual").id]  # the whole field's texture
    assert np.allclose(scene.model.mat_texrepeat[twin_material], node_texrepeat(scene.pristine_heights.shape))
    width, height = 640, 480
    offsets = {}
    with OffscreenRenderer(scene.model, width, height) as renderer:
        for texrepeat in ("node", (1.0, 1.0)):
            if texrepeat != "node":
                scene.model.mat_texrepeat[material] = texrepeat
            for row, col in ((rows.start + 6, cols.start + 6), (rows.stop - 7, cols.stop - 7)):
                renderer.paint_tissue(np.zeros(scene.pristine_heights.shape))
                plain = renderer.render(scene.data, "closeup").astype(int)
                depth = np.zeros(scene.pristine_heights.shape)
                depth[row - 1 : row + 2, col - 1 : col + 2] = 0.002  # 3 x 3 nodes, centred on (row, col)
                renderer.paint_tissue(depth)
                changed = np.abs(renderer.render(scene.data, "closeup").astype(int) - plain).sum(axis=2) > 0
                pixel_rows, pixel_cols = np.nonzero(changed)
                drawn = np.array([pixel_cols.mean() + 0.5, pixel_rows.mean() + 0.5])  # pixel centres
                top = scene.pristine_heights[row, col]
                nodes = project(scene.model, scene.data, "closeup", [
                    [scene.grid_x[col], scene.grid_y[row], top], [scene.grid_x[col + 1], scene.grid_y[row], top],
                    [scene.grid_x[col], scene.grid_y[row + 1], top]], width, height)
                cell = np.linalg.solve(np.column_stack([nodes[1] - nodes[0], nodes[2] - nodes[0]]), drawn - nodes[0])
                offsets[texrepeat, row] = cell  # the drawn centre - the node, in cells along x and y
    for (texrepeat, _), cell in offsets.items():
        if texrepeat == "node":
            assert np.abs(cell).max() < 0.1, offsets
        else:
            assert 0.3 < np.abs(cell).min() and np.abs(cell).max() < 0.6, offsets
