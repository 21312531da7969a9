r"""One surgical episode in MuJoCo: a raster of pulses, each planned, reached, fired and carved.

:class:`LaserSurgery` is the one object the episode runner (``lasersim episode``), the
gymnasium env and the dm_env env share. Per pulse (:meth:`LaserSurgery.fire`):

1. the next raster centre on the *current* surface, :math:`q_c = (x, y, h(x, y))`, and
   the incidence angle :math:`\theta` (from :meth:`LaserSurgery.plan` or a policy) give the
   planned beam :math:`v = v(\theta)` (``lasersim.rotation``);
2. mink IK (:class:`lasersim.planners.BeamIK`) puts the laser site at :math:`q_c - s\,v`
   with its +z along :math:`v` (stand-off :math:`s`), warm-started at the current joints;
3. the arm is driven there through the physics by its position actuators and left to
   settle (``arm="physics"``, :func:`lasersim.envs.arm.drive_to`), or set there
   (``arm="kinematic"``);
4. the *delivered* beam is the ray from the laser site along its +z onto the tissue
   heightfield (:func:`lasersim.envs.firing.delivered_beam`): what is carved is what the arm
   delivered;
5. :class:`lasersim.tissue.TissueState` carves the pulse and books its removed, target and
   over-cut volumes; the heights go back into ``model.hfield_data`` (physics and rays see
   them at once) and, when rendering, to the renderer.

The configuration (:class:`EpisodeConfig`) is plain data in SI units (metres, radians),
loadable from JSON (``assets/default_episode.json`` is the default; a file only needs
the keys it changes). The target region is the tissue above an obstacle boundary
(:mod:`lasersim.boundaries`' Gaussian bowl, or a tilted plane), as a signed field
:math:`\phi` (> 0 target, < 0 healthy) sampled on a grid around the raster
(:class:`lasersim.sdf.SignedDistanceField`). All randomness (an optional jitter of the
raster centres) comes from the seed given to :meth:`LaserSurgery.reset`; the same seed
gives the same pulses, volumes and heightfield bit for bit.
"""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lasersim.beam import GaussianBeam
from lasersim.boundaries import GaussianBowl, SlopedMargin
from lasersim.envs.arm import drive_to, set_kinematic
from lasersim.envs.firing import delivered_beam
from lasersim.envs.heightfield import write_heights
from lasersim.envs.scene import Scene, SceneConfig, build_scene, scene_from_dict
from lasersim.errors import ConfigError, LasersimError, ParameterError
from lasersim.json_file import load_json, parse_json
from lasersim.objective import ContourObjective
from lasersim.parameters import laser_parameters
from lasersim.planners.beam_ik import IKResult
from lasersim.planners.plan import check_method, plan
from lasersim.rotation import angle_between, incident_vector
from lasersim.sdf import SignedDistanceField
from lasersim.tissue import TissueState
from lasersim.validation import as_array, is_number

POLICIES = ("perpendicular", "planner")
"""Policies :meth:`LaserSurgery.plan` knows."""

_BOUNDARY_KEYS = {
    "gaussian_bowl": {"kind", "depth", "width", "center"},
    "tilted_plane": {"kind", "slope", "azimuth", "offset", "floor"},
}
_OPTIONAL_BOUNDARY_KEYS = {"floor"}
_FOOTPRINT_SIGMAS = 4.0  # a pulse's cut reaches about 4 sigma from its centre


@dataclass(frozen=True)
class EpisodeConfig:
    r"""An episode: tissue, target boundary, raster, laser and planner settings (SI units).

    Positions in the tissue are offsets (x, y) from the centre of the block's top surface.
    The field defaults are the default episode, ``assets/default_episode.json`` (kept equal
    by a test). :meth:`from_dict` and :meth:`from_json` replace top-level keys of the
    default; a nested object (``boundary``, ``scene``, ``planner``) is replaced whole.

    Attributes:
        scene: Overrides of :class:`lasersim.envs.scene.SceneConfig` fields.
        laser: Row of the laser parameter table (``assets/lasers.csv``).
        amplitude: Pulse depth amplitude L, m (None: the table's L_G); the paper treats it
            as controllable through the laser settings.
        boundary: ``{"kind": "gaussian_bowl", "depth", "width", "center": [dx, dy]}``: the bowl
            :math:`z = z_s - D e^{-r^2/2w^2}` of :class:`lasersim.boundaries.GaussianBowl`; or
            ``{"kind": "tilted_plane", "slope", "azimuth", "offset", "floor" (optional)}``: a plane
            through the surface line at ``offset`` from the centre along the azimuth direction
            :math:`a = (\cos\psi, \sin\psi)`, descending at ``slope`` (rad) into the tissue along
            :math:`a`, target above it: :math:`\phi_p = \sin(\alpha)\,(a\cdot p - o) + \cos(\alpha)\,(z - z_s)`;
            with ``floor`` F > 0 the target also holds the layer :math:`z > z_s - F` everywhere,
            :math:`\phi = \max(\phi_p, z - z_s + F)` (the union; exact in healthy tissue).
        field_spacing: Pitch of the signed-field grid, m.
        field_margin: The field grid covers the raster plus this margin on each side, m.
        raster_center: (dx, dy) of the raster's centre, m.
        raster_size: (sx, sy) full extent of the raster, m; ``raster_shape`` ``"rectangle"``
            keeps every lattice node in it, ``"ellipse"`` those inside the inscribed ellipse.
        raster_spacing: Pitch of the raster lattice, m.
        raster_shape: ``"rectangle"`` or ``"ellipse"``.
        raster_passes: Times the raster is fired (rows alternate direction).
        raster_jitter: Uniform jitter of each centre in [-j, j]^2 drawn from the reset seed, m.
        theta_lower, theta_upper: The planner's box for (tx, ty, tz), rad.
        eps: Collision threshold epsilon of the contour cost, m (paper: 0.6 mm).
        contour_radius: Contour points (the planner's point robots) lie within this
            horizontal radius of the centre, m.
        contour_spacing: Pitch of the contour points' lattice, m.
        planner: Keyword options passed to :func:`lasersim.planners.plan`.
        settle_steps: Physics step bound of one arm move.
    """

    scene: dict = field(default_factory=dict)
    laser: str = "co2_paper"
    amplitude: float | None = None
    boundary: dict = field(
        default_factory=lambda: {"kind": "tilted_plane", "slope": 0.5236, "azimuth": 0.0, "offset": -0.006,
                                 "floor": 0.0005}
    )
    field_spacing: float = 2e-4
    field_margin: float = 5e-3
    raster_center: tuple[float, float] = (0.0, 0.0)
    raster_size: tuple[float, float] = (6e-3, 6e-3)
    raster_spacing: float = 1.2e-3
    raster_shape: str = "rectangle"
    raster_passes: int = 1
    raster_jitter: float = 0.0
    theta_lower: tuple[float, float, float] = (-0.7, -0.7, 0.0)
    theta_upper: tuple[float, float, float] = (0.7, 0.7, 0.0)
    eps: float = 6e-4
    contour_radius: float = 2.6e-3
    contour_spacing: float = 2.5e-4
    planner: dict = field(default_factory=lambda: {"method": "proj_gd_selection", "step": 1000.0})
    settle_steps: int = 400

    def __post_init__(self) -> None:
        def positive(name: str) -> float:
            value = getattr(self, name)
            if not is_number(value) or not np.isfinite(value) or value <= 0:
                raise ConfigError(f"{name} must be a number > 0, got {value!r}")
            return float(value)

        def vector(name: str, size: int) -> tuple[float, ...]:
            try:
                return tuple(float(v) for v in as_array(getattr(self, name), name, (size,)))
            except LasersimError as exc:
                raise ConfigError(str(exc)) from exc

        for name in ("field_spacing", "field_margin", "raster_spacing", "eps", "contour_radius", "contour_spacing"):
            object.__setattr__(self, name, positive(name))
        if self.amplitude is not None:
            object.__setattr__(self, "amplitude", positive("amplitude"))
        if not is_number(self.raster_jitter) or not 0 <= self.raster_jitter < np.inf:
            raise ConfigError(f"raster_jitter must be a number >= 0, got {self.raster_jitter!r}")
        for name, size in (("raster_center", 2), ("raster_size", 2), ("theta_lower", 3), ("theta_upper", 3)):
            object.__setattr__(self, name, vector(name, size))
        if min(self.raster_size) < 0:
            raise ConfigError(f"raster_size must be >= 0, got {self.raster_size}")
        if (np.array(self.theta_lower) > np.array(self.theta_upper)).any():
            raise ConfigError(f"theta_lower {self.theta_lower} exceeds theta_upper {self.theta_upper}")
        if max(np.abs(self.theta_lower + self.theta_upper)) >= np.pi / 2:
            raise ConfigError("the theta box must stay within (-pi/2, pi/2) rad")
        if self.raster_shape not in ("rectangle", "ellipse"):
            raise ConfigError(f"raster_shape must be 'rectangle' or 'ellipse', got {self.raster_shape!r}")
        for name in ("raster_passes", "settle_steps"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ConfigError(f"{name} must be an integer >= 1, got {value!r}")
        if not isinstance(self.planner, dict) or not isinstance(self.scene, dict):
            raise ConfigError("planner and scene must be JSON objects")
        try:
            check_method(self.planner.get("method", "proj_gd_selection"), set(self.planner) - {"method"})
        except ParameterError as exc:
            raise ConfigError(f"planner: {exc}") from exc
        kind = self.boundary.get("kind") if isinstance(self.boundary, dict) else None
        if kind not in _BOUNDARY_KEYS:
            raise ConfigError(f"boundary kind must be one of {sorted(_BOUNDARY_KEYS)}, got {kind!r}")
        missing = _BOUNDARY_KEYS[kind] - set(self.boundary) - _OPTIONAL_BOUNDARY_KEYS
        unknown = set(self.boundary) - _BOUNDARY_KEYS[kind]
        if missing or unknown:
            raise ConfigError(
                f"boundary {kind!r} needs keys {sorted(_BOUNDARY_KEYS[kind])}; "
                f"missing {sorted(missing)}, unknown {sorted(unknown)}"
            )
        laser_parameters(self.laser)  # unknown laser -> ConfigError
        scene_from_dict(self.scene)  # unknown scene key or bad geometry -> ConfigError

    # -- construction ------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, values: dict[str, Any], base: EpisodeConfig | None = None) -> EpisodeConfig:
        """Return ``base`` (default: :meth:`default`) with the keys of ``values`` replaced.

        Raises:
            ConfigError: an unknown key or a bad value.
        """
        if not isinstance(values, dict):
            raise ConfigError(f"an episode configuration must be a JSON object, got {type(values).__name__}")
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ConfigError(f"unknown episode config key(s) {unknown}; known: {sorted(known)}")
        base = cls.default() if base is None else base
        merged = {**base.to_dict(), **values}
        try:
            return cls(**merged)
        except TypeError as exc:  # e.g. a list where a number is expected
            raise ConfigError(f"bad episode configuration: {exc}") from exc

    @classmethod
    def from_json(cls, path: str | os.PathLike) -> EpisodeConfig:
        """Read a configuration file (JSON object; missing keys take the default's values)."""
        values = load_json(path, "episode config")
        return cls.from_dict(values)

    @classmethod
    def default(cls) -> EpisodeConfig:
        """The default episode, ``assets/default_episode.json``."""
        from importlib import resources

        text = resources.files("lasersim.assets").joinpath("default_episode.json").read_text(encoding="utf-8")
        values = parse_json(text, "default episode config")
        values.pop("_comment", None)
        return cls(**values)

    def to_dict(self) -> dict[str, Any]:
        """The configuration as JSON-ready data."""
        return {
            f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v) for f in dataclasses.fields(self)
        }

    def scene_config(self) -> SceneConfig:
        """The :class:`SceneConfig` (defaults with :attr:`scene`'s overrides)."""
        return scene_from_dict(self.scene)

    def beam(self) -> GaussianBeam:
        """The pulse's beam: the laser's fitted profile, with :attr:`amplitude` if set."""
        fitted = laser_parameters(self.laser).beam
        return fitted if self.amplitude is None else GaussianBeam(self.amplitude, fitted.sigma)


def episode_config(config: EpisodeConfig | Mapping[str, Any] | str | os.PathLike | None) -> EpisodeConfig:
    """Return ``config`` as an :class:`EpisodeConfig` (None: the default; a mapping or a JSON path: parsed).

    Raises:
        ConfigError: an unknown key, a bad value, an unreadable file or a value of another type.
    """
    if config is None:
        return EpisodeConfig.default()
    if isinstance(config, EpisodeConfig):
        return config
    if isinstance(config, Mapping):
        return EpisodeConfig.from_dict(dict(config))
    if isinstance(config, (str, os.PathLike)):
        return EpisodeConfig.from_json(config)
    raise ConfigError(f"config must be an EpisodeConfig, a mapping or a JSON path, got {type(config).__name__}")


@dataclass(frozen=True)
class PulseRecord:
    """What one :meth:`LaserSurgery.fire` did (SI units; world frame).

    ``timings`` holds ``plan_s`` (the last :meth:`LaserSurgery.plan` call, 0 without one),
    ``ik_s``, ``settle_s`` (physics drive, or the kinematic set) and ``ablate_s`` (ray cast,
    carving, heightfield write-back and upload), seconds. ``settle_steps`` physics steps were
    taken and ``settled`` tells whether the arm met :func:`~lasersim.envs.arm.drive_to`'s
    settle criterion within ``EpisodeConfig.settle_steps`` (always True for the kinematic arm).
    """

    index: int
    planned_theta: np.ndarray
    planned_direction: np.ndarray
    delivered_direction: np.ndarray
    planned_center: np.ndarray
    delivered_center: np.ndarray
    ik: IKResult
    removed_m3: float
    removed_target_m3: float
    overcut_m3: float
    contour_cost_m: float
    settle_steps: int
    settled: bool
    timings: dict[str, float]

    @property
    def beam_angle_error_rad(self) -> float:
        """Angle between the delivered and the planned beam, rad."""
        return angle_between(self.delivered_direction, self.planned_direction)

    @property
    def tilt_rad(self) -> float:
        """Angle of the planned beam from straight down, :math:`\\arccos(-v_z)`, rad."""
        return float(np.arccos(np.clip(-self.planned_direction[2], -1.0, 1.0)))

    @property
    def center_error_m(self) -> float:
        """Distance of the delivered from the planned ablation centre, m."""
        return float(np.linalg.norm(self.delivered_center - self.planned_center))


def _boundary_function(boundary: dict, top: np.ndarray):
    """The boundary's signed distance, a function of world points (N, 3) -> (N,)."""
    try:
        if boundary["kind"] == "tilted_plane":
            keys = ("slope", "azimuth", "offset")
            slope, azimuth, offset = (float(boundary[key]) for key in keys)
            floor = float(boundary.get("floor", 0.0))
            return SlopedMargin(slope, azimuth, offset, floor, tuple(top[:2]), float(top[2])).signed_distance
        center = top[:2] + as_array(boundary["center"], "boundary center", (2,))
        bowl = GaussianBowl(float(boundary["depth"]), float(boundary["width"]), tuple(center), float(top[2]))
    except (LasersimError, TypeError, ValueError) as exc:
        raise ConfigError(f"bad {boundary['kind']} boundary {boundary}: {exc}") from exc
    return bowl.signed_distance


class LaserSurgery:
    """The scene, tissue, raster and per-pulse pipeline of one episode (see the module docstring).

    Args:
        config: The episode, as :func:`episode_config` takes it (None: :meth:`EpisodeConfig.default`).
        arm: ``"physics"`` (drive through the actuators and settle) or ``"kinematic"``
            (set the IK solution directly; the same tissue result when the IK converges).
        render: False, or ``(width, height)`` of an offscreen renderer for :meth:`render`.

    Raises:
        ConfigError: a bad configuration or arm mode, a raster off the tissue or off the target.
    """

    def __init__(
        self,
        config: EpisodeConfig | Mapping[str, Any] | str | os.PathLike | None = None,
        *,
        arm: str = "physics",
        render=False,
    ) -> None:
        if arm not in ("physics", "kinematic"):
            raise ConfigError(f"arm must be 'physics' or 'kinematic', got {arm!r}")
        self.config = episode_config(config)
        self.arm = arm
        self.beam = self.config.beam()
        self.scene: Scene = build_scene(self.config.scene_config())
        self.model, self.data = self.scene.model, self.scene.data
        scene_config = self.scene.config
        self._top = np.asarray(scene_config.tissue_center, dtype=np.float64)
        self._base_raster = self._lattice()
        phi = _boundary_function(self.config.boundary, self._top)
        self._check_raster(phi)
        self.field = self._sample_field(phi)
        self.tissue = TissueState(self.scene.grid_x, self.scene.grid_y, self.scene.pristine_heights, self.field)
        self.theta_lower = np.array(self.config.theta_lower)
        self.theta_upper = np.array(self.config.theta_upper)
        self.ik = self.scene.beam_ik()
        self.renderer = None
        if render:
            from lasersim.envs.rendering import OffscreenRenderer

            width, height = render
            self.renderer = OffscreenRenderer(self.model, int(width), int(height))
        self._plan_s = 0.0
        self.reset()

    # -- set-up --------------------------------------------------------------------------------
    def _lattice(self) -> np.ndarray:
        """Raster centres (P, 2) in the world, boustrophedon rows, repeated per pass."""
        config = self.config
        half = np.array(config.raster_size) / 2
        counts = np.floor(2 * half / config.raster_spacing + 1e-9).astype(int) + 1
        axes = [(np.arange(n) - (n - 1) / 2) * config.raster_spacing for n in counts]
        rows = []
        for j, y in enumerate(axes[1]):
            xs = axes[0] if j % 2 == 0 else axes[0][::-1]
            if config.raster_shape == "ellipse":
                inside = (xs / max(half[0], 1e-12)) ** 2 + (y / max(half[1], 1e-12)) ** 2 <= 1 + 1e-9
                xs = xs[inside]
            rows.extend((x, y) for x in xs)
        if not rows:
            raise ConfigError("the raster holds no pulse centre")
        centres = self._top[:2] + np.array(config.raster_center) + np.array(rows)
        return np.tile(centres, (config.raster_passes, 1))

    def _check_raster(self, phi) -> None:
        """Raster footprints must lie on the tissue block, and its centres over the target."""
        grid_x, grid_y = self.scene.grid_x, self.scene.grid_y
        reach = max(_FOOTPRINT_SIGMAS * self.beam.sigma, self.config.contour_radius) + self.config.raster_jitter
        low, high = self._base_raster.min(axis=0) - reach, self._base_raster.max(axis=0) + reach
        if low[0] < grid_x[0] or low[1] < grid_y[0] or high[0] > grid_x[-1] or high[1] > grid_y[-1]:
            raise ConfigError(
                f"target outside the tissue: the raster's pulses reach x in [{low[0]:.4f}, {high[0]:.4f}] m, "
                f"y in [{low[1]:.4f}, {high[1]:.4f}] m; the tissue spans x in [{grid_x[0]:.4f}, {grid_x[-1]:.4f}], "
                f"y in [{grid_y[0]:.4f}, {grid_y[-1]:.4f}]"
            )
        surface = np.column_stack((self._base_raster, np.full(len(self._base_raster), self._top[2])))
        outside = phi(surface) <= 0.0
        if outside.any():
            where = np.round((self._base_raster[np.argmax(outside)] - self._top[:2]) * 1e3, 3).tolist()
            raise ConfigError(f"target outside the tissue: raster centre {where} mm is over healthy tissue (phi <= 0)")

    def _sample_field(self, phi) -> SignedDistanceField:
        """phi sampled on a grid covering the raster, the cut depth and the margin."""
        config = self.config
        margin = config.field_margin + config.raster_jitter
        scene_config = self.scene.config
        lower = np.array([*(self._base_raster.min(axis=0) - margin), self._top[2] - scene_config.max_depth])
        upper = np.array([*(self._base_raster.max(axis=0) + margin), self._top[2] + config.field_spacing])
        return SignedDistanceField.from_function(phi, lower, upper, config.field_spacing)

    # -- episode state -------------------------------------------------------------------------
    @property
    def n_pulses(self) -> int:
        """Pulses in the episode."""
        return len(self.raster)

    @property
    def done(self) -> bool:
        """Whether every raster pulse has been fired."""
        return self.pulse_index >= self.n_pulses

    def reset(self, seed: int | None = None) -> None:
        """Pristine tissue (state, model and renderer), arm at rest at home, pulse 0.

        Args:
            seed: Seeds the raster jitter (the only randomness); None means 0.
        """
        rng = np.random.default_rng(0 if seed is None else seed)
        jitter = self.config.raster_jitter
        offsets = rng.uniform(-jitter, jitter, self._base_raster.shape) if jitter > 0 else 0.0
        centres = self._base_raster + offsets
        self.raster = np.column_stack((centres, np.full(len(centres), self._top[2])))
        self.scene.reset()
        self.tissue.reset()
        self._upload()
        self.pulse_index = 0
        self._plan_s = 0.0

    def _upload(self, window: tuple[slice, slice] | None = None) -> None:
        write_heights(self.model, self.scene.hfield_id, self.tissue.heights, window)
        if self.renderer is not None:
            self.renderer.upload_heightfield(self.scene.hfield_id)
            self.renderer.set_damage(self.tissue.damage_mask)

    def _current_index(self) -> int:
        if self.done:
            raise ConfigError(f"the episode is over: all {self.n_pulses} pulses were fired; call reset()")
        return self.pulse_index

    def next_center(self) -> np.ndarray:
        """Where the next pulse is aimed: its raster (x, y) on the current surface, (3,) m."""
        xy = self.raster[self._current_index(), :2]
        return np.array([xy[0], xy[1], self.tissue.height_at(xy)])

    def contour_points(self) -> np.ndarray:
        """Current surface points around the next centre, the planner's point robots, (N, 3) m."""
        xy = self.raster[self._current_index(), :2]
        return self.tissue.surface_points(xy, self.config.contour_radius, spacing=self.config.contour_spacing)

    # -- planning ------------------------------------------------------------------------------
    def _objective(self) -> ContourObjective:
        return ContourObjective(self.beam, self.field, self.contour_points(), self.next_center(), eps=self.config.eps)

    def contour_cost(self, theta) -> float:
        """The paper's contour cost of firing ``theta`` now, m: sum of C(phi(Q_i)) over :meth:`contour_points`."""
        return self._objective().value(as_array(theta, "theta", (3,)))

    def plan(self, policy: str) -> np.ndarray:
        """Incidence angle theta (3,) rad for the next pulse: ``"planner"`` or ``"perpendicular"``.

        Raises:
            ConfigError: an unknown policy.
        """
        if policy not in POLICIES:
            raise ConfigError(f"unknown policy {policy!r}; known: {', '.join(POLICIES)}")
        start = time.perf_counter()
        if policy == "perpendicular":
            theta = np.zeros(3)
        else:
            result = plan(self._objective(), np.zeros(3), self.theta_lower, self.theta_upper, **self.config.planner)
            theta = np.asarray(result.theta, dtype=np.float64)
        self._plan_s = time.perf_counter() - start
        return theta

    # -- firing --------------------------------------------------------------------------------
    def fire(self, theta, amplitude: float | None = None, *, on_frame=None) -> PulseRecord:
        """Fire the next raster pulse at incidence ``theta`` and carve it.

        Args:
            theta: (3,) incidence angle, rad (not clipped: callers keep it in the box).
            amplitude: Pulse depth amplitude L, m (None: the configured beam's).
            on_frame: Called with ``data`` during the arm's move (physics mode), for video.

        Returns:
            The :class:`PulseRecord`. An IK that does not converge is recorded (``ik``), the
            arm still goes to the IK's best configuration and fires from there.

        Raises:
            ConfigError: the episode is over, or the cavity outgrew the heightfield's depth.
            BeamMissError: the beam misses the tissue.
        """
        index = self._current_index()
        theta = as_array(theta, "theta", (3,))
        beam = self.beam if amplitude is None else GaussianBeam(amplitude, self.beam.sigma)
        planned_center = self.next_center()
        planned_direction = incident_vector(theta)
        contour_cost = self.contour_cost(theta)
        timings = {"plan_s": self._plan_s}
        self._plan_s = 0.0

        start = time.perf_counter()
        ik = self.ik.solve(planned_center, planned_direction, self.data.qpos.copy())
        q = ik.q[self.scene.qpos_adr]
        timings["ik_s"] = (middle := time.perf_counter()) - start
        if self.arm == "physics":
            move = drive_to(self.model, self.data, q, max_steps=self.config.settle_steps, on_frame=on_frame)
            steps, settled = move.steps, move.settled
        else:
            set_kinematic(self.model, self.data, q)
            steps, settled = 0, True
        timings["settle_s"] = (start := time.perf_counter()) - middle

        center, direction = delivered_beam(
            self.model, self.data, self.scene.laser_site_id, self.scene.tissue_geom_id
        )
        volumes = self.tissue.apply_pulse(center, direction, beam)
        floor = self._top[2] - self.scene.config.max_depth
        if self.tissue.heights.min() < floor:
            raise ConfigError(
                f"pulse {index} cut deeper than the heightfield holds ({self.scene.config.max_depth * 1e3:g} mm "
                f"below the surface, scene max_depth): fewer passes, a wider raster pitch or a smaller amplitude"
            )
        self._upload(self.tissue.changed_window)
        timings["ablate_s"] = time.perf_counter() - start
        self.pulse_index += 1
        return PulseRecord(
            index=index,
            planned_theta=theta.copy(),
            planned_direction=planned_direction,
            delivered_direction=direction,
            planned_center=planned_center,
            delivered_center=center,
            ik=ik,
            removed_m3=volumes.removed,
            removed_target_m3=volumes.removed_target,
            overcut_m3=volumes.overcut,
            contour_cost_m=contour_cost,
            settle_steps=steps,
            settled=settled,
            timings=timings,
        )

    # -- rendering -----------------------------------------------------------------------------
    def render(self, camera: str = "wide", depth: bool = False, *, firing: bool = False) -> np.ndarray:
        """Offscreen frame: ``"wide"``, ``"closeup"`` or ``"side_by_side"`` (uint8 RGB, or float32 depth, m).

        Args:
            camera: Model camera, or ``"side_by_side"`` (wide | closeup, RGB only).
            depth: Metric depth instead of RGB.
            firing: Draw the beam from the laser site to the tissue.

        Raises:
            ConfigError: the surgery was made without ``render``, or depth of ``side_by_side``.
        """
        if self.renderer is None:
            raise ConfigError("this LaserSurgery was made without render=(width, height)")
        if camera == "side_by_side":
            if depth:
                raise ConfigError("side_by_side frames are RGB only")
            return self.renderer.side_by_side(self.data, firing=firing)
        return self.renderer.render(self.data, camera, depth=depth, firing=firing)

    def close(self) -> None:
        """Release the renderer (if any)."""
        if self.renderer is not None:
            self.renderer.close()
            self.renderer = None
