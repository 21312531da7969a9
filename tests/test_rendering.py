"""Tests of lasersim.envs.rendering: offscreen frames that follow the physics."""

import mujoco
import numpy as np
import pytest

from lasersim.envs.arm import set_kinematic
from lasersim.envs.episode_config import EpisodeConfig
from lasersim.envs.firing import BeamMissError, beam_axis, delivered_beam
from lasersim.envs.heightfield import write_heights
from lasersim.envs.rendering import OffscreenRenderer, project
from lasersim.envs.scene import build_scene
from lasersim.envs.tissue_colours import CRITICAL_RGB, OVERCUT_RGB, tissue_colours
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
    # every changed pixel is near the crater's image (the raking light shades its slopes out to
    # ~3.5 sigma = 3.5 mm at ~7 cm: tens of pixels)
    assert np.hypot(rows - row, cols - col).max() < 0.3 * W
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
    assert pixel[1] < before[row, col, 1] - 40  # the damage colour is crimson on pink tissue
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


# -- the default episode's work cell: work patch at full resolution, close-up framed on it ---------------


@pytest.fixture(scope="module")
def work():
    """The default episode's scene (work box around the raster) and a renderer of it."""
    scene = build_scene(EpisodeConfig.default().scene_config())
    with OffscreenRenderer(scene.model, W, H) as renderer:
        yield scene, renderer


@pytest.fixture
def fresh_work(work):
    scene, renderer = work
    scene.reset()
    renderer.upload_heightfield(scene.hfield_id)
    renderer.paint_tissue(np.zeros(scene.pristine_heights.shape))
    renderer.set_critical(None)
    yield scene, renderer
    scene.reset()
    renderer.upload_heightfield(scene.hfield_id)
    renderer.paint_tissue(np.zeros(scene.pristine_heights.shape))
    renderer.set_critical(None)


def _rays(scene, camera, pixels):
    """Distance along the camera axis to where each pixel's ray meets the physics tissue geom, m."""
    camera_id = scene.model.camera(camera).id
    rotation = scene.data.cam_xmat[camera_id].reshape(3, 3)
    origin = scene.data.cam_xpos[camera_id]
    focal = 0.5 * H / np.tan(np.radians(scene.model.cam_fovy[camera_id]) / 2)
    groups = np.zeros(mujoco.mjNGROUP, dtype=np.uint8)
    groups[scene.model.geom_group[scene.tissue_geom_id]] = 1
    out = []
    for col, row in pixels:
        local = np.array([col + 0.5 - W / 2, H / 2 - row - 0.5, -focal])
        direction = rotation @ (local / np.linalg.norm(local))
        hit = np.array([-1], dtype=np.int32)
        distance = mujoco.mj_ray(scene.model, scene.data, origin, direction, groups, 1, -1, hit)
        assert hit[0] == scene.tissue_geom_id
        out.append(distance * (direction @ -rotation[:, 2]))
    return np.array(out)


def test_the_drawn_surface_is_the_physics_surface_in_the_work_window(fresh_work, fresh, renderer):
    """Depth rendered over a crater equals ray casts on the 0.1 mm physics field; a coarse twin alone does not."""
    errors = {}
    for name, (scene, view) in (("patch", fresh_work), ("twin", (fresh, renderer))):
        center, heights, _ = _crater(scene, dx=0.001, dy=-0.001, depth=0.002, sigma=0.0006)
        write_heights(scene.model, scene.hfield_id, heights)
        view.upload_heightfield(scene.hfield_id)
        depth = view.render(scene.data, "closeup", depth=True)
        col, row = _pixel(scene, "closeup", center) if name == "twin" else np.round(
            project(scene.model, scene.data, "closeup", [center], W, H)[0]).astype(int)
        pixels = [(c, r) for r in range(row - 12, row + 13, 3) for c in range(col - 12, col + 13, 3)]
        drawn = np.array([depth[r, c] for c, r in pixels])
        errors[name] = np.abs(drawn - _rays(scene, "closeup", pixels)).max()
    assert errors["patch"] < 2e-5  # 20 um: the same triangles (GL rasterises at pixel centres)
    assert errors["twin"] > 5 * errors["patch"]


def test_the_close_up_frames_the_work_box(fresh_work):
    scene, _ = fresh_work
    x0, x1, y0, y1 = scene.config.work_box
    center = np.asarray(scene.config.tissue_center)
    corners = center + np.array([[x, y, 0.0] for x in (x0, x1) for y in (y0, y1)])
    pixels = project(scene.model, scene.data, "closeup", corners, W, H)
    assert (pixels >= 0).all() and (pixels[:, 0] < W).all() and (pixels[:, 1] < H).all()
    assert np.ptp(pixels[:, 0]) > 0.6 * W  # the box fills the view, not a corner of it


def test_depth_colours_the_cut_and_overcut_only_where_the_mask_is(fresh_work):
    scene, renderer = fresh_work
    before = renderer.render(scene.data, "closeup")
    center, heights, r2 = _crater(scene, dx=0.0, dy=0.0, depth=0.002, sigma=0.0008)
    depth = scene.pristine_heights - heights
    damage = (r2 < 0.0015**2) & ((scene.grid_x - center[0]) > 0.0005)[None, :]  # the crater's +x side
    write_heights(scene.model, scene.hfield_id, heights)
    renderer.upload_heightfield(scene.hfield_id)
    renderer.paint_tissue(depth, damage)
    # the textures hold the colours of the field's nodes (whole field; the patch its block), rows flipped
    full, patch = renderer._textures
    image = tissue_colours(depth, damage)
    np.testing.assert_array_equal(renderer.texture(full[0])[..., :3], image[::-1])
    np.testing.assert_array_equal(renderer.texture(patch[0])[..., :3], image[patch[1], patch[2]][::-1])
    after = renderer.render(scene.data, "closeup").astype(int)
    # cut, uncut: the crater's rim (1 mm deep, not over-cut) is coloured; far tissue is not
    rim = center + [-0.0012, 0.0, heights[150, 138] - center[2]]
    col, row = np.round(project(scene.model, scene.data, "closeup", [rim], W, H)[0]).astype(int)
    assert np.abs(after[row, col] - before[row, col]).sum() > 80
    far = np.round(project(scene.model, scene.data, "closeup", [center + [0.0045, 0.0045, 0.0]], W, H)[0]).astype(int)
    np.testing.assert_array_equal(after[far[1], far[0]], before[far[1], far[0]])
    # crimson pixels: only on the image of the damage mask (within 2 px), and there
    red, green, blue = after[..., 0], after[..., 1], after[..., 2]
    crimson = (green < 0.3 * red) & (blue < 0.6 * red) & (red > 60)
    rows, cols = np.nonzero(damage)
    points = np.column_stack([scene.grid_x[cols], scene.grid_y[rows], heights[rows, cols]])
    mask_pixels = np.round(project(scene.model, scene.data, "closeup", points, W, H)).astype(int)
    on_mask = np.zeros((H, W), bool)
    for dr in range(-2, 3):
        for dc in range(-2, 3):
            on_mask[np.clip(mask_pixels[:, 1] + dr, 0, H - 1), np.clip(mask_pixels[:, 0] + dc, 0, W - 1)] = True
    assert crimson.sum() > 20 and not (crimson & ~on_mask).any()
    assert OVERCUT_RGB[0] > 2 * OVERCUT_RGB[1]  # the colour the test looks for


def test_a_critical_map_shows_where_the_cut_exposed_it(fresh_work):
    scene, renderer = fresh_work
    center, heights, r2 = _crater(scene, dx=0.0, dy=0.0, depth=0.002, sigma=0.0008)
    critical = np.full(heights.shape, np.inf)
    critical[:, scene.grid_x < center[0] - 0.0025] = 0.0  # a structure at the surface, 2.5 mm left: exposed
    critical[r2 < 0.001**2] = 1.5e-3  # one 1.5 mm under the crater's centre: exposed by the 2 mm cut
    write_heights(scene.model, scene.hfield_id, heights)
    renderer.upload_heightfield(scene.hfield_id)
    renderer.paint_tissue(scene.pristine_heights - heights)
    plain = renderer.render(scene.data, "closeup").astype(int)
    renderer.set_critical(critical)
    shown = renderer.render(scene.data, "closeup").astype(int)
    bottom = center + [0.0, 0.0, heights[150, 150] - center[2]]
    col, row = np.round(project(scene.model, scene.data, "closeup", [bottom], W, H)[0]).astype(int)
    white = np.asarray(CRITICAL_RGB) * 255
    assert np.abs(shown[row, col] - white).max() < np.abs(plain[row, col] - white).max() - 60
    far = np.round(project(scene.model, scene.data, "closeup", [center + [0.004, 0.004, 0.0]], W, H)[0]).astype(int)
    np.testing.assert_array_equal(shown[far[1], far[0]], plain[far[1], far[0]])
    with pytest.raises(ParameterError, match="critical_depth_m"):
        renderer.set_critical(np.zeros((3, 3)))


def test_a_near_critical_lesion_paints_its_tube_where_it_lies():
    """LaserSurgery hands the lesion's critical tube to the renderer: striped over the tube's footprint only."""
    from lasersim.envs.surgery import LaserSurgery

    default = EpisodeConfig.default()
    tube = {"kind": "near_critical", "lesion": default.boundary, "start": [-0.004, 0.0015, -0.0014],
            "end": [0.004, 0.0015, -0.0014], "diameter": 0.00085}
    surgery = LaserSurgery(EpisodeConfig.from_dict({"boundary": tube, "raster_size": [0.0012, 0.0]}),
                           arm="kinematic", render=(W, H))
    try:
        critical = surgery.renderer._critical
        rows, cols = surgery.scene.config.work_nodes()
        y = surgery.tissue.y[rows] - surgery.config.scene_config().tissue_center[1]
        x = surgery.tissue.x[cols] - surgery.config.scene_config().tissue_center[0]
        finite = np.isfinite(critical[rows, cols])
        footprint = (np.abs(y - 0.0015) < 0.000425)[:, None] & (np.abs(x) <= 0.004 + 1e-9)[None, :]
        np.testing.assert_array_equal(finite, footprint)
        assert np.isinf(critical[: rows.start]).all()  # outside the work patch: none drawn
        np.testing.assert_allclose(critical[rows, cols][footprint].min(), 0.0014 - 0.000425, atol=5e-6)
    finally:
        surgery.close()


def _gl_texture(renderer, texture_id):
    """The texels the GL context holds for ``texture_id`` (level 0), (height, width, 4) uint8."""
    from OpenGL import GL

    context = renderer._context()
    GL.glActiveTexture(GL.GL_TEXTURE0)
    GL.glBindTexture(GL.GL_TEXTURE_2D, context.texture[texture_id])
    shape = renderer.texture(texture_id).shape
    data = GL.glGetTexImage(GL.GL_TEXTURE_2D, 0, GL.GL_RGBA, GL.GL_UNSIGNED_BYTE)
    return np.frombuffer(data, np.uint8).reshape(shape[0], shape[1], 4)


def test_a_windowed_paint_uploads_what_a_whole_paint_would(fresh_work):
    """Painting only a pulse's window leaves the model's and the GL context's texels equal to a whole repaint."""
    scene, renderer = fresh_work
    critical = np.full(scene.pristine_heights.shape, np.inf)
    critical[140:170, 100:200] = 1e-3  # stripes across the window's edge: their phase must not shift
    renderer.set_critical(critical)
    center, heights, r2 = _crater(scene, dx=0.0005, dy=-0.0005, depth=0.0015, sigma=0.0006)
    depth = scene.pristine_heights - heights
    damage = r2 < 0.0008**2
    rows, cols = np.nonzero(depth > 0)
    window = (slice(rows.min(), rows.max() + 1), slice(cols.min(), cols.max() + 1))
    assert 0 < rows.min() and rows.max() + 1 < depth.shape[0]  # a window, not the whole field
    renderer.paint_tissue(depth, damage, window=window)
    windowed = [renderer.texture(texture_id).copy() for texture_id, _, _ in renderer._textures]
    uploaded = [_gl_texture(renderer, texture_id) for texture_id, _, _ in renderer._textures]
    renderer.paint_tissue(depth, damage)
    for (texture_id, span_rows, span_cols), painted, sent in zip(renderer._textures, windowed, uploaded):
        whole = renderer.texture(texture_id)
        np.testing.assert_array_equal(painted, whole)
        np.testing.assert_array_equal(sent, whole)  # what GL samples is what the model holds
        image = tissue_colours(depth, damage, critical)[span_rows, span_cols][::-1]
        np.testing.assert_array_equal(whole[..., :3], image)
        assert (whole[..., 3] == 255).all()
    before = [renderer.texture(texture_id).copy() for texture_id, _, _ in renderer._textures]
    renderer.paint_tissue(np.zeros_like(depth), None, window=(slice(5, 5), slice(0, 10)))  # empty: nothing
    for (texture_id, _, _), kept in zip(renderer._textures, before):
        np.testing.assert_array_equal(renderer.texture(texture_id), kept)
    for bad in ((slice(0, 10),), (slice(0, 10, 2), slice(0, 10)), "rows"):
        with pytest.raises(ParameterError, match="window"):
            renderer.paint_tissue(depth, damage, window=bad)
