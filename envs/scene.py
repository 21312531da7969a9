r"""The surgical work cell as a MuJoCo model, assembled with :class:`mujoco.MjSpec`.

Parts:

* ``assets/workcell.xml``: options (2 ms steps, ``implicitfast``, contacts off: the arm
  never touches anything, the IK keeps it clear), visual settings (no shadows, no
  multisampling), materials, light and floor.
* The arm named by ``SceneConfig.robot`` (a :class:`~lasersim.envs.robots.RobotSpec`: the
  UR5 by default, or the Franka Panda; both from ``example-robot-data``), loaded by
  :mod:`lasersim.envs.robots.loading` with its collision meshes and mounted on a table
  at :attr:`SceneConfig.mount`. Every arm body has ``gravcomp=1`` so that the position actuators
  (one per joint, critically damped) settle exactly on their target.
* ``assets/laser_tool.xml``: the laser on the arm's flange; site ``laser`` at the nozzle,
  its +z is the beam.
* The tissue block: heightfield ``tissue`` (geom ``tissue``, the only geom in group
  :data:`TISSUE_GROUP`, hidden in renders, hit by rays) on a pedestal; its coarser
  visual twin ``tissue_visual`` (every ``stride``-th node, group 0, textured with
  ``tissue_damage`` so that over-cut cells can be coloured, see
  :mod:`lasersim.envs.rendering`): a 301 x 301 heightfield is too many triangles for
  60 fps on a CPU renderer; with :attr:`SceneConfig.work_box`, the work patch
  ``tissue_work`` (the field's nodes under the box at the full 0.1 mm resolution, textured
  with ``tissue_work_colour``; the twin ducks under it, see :mod:`lasersim.envs.heightfield`);
  and an invisible box proxy ``tissue_proxy`` (group
  :data:`PROXY_GROUP`) for the IK's collision avoidance.
* Cameras ``wide`` (arm and tissue) and ``closeup`` (the tissue surface; framed on the
  work box when there is one, :func:`closeup_pose`).

Heightfield geometry. The tissue surface is a height :math:`h(x, y)` in world metres on
an ``(nrow, ncol)`` grid: node ``[row, col]`` is at ``(grid_x[col], grid_y[row])``
(row = y, column = x, MuJoCo's convention). The heightfield geom's frame sits
``config.max_depth`` below the pristine top surface; MuJoCo's elevation is
``hfield_data * size[2]`` above that frame with ``size[2] = max_depth``, so the pristine
surface is ``hfield_data = 1`` and heights may be carved down to
``top - max_depth`` (see :mod:`lasersim.envs.heightfield`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from importlib import resources

import mujoco
import numpy as np

from lasersim.budget import check_budget
from lasersim.envs.arm import set_kinematic
from lasersim.envs.heightfield import node_texrepeat, write_heights
from lasersim.envs.robots import RobotSpec, collision_geoms, mount_robot, robot_spec, tune_servos
from lasersim.errors import ConfigError
from lasersim.planners.beam_ik import BeamIK
from lasersim.rotation import PERPENDICULAR
from lasersim.validation import as_array, as_positive, is_finite_number

TISSUE_GROUP = 4
"""Geom group holding only the physics tissue heightfield (the ray-cast target; not drawn)."""

TISSUE_RGB = (0.86, 0.52, 0.50)
"""Colour of healthy, untouched tissue (the damage texture's background)."""

PROXY_GROUP = 3
"""Geom group of invisible collision proxies (hidden by the default render options)."""

RAKE_ELEVATION = 15.0
"""Elevation of the raking light above the tissue surface, degrees."""

CLOSEUP_FOVY = 30.0
"""Vertical field of view of the ``closeup`` camera, degrees."""

_TOOL = "laser_tool"
"""Body of the laser tool (``assets/laser_tool.xml``), attached to the arm's flange."""


@dataclass(frozen=True)
class SceneConfig:
    """Geometry of the work cell, SI units.

    Attributes:
        tissue_center: World point at the centre of the block's pristine top surface, m.
        tissue_size: Block extent along x and y, m.
        hfield_shape: Heightfield nodes ``(nrow, ncol)`` (rows along y, columns along x).
            The default 301 x 301 over 3 cm is a 0.1 mm grid.
        visual_shape: Nodes of the rendered twin; ``nrow - 1`` and ``ncol - 1`` must be
            multiples of ``visual_shape - 1`` (it shows every stride-th node).
        thickness: Block thickness below the pristine surface, m.
        max_depth: Deepest carving below the pristine surface the heightfield can hold, m.
        standoff: Distance from the laser nozzle (site ``laser``) to the ablation centre, m.
        table_height: Height of the table top, m (the robot stands on it).
        robot_base: World (x, y) of the robot's base on the table, m; None (the default):
            the arm's own ``RobotSpec.mount`` ((0, 0) for the UR5).
        table_size: Table top extent along x and y, m.
        robot: Name of the arm (:func:`lasersim.envs.robots.robot_spec`): ``"ur5"`` or
            ``"panda"``, or one registered with :func:`~lasersim.envs.robots.register_robot`.
        work_box: ``(x_min, x_max, y_min, y_max)`` about the tissue centre, m: where the
            surgery works (episodes: the raster plus a margin). It is drawn at the
            physics resolution (snapped outward to the twin's nodes, clipped to the block)
            and the close-up is framed on it. None: no work patch, today's close-up.
    """

    tissue_center: tuple[float, float, float] = (0.45, 0.10, 0.80)
    tissue_size: tuple[float, float] = (0.03, 0.03)
    hfield_shape: tuple[int, int] = (301, 301)
    visual_shape: tuple[int, int] = (101, 101)
    thickness: float = 0.02
    max_depth: float = 0.008
    standoff: float = 0.05
    table_height: float = 0.75
    robot_base: tuple[float, float] | None = None
    table_size: tuple[float, float] = (1.2, 0.8)
    robot: str = "ur5"
    work_box: tuple[float, float, float, float] | None = None

    def __post_init__(self) -> None:
        center = as_array(self.tissue_center, "tissue_center", (3,))
        size = as_array(self.tissue_size, "tissue_size", (2,))
        for name in ("thickness", "max_depth", "standoff", "table_height"):
            as_positive(getattr(self, name), name)
        if self.robot_base is not None:
            as_array(self.robot_base, "robot_base", (2,))
        table = as_array(self.table_size, "table_size", (2,))
        for name in ("hfield_shape", "visual_shape"):
            shape = tuple(getattr(self, name))
            if len(shape) != 2 or any(not is_finite_number(n) or int(n) != n or n < 2 for n in shape):
                raise ConfigError(f"{name} must be two integers >= 2, got {shape}")
            check_budget(name, list(shape), shape)  # float64 heights, before MuJoCo allocates them
        if any((n - 1) % (v - 1) for n, v in zip(self.hfield_shape, self.visual_shape)):
            raise ConfigError(
                f"hfield_shape {self.hfield_shape} - 1 must be a multiple of "
                f"visual_shape {self.visual_shape} - 1"
            )
        if (size <= 0).any() or (table <= 0).any():
            raise ConfigError("tissue_size and table_size must be > 0")
        if self.max_depth >= self.thickness:
            raise ConfigError(f"max_depth {self.max_depth} m must be < thickness {self.thickness} m")
        if center[2] - self.thickness < self.table_height - 1e-12:
            raise ConfigError(
                f"the tissue block (top z {center[2]} m, thickness {self.thickness} m) "
                f"would sink into the table at z {self.table_height} m"
            )
        if (np.abs(center[:2]) + size / 2 > table / 2).any():
            raise ConfigError(f"the tissue block at {center[:2]} is not on the {table} m table")
        robot_spec(self.robot)  # unknown arm -> ConfigError naming the key
        if self.work_box is not None:
            box = as_array(self.work_box, "work_box", (4,))
            if not (box[0] < box[1] and box[2] < box[3]):
                raise ConfigError(f"work_box must be (x_min, x_max, y_min, y_max) with min < max, got {self.work_box}")
            self.work_nodes()  # a box off the block -> ConfigError

    def work_nodes(self) -> tuple[slice, slice] | None:
        """Field (rows, columns) of the work patch: :attr:`work_box` snapped outward to twin nodes, clipped.

        Raises:
            ConfigError: the box does not overlap the block.
        """
        if self.work_box is None:
            return None
        spans = []
        # rows run along y (index 0 of the shapes, 1 of the sizes), columns along x
        for shape_axis, (low, high) in ((0, self.work_box[2:]), (1, self.work_box[:2])):
            nodes, coarse = self.hfield_shape[shape_axis], self.visual_shape[shape_axis]
            stride, extent = (nodes - 1) // (coarse - 1), self.tissue_size[1 - shape_axis]
            step = extent / (nodes - 1)
            first = max(0, int(np.floor((low + extent / 2) / step / stride + 1e-9)) * stride)
            last = min(nodes - 1, int(np.ceil((high + extent / 2) / step / stride - 1e-9)) * stride)
            if last <= first:
                raise ConfigError(f"work_box {self.work_box} does not overlap the {self.tissue_size} m block")
            spans.append(slice(first, last + 1))
        return spans[0], spans[1]
    @property
    def mount(self) -> tuple[float, float]:
        """World (x, y) of the robot's base: :attr:`robot_base`, or the arm's ``RobotSpec.mount``, m."""
        return robot_spec(self.robot).mount if self.robot_base is None else tuple(self.robot_base)

    @property
    def spacing(self) -> tuple[float, float]:
        """Grid spacing ``(dx, dy)`` of the heightfield nodes, m."""
        nrow, ncol = self.hfield_shape
        return self.tissue_size[0] / (ncol - 1), self.tissue_size[1] / (nrow - 1)


@dataclass
class Scene:
    """A compiled work cell: model, data, ids and the heightfield grid.

    Attributes:
        config: The :class:`SceneConfig` it was built from.
        robot: The arm (``config.robot``'s :class:`~lasersim.envs.robots.RobotSpec`).
        model: Compiled MuJoCo model.
        data: Its data, at the home pose after :func:`build_scene`.
        laser_site_id: Site ``laser`` (+z = beam).
        hfield_id: Heightfield ``tissue``.
        tissue_geom_id: Geom of the heightfield (group :data:`TISSUE_GROUP`, ray target).
        visual_hfield_id: The drawn twin ``tissue_visual``.
        damage_texture_id: Texture ``tissue_damage`` (nrow x ncol RGB) on the twin.
        joint_ids, actuator_ids: The arm's joints (``robot.joints``) and their position actuators.
        qpos_adr, dof_adr: The arm joints' ``qpos`` and ``qvel`` addresses.
        home_qpos: Arm configuration aiming a perpendicular beam at the tissue centre.
        grid_x: (ncol,) world x of the heightfield columns, m.
        grid_y: (nrow,) world y of the heightfield rows, m.
        pristine_heights: (nrow, ncol) world z of the untouched surface, m.
        collision_pairs: Geom-name pairs for mink's CollisionAvoidanceLimit.
    """

    config: SceneConfig
    robot: RobotSpec
    model: mujoco.MjModel
    data: mujoco.MjData
    laser_site_id: int
    hfield_id: int
    tissue_geom_id: int
    visual_hfield_id: int
    damage_texture_id: int
    joint_ids: np.ndarray
    actuator_ids: np.ndarray
    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    home_qpos: np.ndarray
    grid_x: np.ndarray
    grid_y: np.ndarray
    pristine_heights: np.ndarray
    collision_pairs: list[tuple[list[str], list[str]]] = field(default_factory=list)

    def beam_ik(self, **kwargs) -> BeamIK:
        """A :class:`~lasersim.planners.BeamIK` for this scene (its stand-off, collision pairs)."""
        kwargs.setdefault("standoff", self.config.standoff)
        kwargs.setdefault("collision_pairs", self.collision_pairs)
        kwargs.setdefault("posture", self.home_qpos)
        return BeamIK(self.model, site="laser", **kwargs)

    def reset(self) -> None:
        """Restore the pristine heightfield and put the arm at rest at ``home_qpos``.

        ``mj_resetData`` alone does not restore ``model.hfield_data``; this does. A
        renderer must still re-upload the heightfield.
        """
        write_heights(self.model, self.hfield_id, self.pristine_heights)
        self.reset_arm()

    def reset_arm(self) -> None:
        """Put the arm at rest at ``home_qpos`` (``mj_resetData``, then the pose and ``mj_forward``), leaving
        ``model.hfield_data`` as it is (:meth:`reset` without the heightfield)."""
        mujoco.mj_resetData(self.model, self.data)
        set_kinematic(self.model, self.data, self.home_qpos, addresses=(self.qpos_adr, self.dof_adr))


def _asset_spec(name: str) -> mujoco.MjSpec:
    text = resources.files("lasersim.assets").joinpath(name).read_text(encoding="utf-8")
    return mujoco.MjSpec.from_string(text)


def _look_at_quat(position: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Quaternion of a camera at ``position`` looking at ``target`` with world +z up.

    MuJoCo cameras look along their local -z with +y up: z = -forward,
    x = forward x up (normalised), y = z x x.
    """
    forward = (target - position) / np.linalg.norm(target - position)
    x_axis = np.cross(forward, [0.0, 0.0, 1.0])
    x_axis /= np.linalg.norm(x_axis)
    z_axis = -forward
    y_axis = np.cross(z_axis, x_axis)
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.column_stack([x_axis, y_axis, z_axis]).ravel())
    return quat


def _add_tissue_texture(spec: mujoco.MjSpec, name: str, shape: tuple[int, int]) -> None:
    """A (rows, columns) RGBA texture of :data:`TISSUE_RGB` (the renderer paints it; RGBA samples
    faster than RGB on Mesa's llvmpipe)."""
    texture = spec.add_texture(name=name, type=mujoco.mjtTexture.mjTEXTURE_2D, width=shape[1], height=shape[0],
                               nchannel=4)
    texel = np.append(np.round(np.asarray(TISSUE_RGB) * 255), 255).astype(np.uint8)
    texture.data = np.tile(texel, shape[0] * shape[1]).tobytes()


def _add_tissue(spec: mujoco.MjSpec, config: SceneConfig) -> None:
    center = np.asarray(config.tissue_center, dtype=float)
    half_x, half_y = config.tissue_size[0] / 2, config.tissue_size[1] / 2
    size = [half_x, half_y, config.max_depth, config.thickness - config.max_depth]
    world = spec.worldbody
    nrow, ncol = config.hfield_shape
    _add_tissue_texture(spec, "tissue_damage", (nrow, ncol))
    spec.add_material(
        name="tissue_textured",
        textures=["", "tissue_damage"],
        texrepeat=node_texrepeat((nrow, ncol)),
        specular=0.3,
        shininess=0.4,
    )
    views = [("tissue", config.hfield_shape, TISSUE_GROUP, "tissue", size, center[:2])]
    work = config.work_nodes()
    if work is not None:
        # The field's nodes [rows, cols] at full resolution: node j of the field is at
        # -half + j * spacing about the centre; the patch spans its first to last node.
        dx, dy = config.spacing
        (rows, cols), low = work, center[:2] - [half_x, half_y]
        patch_half = [(cols.stop - 1 - cols.start) * dx / 2, (rows.stop - 1 - rows.start) * dy / 2]
        patch_center = low + [cols.start * dx + patch_half[0], rows.start * dy + patch_half[1]]
        shape = (rows.stop - rows.start, cols.stop - cols.start)
        _add_tissue_texture(spec, "tissue_work_colour", shape)
        spec.add_material(name="tissue_work", textures=["", "tissue_work_colour"], specular=0.3, shininess=0.4,
                          texrepeat=node_texrepeat(shape))
        views.append(("tissue_work", shape, 0, "tissue_work", [*patch_half, *size[2:]], patch_center))
    # After the patch it ducks under: drawn front to back, the depth test rejects the twin's hole.
    views.append(("tissue_visual", config.visual_shape, 0, "tissue_textured", size, center[:2]))
    for name, (rows, cols), group, material, hsize, xy in views:
        # Placeholder elevations (the compiler rescales them); build_scene writes the real surface.
        spec.add_hfield(name=name, size=hsize, nrow=rows, ncol=cols, userdata=np.ones(rows * cols))
        world.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_HFIELD,
            hfieldname=name,
            pos=[xy[0], xy[1], center[2] - config.max_depth],
            material=material,
            group=group,
        )
    gap = center[2] - config.thickness - config.table_height
    if gap > 1e-6:
        world.add_geom(
            name="pedestal",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[half_x, half_y, gap / 2],
            pos=[center[0], center[1], config.table_height + gap / 2],
            material="pedestal",
        )
    world.add_geom(
        name="tissue_proxy",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[half_x, half_y, config.thickness / 2],
        pos=[center[0], center[1], center[2] - config.thickness / 2],
        group=PROXY_GROUP,
        rgba=[0.0, 1.0, 0.0, 0.2],
    )


def _add_table_and_cameras(spec: mujoco.MjSpec, config: SceneConfig) -> None:
    world = spec.worldbody
    half = np.asarray(config.table_size) / 2
    world.add_geom(
        name="table",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[half[0], half[1], config.table_height / 2],
        pos=[0.0, 0.0, config.table_height / 2],
        material="table",
    )
    world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[2.0, 2.0, 0.05], material="floor")
    center = np.asarray(config.tissue_center, dtype=float)
    base = np.array([*config.mount, config.table_height])
    outward = np.append(center[:2] - base[:2], 0.0)
    outward /= max(np.linalg.norm(outward), 1e-9)
    side = np.cross([0.0, 0.0, 1.0], outward)
    # Wide: from the far side of the tissue, up and to the side, framing arm and block.
    wide_target = 0.5 * (center + base) + [0.0, 0.0, 0.2]
    wide_pos = center + 0.75 * outward + 0.8 * side + [0.0, 0.0, 0.8]
    world.add_camera(name="wide", pos=wide_pos, quat=_look_at_quat(wide_pos, wide_target), fovy=45.0)
    # The raking light: RAKE_ELEVATION above the surface, across the close-up's view
    # (from its left) and a little towards it, so that slopes facing it light up and
    # slopes facing away fall dark at the crater's scale.
    elevation = np.radians(RAKE_ELEVATION)
    across = (side - 0.4 * outward) / np.linalg.norm(side - 0.4 * outward)
    rake = [*(np.cos(elevation) * -across[:2]), -np.sin(elevation)]
    world.add_light(
        name="rake",
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        pos=center + [0.0, 0.0, 1.0],
        dir=rake,
        castshadow=False,
        diffuse=[0.6, 0.6, 0.6],
        specular=[0.15, 0.15, 0.15],
    )
    close_pos, close_target = closeup_pose(config, outward, side)
    world.add_camera(name="closeup", pos=close_pos, quat=_look_at_quat(close_pos, close_target), fovy=CLOSEUP_FOVY)


def closeup_pose(config: SceneConfig, outward: np.ndarray, side: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r"""Position and target of the ``closeup`` camera, m.

    It looks from the far side of the tissue (``outward``, horizontal unit vector from the
    robot's base), a little to the ``side``, about 50 degrees above the surface. Without a
    work box it frames the central ~2 cm of the block; with one it looks at the box's
    centre from the nearest distance :math:`d` at which every corner :math:`c` (about the
    centre) fits a 4:3 frame with a 10 % margin: with the camera's right, up and backward
    axes :math:`(r, u, b)` and :math:`t_v = \tan(\text{fovy}/2)`, :math:`t_h = 4 t_v / 3`,
    :math:`d = 1.1 \max_c \max(|c \cdot r| / t_h, |c \cdot u| / t_v) + c \cdot b`.
    """
    center = np.asarray(config.tissue_center, dtype=float)
    size = max(config.tissue_size)
    offset = size * (0.7 * outward + 0.2 * side + [0.0, 0.0, 0.9])
    if config.work_box is None:
        return center + offset, center
    x_min, x_max, y_min, y_max = config.work_box
    target = center + [(x_min + x_max) / 2, (y_min + y_max) / 2, 0.0]
    back = offset / np.linalg.norm(offset)
    right = np.cross(-back, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(back, right)
    corners = np.array([[x, y, 0.0] for x in (x_min, x_max) for y in (y_min, y_max)]) + center - target
    vertical = np.tan(np.radians(CLOSEUP_FOVY) / 2)
    reach = np.maximum(np.abs(corners @ right) / (4 / 3 * vertical), np.abs(corners @ up) / vertical)
    distance = np.max(1.1 * reach + corners @ back)
    return target + distance * back, target


def build_scene(config: SceneConfig | None = None) -> Scene:
    """Assemble and compile the work cell; the arm starts at rest at ``home_qpos``.

    Args:
        config: Geometry; :class:`SceneConfig` defaults when ``None``.

    Returns:
        The :class:`Scene`.

    Raises:
        ConfigError: Bad geometry, an unknown arm or its missing package, or a tissue the
            arm cannot aim a perpendicular beam at from its seed posture.
    """
    config = SceneConfig() if config is None else config
    spec = _asset_spec("workcell.xml")
    _add_tissue(spec, config)  # the tissue, then the table and the floor: drawn front to back
    _add_table_and_cameras(spec, config)

    robot = robot_spec(config.robot)
    tool = _asset_spec("laser_tool.xml")  # kept alive while its body is attached
    mount_robot(spec, robot, [*config.mount, config.table_height], tool.body(_TOOL))
    model = spec.compile()
    data = mujoco.MjData(model)

    joint_ids = np.array([model.joint(name).id for name in robot.joints])
    nrow, ncol = config.hfield_shape
    center = np.asarray(config.tissue_center, dtype=float)
    grid_x = center[0] + np.linspace(-config.tissue_size[0] / 2, config.tissue_size[0] / 2, ncol)
    grid_y = center[1] + np.linspace(-config.tissue_size[1] / 2, config.tissue_size[1] / 2, nrow)
    pristine = np.full((nrow, ncol), center[2])
    hfield_id = model.hfield("tissue").id
    write_heights(model, hfield_id, pristine)

    scene = Scene(
        config=config,
        robot=robot,
        model=model,
        data=data,
        laser_site_id=model.site("laser").id,
        hfield_id=hfield_id,
        tissue_geom_id=model.geom("tissue").id,
        visual_hfield_id=model.hfield("tissue_visual").id,
        damage_texture_id=model.texture("tissue_damage").id,
        joint_ids=joint_ids,
        actuator_ids=np.array([model.actuator(name).id for name in robot.joints]),
        qpos_adr=model.jnt_qposadr[joint_ids].copy(),
        dof_adr=model.jnt_dofadr[joint_ids].copy(),
        home_qpos=np.array(robot.seed),
        grid_x=grid_x,
        grid_y=grid_y,
        pristine_heights=pristine,
        collision_pairs=[(collision_geoms(model, (*robot.collision_links, _TOOL)), ["tissue_proxy", "table"])],
    )
    home = scene.beam_ik().solve(center, PERPENDICULAR, scene.home_qpos)
    if not home.converged:
        raise ConfigError(
            f"the {robot.name} arm cannot aim a perpendicular beam at the tissue centre {center.tolist()} "
            f"(remaining {home.position_error_m * 1e3:.3f} mm, {np.degrees(home.angle_error_rad):.3f} deg)"
        )
    scene.home_qpos = home.q
    tune_servos(model, data, home.q)
    scene.reset()
    return scene


def scene_from_dict(values: dict) -> SceneConfig:
    """A :class:`SceneConfig` from a mapping (unknown key -> ConfigError)."""
    known = {f.name for f in dataclasses.fields(SceneConfig)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ConfigError(f"unknown scene key(s) {unknown}; known: {sorted(known)}")
    return SceneConfig(**{key: tuple(v) if isinstance(v, list) else v for key, v in values.items()})
