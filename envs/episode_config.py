r"""The episode configuration: tissue, target boundary, raster, laser and planner settings, as plain data.

:class:`EpisodeConfig` is SI data (metres, radians), loadable from JSON
(``assets/default_episode.json`` is the default; a file only needs the keys it changes);
:func:`episode_config` takes any of the forms the envs accept (None, a config, a mapping,
a JSON path). The target region is a lesion of the core registry
(:func:`lasersim.lesion.lesion_from_config`), built when the config is; it is placed on
the tissue and turned into the signed field by :mod:`lasersim.envs.target_field`.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lasersim.beam_profile import BeamProfile
from lasersim.envs.episode_budget import check_episode_budget
from lasersim.envs.scene import SceneConfig, scene_from_dict
from lasersim.errors import ConfigError, LasersimError
from lasersim.json_file import load_json, parse_json
from lasersim.lesion import Lesion, lesion_from_config
from lasersim.parameters import laser_parameters
from lasersim.profiles import profile_from_spec
from lasersim.planners.plan import check_options
from lasersim.validation import as_array, is_finite_number

WORK_MARGIN = 2e-3
"""Margin of the work box about the raster, m: a crater reaches ~3 sigma (2 mm) from its centre."""

WORK_TWIN_SHAPE = (31, 31)
"""The episodes' visual twin (1 mm on the default block): outside the work box the tissue stays flat."""

COMMENT_KEY = "_comment"
"""A key of a config file that holds a comment and is ignored (``assets/default_episode.json`` has one)."""

IK_SOLVERS = ("qp", "gauss_newton")
"""The beam IK's solvers (:attr:`EpisodeConfig.ik_solver`)."""


@dataclass(frozen=True)
class EpisodeConfig:
    r"""An episode: tissue, target boundary, raster, laser and planner settings (SI units).

    Positions in the tissue are offsets (x, y) from the centre of the block's top surface,
    the origin of the tissue frame the lesion (``boundary``) is given in.
    The field defaults are the default episode, ``assets/default_episode.json`` (kept equal
    by a test). :meth:`from_dict` and :meth:`from_json` replace top-level keys of the
    default; a nested object (``boundary``, ``scene``, ``planner``) is replaced whole.

    Attributes:
        scene: Overrides of :class:`lasersim.envs.scene.SceneConfig` fields (but ``robot``).
        robot: The arm, by registered name (:func:`lasersim.envs.robots.robot_spec`).
        laser: Row of the laser parameter table (``assets/lasers.csv``).
        amplitude: Pulse depth amplitude L, m (None: the table's L_G); the paper treats it
            as controllable through the laser settings.
        tissue_profile: The crater profile the tissue is really carved with, when it differs
            from the nominal one (:attr:`laser`, :attr:`amplitude`) that the policies and the
            planner see: a laser table row name, or ``{"kind": profile name, **its parameters
            in mm}`` (:func:`lasersim.profiles.profile_from_spec`); None: the nominal profile.
            :attr:`amplitude` and a commanded amplitude scale its peak by the same factor as
            the nominal profile's.
        boundary: The lesion, ``{"kind": name, **its fields}`` (:mod:`lasersim.lesion`):
            ``gaussian_bowl`` (:class:`~lasersim.boundaries.GaussianBowl`: ``depth``, ``width``,
            ``center_xy``), ``tilted_plane`` (:class:`~lasersim.boundaries.SlopedMargin`:
            ``slope``, ``azimuth``, ``offset``, ``floor``), ``scan``
            (:class:`~lasersim.scan.ScanLesion`: ``path`` of a scan NPZ; relative to the
            config file when read by :meth:`from_json`, else to the working directory), or a
            user's ``"module:Class"``.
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
        ik_solver: ``"gauss_newton"`` (the default: a compiled Gauss-Newton fast path first, mink's QP
            where it declines; ``BeamIK(gauss_newton=True)``; about 10 times faster than the QP on a
            raster step and at least as accurate, see :mod:`lasersim.planners.beam_ik`) or ``"qp"``
            (mink's QP alone, :meth:`~lasersim.planners.BeamIK.solve_qp`: the default before issue 13).
    """

    scene: dict = field(default_factory=dict)
    robot: str = "ur5"
    laser: str = "co2_paper"
    amplitude: float | None = None
    tissue_profile: str | dict | None = None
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
    ik_solver: str = "gauss_newton"

    def __post_init__(self) -> None:
        def positive(name: str) -> float:
            value = getattr(self, name)
            if not is_finite_number(value) or value <= 0:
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
        if not is_finite_number(self.raster_jitter) or self.raster_jitter < 0:
            raise ConfigError(f"raster_jitter must be a number >= 0, got {self.raster_jitter!r}")
        for name, size in (("raster_center", 2), ("raster_size", 2), ("theta_lower", 3), ("theta_upper", 3)):
            object.__setattr__(self, name, vector(name, size))
        if min(self.raster_size) < 0:
            raise ConfigError(f"raster_size must be >= 0, got {self.raster_size}")
        if (np.array(self.theta_lower) > np.array(self.theta_upper)).any():
            raise ConfigError(f"theta_lower {self.theta_lower} exceeds theta_upper {self.theta_upper}")
        if max(np.abs(self.theta_lower + self.theta_upper)) >= np.pi / 2:
            raise ConfigError("the theta box must stay within (-pi/2, pi/2) rad")
        if self.ik_solver not in IK_SOLVERS:
            raise ConfigError(f"ik_solver must be one of {list(IK_SOLVERS)}, got {self.ik_solver!r}")
        if self.raster_shape not in ("rectangle", "ellipse"):
            raise ConfigError(f"raster_shape must be 'rectangle' or 'ellipse', got {self.raster_shape!r}")
        for name in ("raster_passes", "settle_steps"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ConfigError(f"{name} must be an integer >= 1, got {value!r}")
        if not isinstance(self.planner, dict) or not isinstance(self.scene, dict):
            raise ConfigError("planner and scene must be JSON objects")
        try:  # every option value, through the planner's own checks, before anything runs
            options = {key: value for key, value in self.planner.items() if key != "method"}
            check_options(self.planner.get("method", "proj_gd_selection"), options,
                          np.array(self.theta_lower), np.array(self.theta_upper))
        except LasersimError as exc:
            raise ConfigError(f"planner: {exc}") from exc
        object.__setattr__(self, "_lesion", lesion_from_config(self.boundary))  # bad boundary -> ConfigError
        laser_parameters(self.laser)  # unknown laser -> ConfigError
        self.tissue_beam()  # unknown row or profile, bad parameters -> ConfigError
        scene = self.scene_config()  # unknown scene key or arm, bad geometry -> ConfigError
        check_episode_budget(self, scene.max_depth)  # no size key implies an array over the memory budget

    # -- construction ------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, values: dict[str, Any], base: EpisodeConfig | None = None) -> EpisodeConfig:
        """Return ``base`` (default: :meth:`default`) with the keys of ``values`` replaced (``_comment`` is ignored).

        Raises:
            ConfigError: an unknown key or a bad value.
        """
        if not isinstance(values, dict):
            raise ConfigError(f"an episode configuration must be a JSON object, got {type(values).__name__}")
        values = {key: value for key, value in values.items() if key != COMMENT_KEY}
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
        boundary = values.get("boundary") if isinstance(values, dict) else None
        if isinstance(boundary, dict) and isinstance(boundary.get("path"), str):  # a file beside the config
            values["boundary"] = {**boundary, "path": str(Path(path).parent / boundary["path"])}
        return cls.from_dict(values)

    @classmethod
    def default(cls) -> EpisodeConfig:
        """The default episode, ``assets/default_episode.json``."""
        from importlib import resources

        text = resources.files("lasersim.assets").joinpath("default_episode.json").read_text(encoding="utf-8")
        values = parse_json(text, "default episode config")
        values.pop(COMMENT_KEY, None)
        return cls(**values)

    def to_dict(self) -> dict[str, Any]:
        """The configuration as JSON-ready data."""
        return {
            f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v) for f in dataclasses.fields(self)
        }

    def lesion(self) -> Lesion:
        """The lesion :attr:`boundary` names (built, and checked, with the config)."""
        return self._lesion

    def scene_config(self) -> SceneConfig:
        """The :class:`SceneConfig`: defaults, the work box (:meth:`work_box`) on a
        :data:`WORK_TWIN_SHAPE` twin, :attr:`scene`'s overrides and the arm :attr:`robot`.

        A work box off the block is left out (the raster check then names the problem).
        """
        if "robot" in self.scene:
            raise ConfigError("scene: set the arm with the top-level key 'robot', not scene.robot")
        scene = scene_from_dict({"visual_shape": WORK_TWIN_SHAPE, **self.scene, "robot": self.robot})
        if "work_box" in self.scene:
            return scene
        box, half = np.asarray(self.work_box()), np.asarray(scene.tissue_size) / 2
        if (box[[0, 2]] >= half).any() or (box[[1, 3]] <= -half).any():
            return scene
        return dataclasses.replace(scene, work_box=tuple(box.tolist()))

    def work_box(self) -> list[float]:
        """The raster's bounding box plus :data:`WORK_MARGIN` and the jitter, about the tissue centre, m.

        The scene draws it at the physics resolution and frames the close-up on it
        (:attr:`lasersim.envs.scene.SceneConfig.work_box`; a ``scene.work_box`` key overrides it).
        """
        margin = WORK_MARGIN + self.raster_jitter
        (cx, cy), (sx, sy) = self.raster_center, self.raster_size
        return [cx - sx / 2 - margin, cx + sx / 2 + margin, cy - sy / 2 - margin, cy + sy / 2 + margin]

    def beam(self) -> BeamProfile:
        """The pulse's beam: the laser's fitted profile, with :attr:`amplitude` if set."""
        fitted = laser_parameters(self.laser).beam
        return fitted if self.amplitude is None else fitted.with_amplitude(self.amplitude)

    def tissue_beam(self) -> BeamProfile:
        """The profile the tissue is carved with (:attr:`tissue_profile`; None: :meth:`beam`).

        Raises:
            ConfigError: an unknown laser row or profile kind, or bad profile parameters.
        """
        spec = self.tissue_profile
        if spec is None:
            return self.beam()
        if isinstance(spec, str):
            true = laser_parameters(spec).beam
        else:
            try:
                true = profile_from_spec(spec)
            except LasersimError as exc:
                raise ConfigError(f"tissue_profile (a laser row name or a profile spec): {exc}") from None
        if self.amplitude is None:
            return true
        # The amplitude setting scales the true peak as it scales the nominal one (exact when the peaks agree).
        return true.with_amplitude(self.amplitude * (true.amplitude / laser_parameters(self.laser).beam.amplitude))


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
