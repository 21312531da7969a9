r"""Offscreen frames of the work cell: cameras, the beam while firing, the damage colours.

``MUJOCO_GL`` defaults to ``egl`` (headless Mesa; :mod:`lasersim.headless`, imported by
:mod:`lasersim.envs` before MuJoCo); set it beforehand to choose another backend.

One :class:`OffscreenRenderer` owns one GL context (a :class:`mujoco.Renderer`),
re-used for every frame: shadows, reflections and the skybox are off. What it draws:

* the visual twin of the tissue heightfield and its work patch at the full resolution
  (see :mod:`lasersim.envs.heightfield`), current only after
  :meth:`OffscreenRenderer.upload_heightfield`;
* the tissue's colours (:func:`lasersim.envs.tissue_colours.tissue_colours`: cut depth on
  viridis, over-cut, critical structures): :meth:`OffscreenRenderer.paint_tissue` takes the
  ``(nrow, ncol)`` cut depth and over-cut mask (:meth:`~OffscreenRenderer.set_damage` the
  mask alone, :meth:`~OffscreenRenderer.set_critical` an optional critical-structure map),
  writes the ``tissue_damage`` texture that spans the twin and the ``tissue_work_colour``
  texture that spans the patch (texture row 0 is the +y edge, hence a row flip) and
  uploads them, with a ``window`` only the texels a pulse changed (``glTexSubImage2D``
  through PyOpenGL; sampled at the nearest texel, without mipmaps);
* the beam while firing (``firing=True``): a capsule of the spot's diameter from the
  laser site along its +z to where the ray meets the tissue
  (:func:`lasersim.envs.firing.delivered_beam`).

:func:`project` maps world points to pixel coordinates of a fixed camera (a pinhole
with MuJoCo's vertical field of view), for locating a crater in a frame.
"""

from __future__ import annotations

import time

import mujoco
import numpy as np

from lasersim.benchmarking import best_of
from lasersim.envs.firing import BeamMissError, beam_axis, delivered_beam
from lasersim.envs.heightfield import upload_heightfield, visual_twin, work_patch
from lasersim.envs.heightfield_tiles import TiledHeightfield
from lasersim.envs.tissue_colours import DEPTH_RANGE, tissue_colours
from lasersim.errors import ParameterError
from lasersim.grid_window import unit_window
from lasersim.validation import as_array, as_points

BEAM_RGBA = (1.0, 0.15, 0.05, 0.85)
"""Colour of the drawn beam."""

BEAM_RADIUS = 0.0004
"""Radius of the drawn beam, m (the CO2 laser's 0.8 mm 1/e^2 spot)."""


def _camera_id(model: mujoco.MjModel, camera: str | int) -> int:
    if isinstance(camera, str):
        camera_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    else:
        camera_id = camera
    if not 0 <= camera_id < model.ncam:
        names = [model.camera(i).name for i in range(model.ncam)]
        raise ParameterError(f"unknown camera {camera!r}; the model has {names}")
    return int(camera_id)


def project(
    model: mujoco.MjModel, data: mujoco.MjData, camera: str | int, points, width: int, height: int
) -> np.ndarray:
    r"""Pixel coordinates ``(N, 2)`` (column, row) of world ``points`` in a fixed camera's image.

    With the camera frame :math:`(R, p)` (looking along its -z, +y up) and
    :math:`f = (h/2)/\tan(\text{fovy}/2)`: :math:`c = R^T (x - p)`,
    column :math:`= w/2 + f c_x / (-c_z)`, row :math:`= h/2 - f c_y / (-c_z)`.
    """
    points = as_points(points)
    camera_id = _camera_id(model, camera)
    rotation = data.cam_xmat[camera_id].reshape(3, 3)
    local = (points - data.cam_xpos[camera_id]) @ rotation
    focal = 0.5 * height / np.tan(np.radians(model.cam_fovy[camera_id]) / 2)
    depth = -local[:, 2]
    columns = width / 2 + focal * local[:, 0] / depth
    rows = height / 2 - focal * local[:, 1] / depth
    return np.column_stack([columns, rows])


def texels(model: mujoco.MjModel, texture_id: int) -> np.ndarray:
    """The model's data of texture ``texture_id``, (height, width, nchannel) uint8: a view."""
    start = int(model.tex_adr[texture_id])
    shape = (int(model.tex_height[texture_id]), int(model.tex_width[texture_id]), int(model.tex_nchannel[texture_id]))
    return model.tex_data[start : start + int(np.prod(shape))].reshape(shape)


def painted_textures(
    model: mujoco.MjModel,
    tissue_hfield: str = "tissue",
    damage_texture: str = "tissue_damage",
    work_texture: str = "tissue_work_colour",
) -> list[tuple[int, slice, slice]]:
    """The textures the tissue's colours are painted on: (texture id, field rows, field columns) each spans.

    ``damage_texture`` spans the whole field (its shape is the field's); ``work_texture`` the
    work patch of ``tissue_hfield``, if both exist. Empty without ``damage_texture``.
    """
    texture = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXTURE, damage_texture)
    if texture < 0:
        return []
    textures = [(int(texture), slice(0, int(model.tex_height[texture])), slice(0, int(model.tex_width[texture])))]
    hfield = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_HFIELD, tissue_hfield)
    patch = None if hfield < 0 else work_patch(model, hfield)
    texture = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXTURE, work_texture)
    if patch is not None and texture >= 0:
        textures.append((int(texture), patch[1], patch[2]))
    return textures


def paint_texels(model: mujoco.MjModel, textures, image: np.ndarray) -> None:
    """Write the (nrow, ncol, 3) field image into ``textures`` (:func:`painted_textures`) of the model.

    Texture row 0 is the +y edge, hence the row flip; a fourth channel is left as it is.
    """
    for texture_id, rows, cols in textures:
        texels(model, texture_id)[..., :3] = image[rows, cols][::-1]


class OffscreenRenderer:
    """Headless RGB and depth frames of a lasersim scene.

    Args:
        model: Compiled model (its offscreen buffer is enlarged if smaller than the frame).
        width, height: Frame size, pixels.
        laser_site: Site the beam starts from (+z = beam).
        tissue_geom: Geom the beam ends on.
        tissue_hfield: The physics heightfield (its work patch, if any, is painted too).
        damage_texture: The texture spanning the whole heightfield that :meth:`paint_tissue` writes.
        work_texture: The texture of the work patch.
        depth_range_m: Cut depth at the top of the colormap, m.
        tiles: Draw the work patch in tiles (:meth:`upload_heightfield`); False: with MuJoCo's own
            whole-field lists (``mjr_uploadHField``), the reference of ``lasersim bench episode``.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        width: int = 640,
        height: int = 480,
        *,
        laser_site: str = "laser",
        tissue_geom: str = "tissue",
        tissue_hfield: str = "tissue",
        damage_texture: str = "tissue_damage",
        work_texture: str = "tissue_work_colour",
        depth_range_m: float = DEPTH_RANGE,
        tiles: bool = True,
    ) -> None:
        for name, value in (("width", width), ("height", height)):
            if int(value) != value or not 16 <= value <= 4096:
                raise ParameterError(f"{name} must be an integer in [16, 4096], got {value}")
        self.model = model
        self.width, self.height = int(width), int(height)
        self.depth_range_m = float(depth_range_m)
        global_ = model.vis.global_
        global_.offwidth = max(global_.offwidth, self.width)
        global_.offheight = max(global_.offheight, self.height)
        self._site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, laser_site)
        self._tissue_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, tissue_geom)
        self._textures = painted_textures(model, tissue_hfield, damage_texture, work_texture)
        self._depth = self._damage = self._critical = None
        if self._textures:
            self._shape = (self._textures[0][1].stop, self._textures[0][2].stop)
            self._depth, self._damage = np.zeros(self._shape), np.zeros(self._shape, dtype=bool)
        self._renderer = mujoco.Renderer(model, self.height, self.width)
        flags = self._renderer.scene.flags
        for flag in ("mjRND_SHADOW", "mjRND_REFLECTION", "mjRND_SKYBOX"):
            flags[getattr(mujoco.mjtRndFlag, flag)] = False
        self._option = mujoco.MjvOption()
        self._filter_textures()
        hfield = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_HFIELD, tissue_hfield)
        patch = None if hfield < 0 or not tiles else work_patch(model, hfield)
        # (field id, the patch's tiles, its field rows and columns)
        self._tiles = None if patch is None else (
            hfield, TiledHeightfield(model, self._context(), patch[0]), *patch[1:]
        )

    def _filter_textures(self) -> None:
        """Nearest-texel sampling of the painted textures: each node's own colour, no mipmaps.

        MuJoCo's default (trilinear, mipmaps) blends neighbouring nodes and, through the
        texture's wrap-around (its coordinates run over [-1, 0]), the patch's far edge into
        its near one (thin dark lines along the work box); on llvmpipe nearest sampling also
        costs 10-20 % less CPU per close-up frame than bilinear, 20-30 % less than trilinear.
        """
        from OpenGL import GL

        context = self._context()
        GL.glActiveTexture(GL.GL_TEXTURE0)
        for texture_id, _, _ in self._textures:
            GL.glBindTexture(GL.GL_TEXTURE_2D, context.texture[texture_id])
            for parameter in (GL.GL_TEXTURE_MIN_FILTER, GL.GL_TEXTURE_MAG_FILTER):
                GL.glTexParameteri(GL.GL_TEXTURE_2D, parameter, GL.GL_NEAREST)

    # GL context access: mujoco.Renderer keeps its MjrContext and GL context private.
    def _context(self) -> mujoco.MjrContext:
        renderer = self._renderer
        if renderer._mjr_context is None:
            raise ParameterError("the renderer is closed")
        if renderer._gl_context is not None:
            renderer._gl_context.make_current()
        return renderer._mjr_context

    def texture(self, texture_id: int) -> np.ndarray:
        """The model's data of a texture, (height, width, nchannel) uint8: a view, what was last uploaded."""
        return texels(self.model, texture_id)

    def upload_heightfield(self, hfield_id: int, window: tuple[slice, slice] | None = None) -> None:
        """Make the drawn tissue match ``model.hfield_data`` of ``hfield_id`` (after a write or reset).

        The work patch of the renderer's tissue heightfield is drawn in tiles
        (:class:`~lasersim.envs.heightfield_tiles.TiledHeightfield`): with a ``window`` (unit-step
        field node slices: the nodes written since the last upload) only the tiles it touches are
        re-sent, and the twin (MuJoCo's ``mjr_uploadHField``, whole) only if the window reaches
        the patch's edge or beyond (the twin's nodes strictly inside the patch stay at the floor).
        None: everything.
        """
        context = self._context()
        if self._tiles is None or hfield_id != self._tiles[0]:
            upload_heightfield(self.model, context, hfield_id)
            return
        _, tiles, rows, cols = self._tiles
        if window is None:
            upload_heightfield(self.model, context, hfield_id, patch=False)
            tiles.upload()
            return
        model = self.model
        window = unit_window(window, (int(model.hfield_nrow[hfield_id]), int(model.hfield_ncol[hfield_id])))
        if any(w.start >= w.stop for w in window):  # nothing written
            return
        spans = list(zip(window, (rows, cols)))
        inside = [slice(max(w.start - s.start, 0), min(w.stop, s.stop) - s.start) for w, s in spans]
        if visual_twin(model, hfield_id) is None or any(w.start <= s.start or w.stop >= s.stop for w, s in spans):
            upload_heightfield(model, context, hfield_id, patch=False)  # the drawn field outside the patch
        if all(span.start < span.stop for span in inside):
            tiles.upload((inside[0], inside[1]))

    def _check_paintable(self) -> None:
        if not self._textures:
            raise ParameterError("the model has no damage texture")

    def paint_tissue(self, depth_m, damage=None, window: tuple[slice, slice] | None = None) -> None:
        """Colour the tissue by cut depth and over-cut, and upload the textures.

        Args:
            depth_m: (nrow, ncol) cut depth below the pristine surface, m (row = y, column = x).
            damage: (nrow, ncol) bool over-cut mask; None: none.
            window: (row slice, column slice) of unit-step slices: only these nodes changed since the
                last paint (e.g. the window a pulse carved); only they are recoloured and uploaded. None: all.
        """
        self._check_paintable()
        depth = as_array(depth_m, "depth_m", self._shape)
        mask = np.zeros(self._shape, dtype=bool) if damage is None else as_array(damage, "damage", self._shape) > 0
        self._depth, self._damage = depth, mask
        self._paint(window)

    def set_damage(self, mask) -> None:
        """Colour the over-cut cells ``mask`` (nrow, ncol) bool; ``None`` clears; the depth shown stays."""
        self._check_paintable()
        self.paint_tissue(self._depth, mask)

    def set_critical(self, critical_depth_m) -> None:
        """Show critical structures: (nrow, ncol) depth of their top below the pristine surface, m
        (``inf`` where there is none); ``None`` removes them. Kept until changed."""
        self._check_paintable()
        if critical_depth_m is not None:
            critical = np.asarray(critical_depth_m, dtype=float)
            if critical.shape != self._shape:
                raise ParameterError(f"critical_depth_m must have shape {self._shape}, got {critical.shape}")
            critical_depth_m = critical.copy()
        self._critical = critical_depth_m
        self._paint()

    def _paint(self, window: tuple[slice, slice] | None = None) -> None:
        """Recolour the nodes of ``window`` (None: all) in every painted texture and upload those texels.

        Texture row 0 is the +y edge: field row ``r`` of a texture spanning rows ``r0 .. r1 - 1``
        is texture row ``r1 - 1 - r``. The upload is ``glTexSubImage2D`` of the changed texels
        (``mjr_uploadTexture`` would send the whole texture and rebuild its mipmaps).
        """
        from OpenGL import GL

        rows, cols = (slice(0, n) for n in self._shape) if window is None else unit_window(window, self._shape)
        context = self._context()
        GL.glActiveTexture(GL.GL_TEXTURE0)
        for texture_id, span_rows, span_cols in self._textures:
            inside = [slice(max(w.start, s.start), min(w.stop, s.stop)) for w, s in ((rows, span_rows), (cols, span_cols))]
            if inside[0].start >= inside[0].stop or inside[1].start >= inside[1].stop:
                continue
            critical = None if self._critical is None else self._critical[inside[0], inside[1]]
            image = tissue_colours(self._depth[inside[0], inside[1]], self._damage[inside[0], inside[1]], critical,
                                   self.depth_range_m, origin=(inside[0].start, inside[1].start))
            texture = self.texture(texture_id)
            top = slice(span_rows.stop - inside[0].stop, span_rows.stop - inside[0].start)
            left = slice(inside[1].start - span_cols.start, inside[1].stop - span_cols.start)
            texture[top, left, :3] = image[::-1]
            GL.glBindTexture(GL.GL_TEXTURE_2D, context.texture[texture_id])
            GL.glTexSubImage2D(
                GL.GL_TEXTURE_2D, 0, left.start, top.start, left.stop - left.start, top.stop - top.start,
                GL.GL_RGBA if texture.shape[2] == 4 else GL.GL_RGB, GL.GL_UNSIGNED_BYTE,
                np.ascontiguousarray(texture[top, left]),
            )

    def _add_beam(self, data: mujoco.MjData) -> None:
        if self._site_id < 0:
            raise ParameterError("the model has no laser site to draw a beam from")
        start = data.site_xpos[self._site_id]
        try:
            end, _ = delivered_beam(self.model, data, self._site_id, self._tissue_id)
        except (BeamMissError, ParameterError):
            end = start + 0.1 * beam_axis(data, self._site_id)
        scene = self._renderer.scene
        # A capsule of the spot's size (close views) and a 2-pixel line (visible from afar).
        for kind, width in ((mujoco.mjtGeom.mjGEOM_CAPSULE, BEAM_RADIUS), (mujoco.mjtGeom.mjGEOM_LINE, 2.0)):
            if scene.ngeom >= scene.maxgeom:
                return
            geom = scene.geoms[scene.ngeom]
            rgba = np.asarray(BEAM_RGBA, dtype=np.float32)
            mujoco.mjv_initGeom(geom, kind, np.zeros(3), np.zeros(3), np.eye(3).ravel(), rgba)
            mujoco.mjv_connector(geom, kind, width, start, end)
            geom.emission = 1.0
            scene.ngeom += 1

    def render(
        self, data: mujoco.MjData, camera: str | int = "wide", *, depth: bool = False, firing: bool = False
    ) -> np.ndarray:
        """One frame from a model camera.

        Args:
            data: State to draw (kinematics current).
            camera: Camera name or id (``wide``, ``closeup``).
            depth: Return metric depth (H, W) float32, m, instead of RGB (H, W, 3) uint8.
            firing: Draw the beam.

        Returns:
            A fresh array.
        """
        renderer = self._renderer
        self._context()
        renderer.update_scene(data, _camera_id(self.model, camera), self._option)
        if firing:
            self._add_beam(data)
        if depth:
            renderer.enable_depth_rendering()
            try:
                return renderer.render()
            finally:
                renderer.disable_depth_rendering()
        return renderer.render()

    def side_by_side(
        self, data: mujoco.MjData, cameras=("wide", "closeup"), *, firing: bool = False
    ) -> np.ndarray:
        """RGB frames of ``cameras`` next to each other: (H, W * len(cameras), 3) uint8."""
        return np.concatenate([self.render(data, camera, firing=firing) for camera in cameras], axis=1)

    def close(self) -> None:
        """Free the GL context (idempotent)."""
        self._renderer.close()

    def __enter__(self) -> OffscreenRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def frame_cost(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    *,
    width: int = 640,
    height: int = 480,
    camera: str | int = "closeup",
    frames: int = 30,
    tiles: bool = True,
) -> tuple[float, float]:
    """Frames per second of :meth:`OffscreenRenderer.render` (RGB, one camera) and its CPU time per frame, ms.

    The rate is the best of 3 runs of ``frames`` frames (:func:`lasersim.benchmarking.best_of`),
    after a warm-up frame; the CPU time is the process's (every thread: llvmpipe rasterises on
    its own threads) over the 3 runs, which a loaded machine inflates less than the wall time.
    ``tiles``: :class:`OffscreenRenderer`'s. For ``lasersim bench episode``; a measurement, not a test.
    """
    if int(frames) != frames or frames < 1:
        raise ParameterError(f"frames must be an integer >= 1, got {frames}")
    with OffscreenRenderer(model, width, height, tiles=tiles) as renderer:

        def burst() -> None:
            for _ in range(frames):
                renderer.render(data, camera)

        renderer.render(data, camera)  # first-frame GL set-up
        start = time.process_time()
        seconds = best_of(burst, repeats=3, warmup=0)
        return frames / seconds, 1e3 * (time.process_time() - start) / (3 * frames)


def measure_fps(model: mujoco.MjModel, data: mujoco.MjData, **kwargs) -> float:
    """Frames per second of :meth:`OffscreenRenderer.render`: :func:`frame_cost`'s rate (same keywords)."""
    return frame_cost(model, data, **kwargs)[0]
