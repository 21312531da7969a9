"""Tests of lasersim.envs.rendering: offscreen frames that follow the physics."""

import numpy as np
import pytest

from lasersim.envs.arm import set_kinematic
from lasersim.envs.firing import BeamMissError, beam_axis, delivered_beam
from lasersim.envs.heightfield import write_heights
from lasersim.envs.rendering import OffscreenRenderer, project
from lasersim.errors import ParameterError

W, H = 320, 240


@pytest.fixture(scope="module")
def renderer(scene):
    with OffscreenRenderer(scene.model, W, H) as renderer:
        yield renderer


@pytest.fixture
def fresh(scene, renderer):
    scene.reset()
    renderer.upload_heightfield(scene.hfield_id)
    renderer.set_damage(None)
    yield scene
    scene.reset()
    renderer.upload_heightfield(scene.hfield_id)
    renderer.set_damage(None)


def _crater(scene, dx=0.006, dy=0.004, depth=0.0015, sigma=0.001):
    c = np.asarray(scene.config.tissue_center) + [dx, dy, 0.0]
    x, y = np.meshgrid(scene.grid_x, scene.grid_y)
    r2 = (x - c[0]) ** 2 + (y - c[1]) ** 2
    return c, scene.pristine_heights - depth * np.exp(-r2 / (2 * sigma**2)), r2


def _pixel(scene, camera, point):
    return np.round(project(scene.model, scene.data, camera, [point], W, H)[0]).astype(int)


def test_frames_are_images_of_the_scene(fresh, renderer):
    for camera in ("wide", "closeup"):
        frame = renderer.render(fresh.data, camera)
        assert frame.shape == (H, W, 3) and frame.dtype == np.uint8
        assert frame.std() > 10  # not blank
    both = renderer.side_by_side(fresh.data)
    assert both.shape == (H, 2 * W, 3)
    np.testing.assert_array_equal(both[:, W:], renderer.render(fresh.data, "closeup"))


def test_the_close_up_shows_a_crater_where_it_was_cut_and_reset_restores_the_picture(fresh, renderer):
    before = renderer.render(fresh.data, "closeup")
    center, heights, _ = _crater(fresh)
    write_heights(fresh.model, fresh.hfield_id, heights)
    np.testing.assert_array_equal(renderer.render(fresh.data, "closeup"), before)  # not uploaded yet
    renderer.upload_heightfield(fresh.hfield_id)
    after = renderer.render(fresh.data, "closeup")
    changed = np.abs(after.astype(int) - before.astype(int)).sum(axis=2) > 0
    col, row = _pixel(fresh, "closeup", center)
    assert changed[row - 4 : row + 5, col - 4 : col + 5].any()
    rows, cols = np.nonzero(changed)
    # every changed pixel is near the crater's image (3 sigma = 3 mm at ~7 cm: tens of pixels)
    assert np.hypot(rows - row, cols - col).max() < 0.25 * W
    write_heights(fresh.model, fresh.hfield_id, fresh.pristine_heights)
    renderer.upload_heightfield(fresh.hfield_id)
    np.testing.assert_array_equal(renderer.render(fresh.data, "closeup"), before)


def test_damage_is_coloured_where_the_mask_is(fresh, renderer):
    before = renderer.render(fresh.data, "closeup")
    center, _, r2 = _crater(fresh)
    renderer.set_damage(r2 < 0.002**2)
    after = renderer.render(fresh.data, "closeup")
    col, row = _pixel(fresh, "closeup", center)
    pixel = after[row, col].astype(int)
    assert pixel[1] > before[row, col, 1] + 40  # the damage colour is yellow on pink tissue
    far_col, far_row = _pixel(fresh, "closeup", center - [0.012, 0.012, 0.0])
    np.testing.assert_array_equal(after[far_row, far_col], before[far_row, far_col])
    renderer.set_damage(None)
    np.testing.assert_array_equal(renderer.render(fresh.data, "closeup"), before)
    with pytest.raises(ValueError):
        renderer.set_damage(np.zeros((3, 3), dtype=bool))


def test_the_beam_is_drawn_only_while_firing(fresh, renderer):
    idle = renderer.render(fresh.data, "closeup")
    firing = renderer.render(fresh.data, "closeup", firing=True)
    site = fresh.data.site_xpos[fresh.laser_site_id]
    center = np.asarray(fresh.config.tissue_center)
    on_beam = center + 0.2 * (site - center)  # 1 cm above the surface, inside the close-up frame
    col, row = _pixel(fresh, "closeup", on_beam)
    assert not np.array_equal(idle, firing)
    red = firing[row - 1 : row + 2, col - 1 : col + 2].astype(int)
    assert (red[..., 0] > red[..., 1] + 80).any()
    np.testing.assert_array_equal(renderer.render(fresh.data, "closeup"), idle)


def test_a_beam_that_misses_the_tissue_is_drawn_as_a_stub(fresh, renderer):
    """Issue 8: the miss branch called beam_axis without importing it (NameError on every miss)."""
    q = fresh.home_qpos.copy()
    q[0] += 1.5  # the base turned a quarter: the laser points beside the tissue block
    set_kinematic(fresh.model, fresh.data, q)
    with pytest.raises(BeamMissError):
        delivered_beam(fresh.model, fresh.data, fresh.laser_site_id, fresh.tissue_geom_id)
    idle = renderer.render(fresh.data, "wide")
    firing = renderer.render(fresh.data, "wide", firing=True)
    assert not np.array_equal(idle, firing)  # the 10 cm stub along the laser's axis is drawn
    site = fresh.data.site_xpos[fresh.laser_site_id]
    col, row = _pixel(fresh, "wide", site + 0.05 * beam_axis(fresh.data, fresh.laser_site_id))
    assert 0 <= col < W and 0 <= row < H
    red = firing[max(row - 2, 0) : row + 3, max(col - 2, 0) : col + 3].astype(int)
    assert (red[..., 0] > red[..., 1] + 80).any()


def test_depth_is_finite_and_metric(fresh, renderer):
    depth = renderer.render(fresh.data, "closeup", depth=True)
    assert depth.shape == (H, W) and depth.dtype == np.float32
    assert np.isfinite(depth).all() and (depth > 0).all()
    center = np.asarray(fresh.config.tissue_center)
    col, row = _pixel(fresh, "closeup", center)
    camera = fresh.model.camera("closeup").id
    along_axis = -(center - fresh.data.cam_xpos[camera]) @ fresh.data.cam_xmat[camera].reshape(3, 3)[:, 2]
    assert depth[row, col] == pytest.approx(along_axis, abs=1e-3)


def test_bad_camera_and_closed_renderer(scene):
    with OffscreenRenderer(scene.model, 64, 48) as small:
        with pytest.raises(ParameterError, match="unknown camera"):
            small.render(scene.data, "top")
    with pytest.raises(ParameterError, match="closed"):
        small.render(scene.data, "wide")
    with pytest.raises(ParameterError):
        OffscreenRenderer(scene.model, 0, 48)
