"""Tests of lasersim.envs.heightfield_tiles: the work patch drawn in tiles, re-sent where a write changed it."""

import numpy as np
import pytest

from lasersim.envs import heightfield_tiles as tiles
from lasersim.envs import rendering
from lasersim.envs.episode_config import EpisodeConfig
from lasersim.envs.heightfield import write_heights
from lasersim.envs.heightfield_tiles import (
    TILE, node_normals, strip_indices, surface_mesh, touched_tiles,
)
from lasersim.envs.rendering import OffscreenRenderer
from lasersim.envs.scene import build_scene
from lasersim.errors import ParameterError


def strip_triangles(strip: np.ndarray) -> np.ndarray:
    """The non-degenerate triangles (n, 3) of a triangle strip, each in its drawn (counter-clockwise) order."""
    triangles = [
        (strip[i], strip[i + 1], strip[i + 2]) if i % 2 == 0 else (strip[i + 1], strip[i], strip[i + 2])
        for i in range(len(strip) - 2)
    ]
    return np.array([t for t in triangles if len(set(t)) == 3]).reshape(-1, 3)


def test_the_strip_draws_every_cell_split_like_mujoco_counter_clockwise():
    rows, cols = 4, 6
    index = np.arange(rows * cols).reshape(rows, cols)
    drawn = strip_triangles(strip_indices(index))
    expected = []
    for r in range(rows - 1):
        for c in range(cols - 1):  # MuJoCo's split: the diagonal (r, c)-(r + 1, c + 1)
            expected += [{index[r, c], index[r + 1, c + 1], index[r, c + 1]},
                         {index[r, c], index[r + 1, c + 1], index[r + 1, c]}]
    assert sorted(map(sorted, map(set, drawn))) == sorted(map(sorted, expected))
    r, c = np.divmod(drawn, cols)  # rows along +y, columns along +x
    area = (c[:, 1] - c[:, 0]) * (r[:, 2] - r[:, 0]) - (c[:, 2] - c[:, 0]) * (r[:, 1] - r[:, 0])
    assert (area > 0).all()  # front faces up


def test_normals_are_those_of_a_plane_and_of_a_quadratic():
    dx, dy = 1e-4, 2e-4
    y, x = np.meshgrid(np.arange(7) * dy, np.arange(9) * dx, indexing="ij")
    plane = node_normals(0.3 * x - 0.2 * y, dx, dy)
    np.testing.assert_allclose(plane, np.broadcast_to(np.array([-0.3, 0.2, 1.0]) / np.sqrt(1.13), plane.shape))
    bowl = node_normals(50.0 * x**2, dx, dy)[:, 1:-1]  # central differences are exact for a quadratic
    slope = 100.0 * x[:, 1:-1]
    np.testing.assert_allclose(bowl[..., 0], -slope / np.sqrt(1 + slope**2), atol=1e-12)


def test_a_tile_mesh_is_the_whole_mesh_there_at_mujocos_node_positions():
    rng = np.random.default_rng(3)
    block = rng.uniform(0.2, 1.0, (23, 31)).astype(np.float32)
    size = np.array([0.005, 0.004, 0.008, 0.012])
    whole_v, whole_n = surface_mesh(block, size, slice(0, 23), slice(0, 31))
    for rows, cols in ((slice(0, 17), slice(16, 31)), (slice(5, 12), slice(3, 9)), (slice(21, 23), slice(0, 2))):
        vertices, normals = surface_mesh(block, size, rows, cols)
        np.testing.assert_array_equal(vertices, whole_v[rows, cols])
        np.testing.assert_array_equal(normals, whole_n[rows, cols])
    c, r = np.meshgrid(np.arange(31), np.arange(23))  # render_context.c: sz0 (c / (0.5 (ncol - 1)) - 1)
    mujoco_x = size[0] * (c / (0.5 * 30) - 1.0)
    mujoco_y = size[1] * (r / (0.5 * 22) - 1.0)
    np.testing.assert_allclose(whole_v[..., 0], mujoco_x, atol=1e-9)
    np.testing.assert_allclose(whole_v[..., 1], mujoco_y, atol=1e-9)
    np.testing.assert_allclose(whole_v[..., 2], size[2] * block, rtol=1e-7)


@pytest.mark.parametrize("start, stop", [(0, 1), (15, 17), (16, 17), (17, 18), (30, 34), (40, 41), (99, 101), (5, 5)])
def test_touched_tiles_hold_the_window_and_its_neighbours(start, stop):
    nodes = 101
    count = -(-(nodes - 1) // TILE)
    near = set(range(max(start - 1, 0), min(stop + 1, nodes))) if stop > start else set()
    expected = [i for i in range(count) if near & set(range(i * TILE, min((i + 1) * TILE, nodes - 1) + 1))]
    rows, cols = touched_tiles((slice(start, stop), slice(0, nodes)), (nodes, nodes))
    assert list(rows) == expected and list(cols) == list(range(count))


@pytest.fixture(scope="module")
def work():
    scene = build_scene(EpisodeConfig.default().scene_config())
    with OffscreenRenderer(scene.model, 320, 240) as renderer:
        yield scene, renderer


def test_a_windowed_upload_draws_what_a_whole_upload_draws(work):
    scene, renderer = work
    scene.reset()
    renderer.upload_heightfield(scene.hfield_id)
    rows, cols = scene.config.work_nodes()
    heights = scene.pristine_heights.copy()
    window = (slice(rows.start + 20, rows.start + 45), slice(cols.start + 30, cols.start + 62))
    rng = np.random.default_rng(1)
    heights[window] -= rng.uniform(0.0, 0.002, heights[window].shape)
    before = renderer.render(scene.data, "closeup")
    write_heights(scene.model, scene.hfield_id, heights, window)
    patch = renderer._tiles[1]
    sent = []
    upload = patch.upload
    patch.upload = lambda *args: sent.append(upload(*args)) or sent[-1]
    try:
        renderer.upload_heightfield(scene.hfield_id, window)
        windowed = renderer.render(scene.data, "closeup")
        renderer.upload_heightfield(scene.hfield_id, window)  # nothing changed since: nothing sent
        renderer.upload_heightfield(scene.hfield_id)
        whole = renderer.render(scene.data, "closeup")
    finally:
        patch.upload = upload
        scene.reset()
        renderer.upload_heightfield(scene.hfield_id)
    assert np.abs(windowed.astype(int) - before).sum() > 0  # the cut is drawn
    np.testing.assert_array_equal(windowed, whole)
    # patch rows 19-45 and columns 29-62 (the window and a node around it for the normals) lie in
    # tile rows 1-2 and columns 1-3 (tile k: nodes 16 k .. 16 k + 16); then none; then all 7 x 7
    assert sent == [6, 0, 49] and patch.tiles == (7, 7)


def test_a_strided_window_is_refused_and_an_empty_one_sends_nothing(work, monkeypatch):
    scene, renderer = work
    scene.reset()
    renderer.upload_heightfield(scene.hfield_id)
    patch = renderer._tiles[1]
    with pytest.raises(ParameterError, match="unit steps"):
        patch.upload((slice(0, 101, 10), slice(0, 101, 10)))  # its rows would be read as strided coordinates
    with pytest.raises(ParameterError, match="unit steps"):
        renderer.upload_heightfield(scene.hfield_id, (slice(0, 50, 2), slice(0, 50)))
    calls = []
    monkeypatch.setattr(rendering, "upload_heightfield", lambda *args, **kwargs: calls.append(args))
    monkeypatch.setattr(patch, "upload", lambda *args: calls.append(args))
    renderer.upload_heightfield(scene.hfield_id, (slice(0, 0), slice(0, 0)))
    assert calls == []  # neither the twin nor a tile


def test_tile_size_does_not_change_the_picture(work, monkeypatch):
    scene, renderer = work
    center = scene.config.tissue_center
    x, y = np.meshgrid(scene.grid_x, scene.grid_y)
    heights = scene.pristine_heights - 0.0015 * np.exp(-((x - center[0]) ** 2 + (y - center[1]) ** 2) / 2e-6)
    write_heights(scene.model, scene.hfield_id, heights)
    try:
        renderer.upload_heightfield(scene.hfield_id)
        tiled = renderer.render(scene.data, "closeup")
        monkeypatch.setattr(tiles, "TILE", 1000)
        with OffscreenRenderer(scene.model, 320, 240) as whole:
            assert whole._tiles[1].tiles == (1, 1)
            np.testing.assert_array_equal(whole.render(scene.data, "closeup"), tiled)
    finally:
        scene.reset()
        renderer.upload_heightfield(scene.hfield_id)
