r"""Offscreen frames of the work cell: cameras, the beam while firing, the damage colours.

``MUJOCO_GL`` defaults to ``egl`` (headless Mesa; :mod:`lasersim.headless`, imported by
:mod:`lasersim.envs` before MuJoCo); set it beforehand to choose another backend.

One :class:`OffscreenRenderer` owns one GL context (a :class:`mujoco.Renderer`),
re-used for every frame: shadows, reflections and the skybox are off. What it draws:

* the visual twin of the tissue heightfield (see :mod:`lasersim.envs.heightfield`),
  current only after :meth:`OffscreenRenderer.upload_heightfield`;
* over-cut (healthy tissue removed) as colour: :meth:`OffscreenRenderer.set_damage`
  paints a boolean ``(nrow, ncol)`` mask into the ``tissue_damage`` texture that
  spans the heightfield (texture row 0 is the +y edge, hence a row flip) and
  uploads it;
* the beam while firing (``firing=True``): a capsule of the spot's diameter from the
  laser site along its +z to where the ray meets the tissue
  (:func:`lasersim.envs.firing.delivered_beam`).

:func:`project` maps world points to pixel coordinates of a fixed camera (a pinhole
with MuJoCo's vertical field of view), for locating a crater in a frame.
"""

from __future__ import annotations

import mujoco
import numpy as np

from lasersim.benchmarking import best_of
from lasersim.envs.firing import BeamMissError, beam_axis, delivered_beam
from lasersim.envs.heightfield import upload_heightfield
from lasersim.errors import ParameterError
from lasersim.validation import as_array, as_points

DAMAGE_RGB = (0.98, 0.86, 0.10)
"""Colour of over-cut (healthy tissue removed) cells."""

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


class OffscreenRenderer:
    """Headless RGB and depth frames of a lasersim scene.

    Args:
        model: Compiled model (its offscreen buffer is enlarged if smaller than the frame).
        width, height: Frame size, pixels.
        laser_site: Site the beam starts from (+z = beam).
        tissue_geom: Geom the beam ends on.
        damage_texture: The texture :meth:`set_damage` paints.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        width: int = 640,
        height: int = 480,
        *,
        laser_site: str = "laser",
        tissue_geom: str = "tissue",
        damage_texture: str = "tissue_damage",
    ) -> None:
        for name, value in (("width", width), ("height", height)):
            if int(value) != value or not 16 <= value <= 4096:
                raise ParameterError(f"{name} must be an integer in [16, 4096], got {value}")
        self.model = model
        self.width, self.height = int(width), int(height)
        global_ = model.vis.global_
        global_.offwidth = max(global_.offwidth, self.width)
        global_.offheight = max(global_.offheight, self.height)
        self._site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, laser_site)
        self._tissue_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, tissue_geom)
        self._texture_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXTURE, damage_texture)
        # The texture as the GL context receives it now: the undamaged look.
        self._pristine_texture = None if self._texture_id < 0 else self._texture().copy()
        self._damage = None
        if self._pristine_texture is not None:
            self._damage = np.zeros(self._pristine_texture.shape[:2], dtype=bool)
        self._renderer = mujoco.Renderer(model, self.height, self.width)
        flags = self._renderer.scene.flags
        for flag in ("mjRND_SHADOW", "mjRND_REFLECTION", "mjRND_SKYBOX"):
            flags[getattr(mujoco.mjtRndFlag, flag)] = False
        self._option = mujoco.MjvOption()

    # GL context access: mujoco.Renderer keeps its MjrContext and GL context private.
    def _context(self) -> mujoco.MjrContext:
        renderer = self._renderer
        if renderer._mjr_context is None:
            raise ParameterError("the renderer is closed")
        if renderer._gl_context is not None:
            renderer._gl_context.make_current()
        return renderer._mjr_context

    def _texture(self) -> np.ndarray:
        model, tex = self.model, self._texture_id
        start = model.tex_adr[tex]
        shape = (model.tex_height[tex], model.tex_width[tex], model.tex_nchannel[tex])
        return model.tex_data[start : start + int(np.prod(shape))].reshape(shape)

    def upload_heightfield(self, hfield_id: int) -> None:
        """Make the drawn tissue match ``model.hfield_data`` of ``hfield_id`` (after a write or reset)."""
        upload_heightfield(self.model, self._context(), hfield_id)

    def set_damage(self, mask) -> None:
        """Colour the over-cut cells: ``mask`` (nrow, ncol) bool (row = y, column = x); ``None`` clears.

        Writes the model's ``tissue_damage`` texture and uploads it (skipped when the
        mask is the one shown already).
        """
        if self._texture_id < 0:
            raise ParameterError("the model has no damage texture")
        texture = self._texture()
        shape = texture.shape[:2]
        mask = np.zeros(shape, dtype=bool) if mask is None else as_array(mask, "mask", shape).astype(bool)
        if np.array_equal(mask, self._damage):
            return  # what the GL texture already shows
        texture[...] = self._pristine_texture
        texture[mask[::-1]] = np.round(np.asarray(DAMAGE_RGB) * 255).astype(np.uint8)
        mujoco.mjr_uploadTexture(self.model, self._context(), self._texture_id)
        self._damage = mask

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


def measure_fps(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    *,
    width: int = 640,
    height: int = 480,
    camera: str | int = "closeup",
    frames: int = 30,
) -> float:
    """Frames per second of :meth:`OffscreenRenderer.render` (RGB, one camera).

    Best of 3 runs of ``frames`` frames (:func:`lasersim.benchmarking.best_of`), after
    a warm-up frame. For ``lasersim bench episode``; a measurement, not a test.
    """
    if int(frames) != frames or frames < 1:
        raise ParameterError(f"frames must be an integer >= 1, got {frames}")
    with OffscreenRenderer(model, width, height) as renderer:

        def burst() -> None:
            for _ in range(frames):
                renderer.render(data, camera)

        renderer.render(data, camera)  # first-frame GL set-up
        return frames / best_of(burst, repeats=3, warmup=0)
