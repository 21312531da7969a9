r"""The resection task: remove a whole lesion to its margin, one pulse per step (``lasersim/LaserResection-v0``).

:class:`ResectionTask` wraps a :class:`~lasersim.envs.surgery.LaserSurgery` (scene, arm, firing,
carving by :class:`~lasersim.tissue.TissueState`) and defines, independently of any RL API, an
episode on a lesion (:class:`~lasersim.envs.resection_target.ResectionTarget`), the action, the
observation, the reward and the episode's end; the gym env
(:class:`~lasersim.envs.resection_env.LaserResectionEnv`) and the dm_env env
(:mod:`lasersim.envs.resection_dm_env`) translate them.

Action :math:`a \in [-1, 1]^5`: the pulse centre :math:`c = m + a_{0:2} \odot h` over the centre
box (middle m, half-sizes h), the incidence angles :math:`\theta_{x,y}` mapped linearly from
[-1, 1] onto the planner's box, and the amplitude :math:`L = \tfrac{1 + a_4}{2} L_G` of the
nominal profile's peak :math:`L_G` (fractions below :data:`MIN_AMPLITUDE_FRACTION` fire that
fraction, which cuts nothing). ``step`` also takes a policy's :class:`~lasersim.policy.PulseCommand`.

Observation (float32): three maps over the centre box on an ``n x n`` lattice (row = y, column
= x; node (0, 0) is action (-1, -1)), flattened row-major to (n^2,) Boxes (the form
stable-baselines3 takes without a custom extractor), mm, clipped to [-:data:`MAP_LIMIT_MM`,
:data:`MAP_LIMIT_MM`]: ``surface_depth_mm`` (the cut so far, pristine minus current height),
``target_thickness_mm`` (the reachable target left under each column, from the pre-operative
scan as registered) and ``critical_depth_mm`` (depth of the first critical tissue under the
current surface, from the scan; :data:`MAP_LIMIT_MM` where none); and ``budget`` (pulses used /
budget) and ``completeness`` (1 - remaining / initial scan target on the map), (1,) each.

Reward of a pulse (mm^3): :math:`r = \Delta T - w_h \Delta O - w_c \Delta C - c`, the changes in
removed target, over-cut and critical volumes of :mod:`lasersim.resection_metrics` on the true
lesion, minus the pulse cost. Terminated when completeness reaches the threshold or (by
default) a critical structure is cut; truncated when the budget is spent.

Domain randomisation (:class:`~lasersim.envs.resection_config.ResectionConfig`; seeded by the
reset): per episode the true profile's amplitude and width and the scan's rigid registration
error, per pulse the amplitude and the pointing (centre, angles). Policies see the nominal
profile and the scan as registered: the view's ``beam`` and ``field``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from lasersim.beam_profile import BeamProfile
from lasersim.envs import resection_pulse as compiled_pulse
from lasersim.envs.firing import BeamMissError
from lasersim.envs.resection_config import ResectionConfig, resection_config
from lasersim.envs.resection_target import (
    FIELD_DEPTH,
    ResectionTarget,
    SampledLesion,
    draw_lesion,
    lesion_spec,
)
from lasersim.envs.surgery_view import LaserSurgeryView
from lasersim.errors import ConfigError, ParameterError
from lasersim.lazy_import import lazy_module
from lasersim.objective import ContourObjective
from lasersim.policy import PulseCommand
from lasersim.resection_metrics import ResectionGrid
from lasersim.sdf import SignedDistanceField
from lasersim.units import MM3_PER_M3
from lasersim.validation import as_array

MAP_LIMIT_MM = 10.0
"""Bound of the observation maps, mm."""
MIN_AMPLITUDE_FRACTION = 1e-6
"""Smallest amplitude fraction fired (PulseCommand amplitudes are > 0); it cuts nothing."""
CACHE_SIZE = 8
"""Placed lesions an env keeps (their sampled fields and column tables), by config."""
STALE_WINDOWS = 16
"""Pulse windows since the last observation that it samples again one by one; beyond, it samples the whole lattice."""
NOISE_BLOCK = 32
"""Pulses whose noise is drawn at once (:meth:`ResectionTask._draws`)."""
REWARD_KEYS = ("reward_removed_target", "reward_overcut", "reward_critical", "reward_pulse")
_FLOAT32 = np.dtype(np.float32)
"""The action space's dtype (an equal descriptor of another identity takes :func:`~lasersim.validation.as_array`)."""


class _Aim(NamedTuple):
    """A command's fields as :meth:`ResectionTask.fire` reads them (checked by the task that made them): the angle's
    and the centre's Python floats (lists, as :meth:`ResectionTask._noisy` takes them) or float64 arrays."""

    theta: list[float] | np.ndarray
    amplitude: float
    center: list[float] | np.ndarray


@dataclass(frozen=True)
class EpisodeDraw:
    """What the reset seed drew for an episode: the true profile and the scan's registration error.

    Attributes:
        beam: The true profile (nominal when the randomisation is off).
        registration: (3,) rigid shift of the scan as registered against the true lesion, m.
        seed: The episode seed (per-pulse noise comes from ``[seed, pulse]``).
    """

    beam: BeamProfile
    registration: np.ndarray
    seed: int


class ResectionView(LaserSurgeryView):
    """The policies' view of a resection: the nominal profile, the scan as registered, the lattice and budget."""

    @property
    def field(self):
        """The scan's signed target field as registered (world), ``value(points)``."""
        return self.task.observed.target

    @property
    def beam(self):
        """The nominal profile."""
        return self.task.nominal_beam

    @property
    def critical(self):
        """The scan's signed critical field as registered (world, > 0 inside a structure), or None."""
        return self.task.observed.critical

    @property
    def n_pulses(self) -> int:
        """The episode's pulse budget."""
        return self.task.target.budget

    @property
    def pulse_index(self) -> int:
        """Pulses fired so far (misses included)."""
        return self.task.steps

    def objective(self, center=None) -> ContourObjective:
        """The paper's contour objective of the next pulse (at ``center`` (x, y) m if given) on the registered
        scan and the nominal profile."""
        surgery = self._surgery
        return ContourObjective(self.beam, self.field, surgery.contour_points(center), surgery.pulse_center(center),
                                eps=surgery.config.eps)

    def observation(self) -> dict[str, np.ndarray]:
        """The env's observation of the current state."""
        return self.task.observation()

    def decode_action(self, action) -> PulseCommand:
        """The command an env action stands for."""
        return self.task.decode_action(action)


class ResectionTask:
    """Episode, action, observation and reward of the resection task on a shared surgery (module docstring).

    Args:
        surgery: The :class:`~lasersim.envs.surgery.LaserSurgery` (built once; its target is set per episode).
        config: A :class:`ResectionConfig`, a mapping of its options, or None.
        split: ``"train"`` or ``"test"``: where lesions are drawn from when a reset names none.
        lesion: A lesion spec (:func:`~lasersim.envs.resection_target.lesion_spec`) used by every reset
            that names none (None: drawn from the split by the reset seed).

    Raises:
        ConfigError: an unknown option, split or lesion.
        ParameterError: a bad option value.
    """

    def __init__(self, surgery, config: ResectionConfig | Mapping[str, Any] | None = None, *,
                 split: str = "train", lesion=None) -> None:
        self.config = resection_config(config)
        draw_lesion(split, np.random.default_rng(0))  # checks the split
        self.split, self.default_lesion = split, None if lesion is None else lesion_spec(lesion)
        self.surgery = surgery
        self.nominal_beam = surgery.beam
        self.tissue_base = surgery.config.tissue_beam()
        """The true profile without randomisation (the episode config's ``tissue_profile``, else the nominal)."""
        self.randomized = self.config.randomized(split)
        self.theta_lower = np.asarray(surgery.theta_lower, dtype=np.float64)
        self.theta_upper = np.asarray(surgery.theta_upper, dtype=np.float64)
        self.theta_z = float(np.clip(0.0, self.theta_lower[2], self.theta_upper[2]))
        self._theta_middle = ((self.theta_lower[:2] + self.theta_upper[:2]) / 2).tolist()
        self._theta_half = ((self.theta_upper[:2] - self.theta_lower[:2]) / 2).tolist()
        self._top = np.asarray(surgery.scene.config.tissue_center, dtype=np.float64)
        self._cache: dict[str, ResectionTarget] = {}
        self.target: ResectionTarget | None = None
        self.steps = 0
        self.compiled = True
        """Whether pulses take the compiled Gaussian path (:mod:`lasersim.envs.resection_pulse`) where it applies;
        False: the surgery's own path, timed stage by stage (the same floats bit for bit)."""
        self._pulse = compiled_pulse.CompiledPulse()
        self._noise_block: tuple[int, int] | None = None  # (episode seed, first pulse) of the noise drawn
        self._noise: list[list[float]] = []

    # -- episodes ------------------------------------------------------------------------------
    def _place(self, name: str, config: dict) -> ResectionTarget:
        key = repr(sorted(config.items()))
        if key not in self._cache:
            c = self.config
            spread = (c.amplitude_spread, c.sigma_spread) if self.randomized else (0.0, 0.0)
            widest = max((self.nominal_beam, self.tissue_base), key=lambda beam: beam.footprint_radius())
            widest = widest.with_amplitude(widest.amplitude * (1.0 + spread[0]))
            widest = widest.with_width_scale(1.0 + spread[1]) if spread[1] > 0.0 else widest
            reach = widest.footprint_radius() + 5 * c.pointing_sd  # beyond: healthy, booked by _metrics
            if len(self._cache) >= CACHE_SIZE:
                self._cache.pop(next(iter(self._cache)))
            surgery = self.surgery
            self._cache[key] = ResectionTarget(
                name, config, surgery.tissue.x, surgery.tissue.y, surgery.scene.pristine_heights, self._top,
                self.nominal_beam, margin=c.center_margin, reach=reach, budget_factor=c.budget_factor)
        return self._cache[key]

    def _draw(self, seed: int) -> EpisodeDraw:
        c, beam = self.config, self.tissue_base
        if not self.randomized:
            return EpisodeDraw(beam, np.zeros(3), seed)
        rng = np.random.default_rng([seed, 1])
        true = beam.with_amplitude(beam.amplitude * rng.uniform(1.0 - c.amplitude_spread, 1.0 + c.amplitude_spread))
        width = rng.uniform(1.0 - c.sigma_spread, 1.0 + c.sigma_spread)
        true = true.with_width_scale(width) if c.sigma_spread > 0.0 else true
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        return EpisodeDraw(true, direction * rng.uniform(*c.registration_range), seed)

    def reset(self, seed: int, lesion=None) -> dict[str, Any]:
        """Start an episode on ``lesion`` (a spec; None: the task's, else drawn by ``seed``); return the reset info.

        Raises:
            ConfigError: an unknown lesion, or one that does not fit on the tissue.
        """
        rng = np.random.default_rng([seed, 0])
        if lesion is not None:
            name, config = lesion_spec(lesion)
        elif self.default_lesion is not None:
            name, config = self.default_lesion
        else:
            name, config = draw_lesion(self.split, rng)
        self.target = target = self._place(name, config)
        low, high = target.box
        self._box_middle, self._box_size = ((low + high) / 2).tolist(), (high - low).tolist()
        self.draw = self._draw(seed)
        raster = np.tile(target.lattice, (int(np.ceil(target.budget / len(target.lattice))), 1))[: target.budget]
        self.surgery.set_target(target.lesion, target.sampled.target, raster)
        self.surgery.use_profiles(tissue_beam=self.draw.beam)
        self.surgery.reset(seed=seed)
        self._windows: list[tuple[int, int, int, int]] = []  # the grid window (r0, r1, c0, c1) of each carving pulse
        self._observed_maps()
        self.steps = 0
        self._start = time.perf_counter()
        self.metrics = self._metrics()
        return self.reset_info()

    def _observed_maps(self) -> None:
        """The scan as registered on the observation lattice: reach and critical depth (static per episode)."""
        n = self.config.map_size
        (low, high), target = self.target.box, self.target
        self.map_x, self.map_y = np.linspace(low[0], high[0], n), np.linspace(low[1], high[1], n)
        shift = self.draw.registration
        sampled = target.sampled
        self.observed = SampledLesion(_shifted(sampled.target, shift),
                                      None if sampled.critical is None else _shifted(sampled.critical, shift))
        pristine = np.full((n, n), self._top[2])
        grid = ResectionGrid(self.map_x, self.map_y, pristine, self.observed, depth=FIELD_DEPTH)
        reach, critical = grid.reach.ravel(), grid.critical_depth().ravel()
        tissue = self.surgery.tissue  # the grid cell (lower node) of each lattice column and row: its bilinear stencil
        cells = tuple(np.minimum(np.clip((lattice - axis[0]) / (axis[1] - axis[0]), 0.0, len(axis) - 1.0)
                                 .astype(np.intp), len(axis) - 2)
                      for lattice, axis in ((self.map_y, tissue.y), (self.map_x, tissue.x)))
        # the grid as TissueState.height_at reads it: origin and mean steps
        heightfield = (float(tissue.x[0]), float(tissue.y[0]), float(np.diff(tissue.x).mean()),
                       float(np.diff(tissue.y).mean()))
        self._map_state = lazy_module("lasersim.resection_map_kernel").map_state(
            heightfield, self.map_x, self.map_y, cells, float(self._top[2]), np.empty(n * n), reach, critical,
            float(reach.sum()), MAP_LIMIT_MM, lazy_module("lasersim.pairwise_sum").tree_layout((n * n,)))
        self._seen: int | None = None  # pulse windows already sampled (None: sample the whole lattice)

    # -- action --------------------------------------------------------------------------------
    action_dim = 5

    def decode_action(self, action) -> PulseCommand:
        """Return the :class:`~lasersim.policy.PulseCommand` of an action (validated, then clipped into [-1, 1]).

        Raises:
            ShapeError: not numeric or not of shape (5,).
            NonFiniteError: NaN or infinity.
            ParameterError: a complex action.
        """
        theta, amplitude, center = self._decode(action)
        return PulseCommand(np.array(theta), amplitude, np.array(center))

    def _decode(self, action) -> _Aim:
        """:meth:`decode_action`'s (theta, amplitude, centre), in Python floats (the same IEEE operations as numpy's
        on the (2,) halves of the boxes, and ``np.clip``'s values)."""
        values = None
        if type(action) is np.ndarray and action.dtype is _FLOAT32 and action.shape == (self.action_dim,):
            values = action.tolist()  # the action space's: its Python floats are the float32 values, exactly
            values = values if all(map(math.isfinite, values)) else None  # else as_array names the error
        if values is None:
            if np.iscomplexobj(action):
                raise ParameterError("action must be real, got a complex array")
            values = as_array(action, "action", (self.action_dim,)).tolist()
        a = [value if -1.0 <= value <= 1.0 else (-1.0 if value < -1.0 else 1.0) for value in values]  # min(max())
        (mx, my), (sx, sy) = self._box_middle, self._box_size
        (tx, ty), (hx, hy) = self._theta_middle, self._theta_half
        fraction = max((1.0 + a[4]) / 2, MIN_AMPLITUDE_FRACTION)
        return _Aim([tx + a[2] * hx, ty + a[3] * hy, self.theta_z], float(fraction * self.nominal_beam.amplitude),
                    [mx + a[0] * sx / 2, my + a[1] * sy / 2])

    def command(self, action) -> PulseCommand:
        """A policy's command (angle clipped into the box, centre into the centre box) or an action's."""
        return self._clipped(action) if isinstance(action, PulseCommand) else self.decode_action(action)

    def aim(self, action) -> PulseCommand | _Aim:
        """What :meth:`fire` fires for an action or a policy's command (the env's step): :meth:`command`'s fields,
        an action's without building its :class:`~lasersim.policy.PulseCommand`.

        Raises:
            ShapeError, NonFiniteError, ParameterError: a bad action.
        """
        return self._clipped(action) if isinstance(action, PulseCommand) else self._decode(action)

    def _clipped(self, command: PulseCommand) -> PulseCommand:
        """A policy's command with its angle clipped into the box and its centre (the raster's next if None) into the
        centre box."""
        center = self.surgery.next_center()[:2] if command.center is None else command.center
        return PulseCommand(np.clip(command.theta, self.theta_lower, self.theta_upper), command.amplitude,
                            np.clip(center, *self.target.box))

    # -- firing --------------------------------------------------------------------------------
    def fire(self, command: PulseCommand | _Aim):
        """Fire a command (nominal amplitude; or :meth:`aim`'s) with the pulse's noise; return (record, metrics before).

        The record is None for a void pulse, which carves nothing but counts against the budget:
        a beam that misses the tissue, or a cut deeper than the heightfield holds.
        """
        amplitude = self.nominal_beam.amplitude if command.amplitude is None else command.amplitude
        theta, amplitude, center = self._noisy(command.theta, amplitude, command.center)
        surgery, contour = self.surgery, self.config.contour_cost
        try:
            record = self._pulse.fire_values(surgery, theta, amplitude, center, contour) if (
                self.compiled and compiled_pulse.supports(surgery)) else None
            if record is None:  # the surgery's own path (the reference; a pulse the compiled path leaves to it)
                record = surgery.fire(np.array(theta), amplitude, center=np.array(center), contour_cost=contour)
        except (BeamMissError, ConfigError):  # a miss, or a cut deeper than the heightfield holds: nothing carved
            record = None
        self.steps += 1
        if record is not None:  # where the observation samples again
            rows, cols = record.window
            self._windows.append((rows.start, rows.stop, cols.start, cols.stop))
        previous = self.metrics
        self.metrics = self._metrics((slice(0, 0), slice(0, 0)) if record is None else record.window)
        return record, previous

    def _noisy(self, theta, amplitude: float, center) -> tuple[list[float], float, list[float]]:
        """The next pulse's (theta, amplitude, centre) with its noise, when randomised, in Python floats (fresh lists).

        ``theta`` (3,) and ``center`` (2,) are finite vectors: float64 arrays as :meth:`fire` gets them (a command's),
        or :meth:`_decode`'s lists of checked floats.

        Five standard normal draws of the stream ``[seed, 2, pulse]``: the amplitude's factor, the
        centre's and the angles' offsets (``standard_normal(5)``: ``normal()``'s draws in turn), added
        in Python floats (numpy's ``center += sd * z[1:3]`` and ``theta[:2] += sd * z[3:5]``, element by
        element: the same IEEE operations).
        """
        tx, ty, tz = theta if type(theta) is list else as_array(theta, "theta", (3,)).tolist()
        cx, cy = center if type(center) is list else as_array(center, "center", (2,)).tolist()
        if not self.randomized:
            return [tx, ty, tz], amplitude, [cx, cy]
        c, z = self.config, self._draws()
        amplitude *= max(1.0 + c.pulse_amplitude_cv * z[0], MIN_AMPLITUDE_FRACTION)
        spot, angle = c.pointing_sd, c.pointing_angle_sd
        return [tx + angle * z[3], ty + angle * z[4], tz], amplitude, [cx + spot * z[1], cy + spot * z[2]]

    def _draws(self) -> list[float]:
        """The pulse's ``standard_normal(5)`` of the stream ``[seed, 2, pulse]`` (Python floats), drawn with those of
        the pulses of its block of :data:`NOISE_BLOCK` (each from its own stream:
        :func:`~lasersim.stream_normals.stream_normals`: the same floats as numpy's streams, built faster).
        """
        seed, step = self.draw.seed, self.steps
        first = step - step % NOISE_BLOCK
        if self._noise_block != (seed, first):
            normals = lazy_module("lasersim.stream_normals").stream_normals(seed, 2, first, NOISE_BLOCK, 5)  # numba
            self._noise = [z.tolist() for z in normals]
            self._noise_block = (seed, first)
        return self._noise[step - first]

    def _metrics(self, pulse: tuple[slice, slice] | None = None) -> dict[str, float]:
        """The true metrics, plus any cut outside the metrics window booked as over-cut.

        The window holds the centre box (the footprint and a margin) and a perpendicular pulse's
        footprint radius around it: outside it all tissue is healthy (a critical structure there
        is not scored), so a tilted pulse's cut beyond it is over-cut. Given the grid window
        ``pulse`` holding every node the last pulse changed (empty for a void pulse), only the
        columns whose heights changed in it (against the heights last scored) are split again and
        only the pulse's window of each sum re-added (the same numbers as a full split and
        ``np.sum``); None splits and sums every column (a reset).
        """
        if pulse is not None and (pulse[0].stop <= pulse[0].start or pulse[1].stop <= pulse[1].start):
            return {**self.metrics, "n_pulses": self.steps, "wall_s": time.perf_counter() - self._start}  # no change
        tissue = self.surgery.tissue
        heights, pristine = tissue.heights, tissue.pristine
        if pulse is None:
            from lasersim.pairwise_sum import PairwiseSum, buffer_chunk  # numba: on first use

            rows, cols = self.target.window
            metrics = self.target.grid.metrics(heights[rows, cols])
            self._cut = pristine - heights
            inner = self._cut[rows, cols]  # its np.sum runs through numpy's buffer unless contiguous
            self._inner_cut = inner.ravel().copy()
            self._cut_sums = (PairwiseSum(self._cut.reshape(-1)), PairwiseSum(
                self._inner_cut, None if inner.flags.c_contiguous else buffer_chunk(inner.shape[1])))
            self._cut_book = lazy_module("lasersim.resection_kernel").cut_book(
                self._cut, self._cut_sums[0].arrays, (rows.start, rows.stop, cols.start, cols.stop), self._inner_cut,
                self._cut_sums[1].arrays)
        else:  # only the pulse's window changed: the grid scores the columns in it whose heights did, the cut booked
            metrics = self.target.grid.metrics_with_cut(
                self._cut_book, pristine, heights, (pulse[0].start, pulse[0].stop, pulse[1].start, pulse[1].stop))
        total, inside = (part.total for part in self._cut_sums)  # np.sum of the cut and of its window, bit for bit
        outside = (total - inside) * tissue.cell_area * MM3_PER_M3
        if outside > 0.0:
            metrics["removed_mm3"] += outside
            metrics["overcut_mm3"] += outside
            target = metrics["target_mm3"]
            metrics["overcut_fraction"] = metrics["overcut_mm3"] / target if target > 0.0 else 0.0
        metrics["n_pulses"] = self.steps
        metrics["wall_s"] = time.perf_counter() - self._start
        return metrics

    # -- observation ---------------------------------------------------------------------------
    def observation_bounds(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Return ``name -> (low, high)`` float32 arrays of the observation's shapes."""
        cells = self.config.map_size**2

        def box(size: int, low: float, high: float):
            return np.full(size, low, np.float32), np.full(size, high, np.float32)

        return {
            "surface_depth_mm": box(cells, -MAP_LIMIT_MM, MAP_LIMIT_MM),
            "target_thickness_mm": box(cells, 0.0, MAP_LIMIT_MM),
            "critical_depth_mm": box(cells, -MAP_LIMIT_MM, MAP_LIMIT_MM),
            "budget": box(1, 0.0, 1.0),
            "completeness": box(1, 0.0, 1.0),
        }

    def observation(self) -> dict[str, np.ndarray]:
        """Return a fresh observation (float32, clipped into :meth:`observation_bounds`).

        The surface is sampled again only at the lattice nodes whose bilinear stencil (with a
        node's margin) meets a window that pulses changed since the last observation; the maps are
        :func:`~lasersim.resection_map_kernel.observe`'s (the numpy formulas' floats).
        """
        windows, seen = self._windows, self._seen
        pending = None if seen is None or len(windows) - seen > STALE_WINDOWS else np.array(
            windows[seen:], dtype=np.int64).reshape(-1, 4)
        self._seen = len(windows)
        keys = ("surface_depth_mm", "target_thickness_mm", "critical_depth_mm", "budget", "completeness")
        return dict(zip(keys, lazy_module("lasersim.resection_map_kernel").observe(
            self._map_state, self.surgery.tissue._heights, pending, self.steps / self.target.budget)))  # read only

    # -- reward and episode end ----------------------------------------------------------------
    def reward(self, previous: dict[str, float]) -> tuple[float, dict[str, float]]:
        """Return the reward of the last pulse (mm^3) and its components (they sum to it)."""
        c, now = self.config, self.metrics
        components = {
            "reward_removed_target": now["removed_target_mm3"] - previous["removed_target_mm3"],
            "reward_overcut": -c.overcut_weight * (now["overcut_mm3"] - previous["overcut_mm3"]),
            "reward_critical": -c.critical_weight * (now["critical_mm3"] - previous["critical_mm3"]),
            "reward_pulse": -c.pulse_cost,
        }
        return float(sum(components.values())), components

    @property
    def terminated(self) -> bool:
        """Completeness reached the threshold, or a critical structure was cut (when that ends the episode)."""
        m = self.metrics
        return m["completeness"] >= self.config.completeness_threshold or (
            self.config.terminate_on_critical and m["critical_mm3"] > 0.0)

    @property
    def truncated(self) -> bool:
        """The pulse budget is spent."""
        return self.steps >= self.target.budget

    def info(self, record, reward_info: dict[str, float]) -> dict[str, Any]:
        """The reward components, the metrics (``METRIC_KEYS`` of :mod:`lasersim.resection_metrics`, n_pulses).

        ``wall_s`` (the episode's wall time so far, in :attr:`metrics` and ``lasersim resect``'s
        metrics.json) is left out: an info must be the same for the same seed and actions.
        """
        info = {**reward_info, **self.metrics, "pulse_void": record is None, "budget": self.target.budget}
        info.pop("wall_s", None)  # _seeded's, without a second dict
        return info

    def reset_info(self) -> dict[str, Any]:
        """The info of a reset: the lesion, the budget, the zero reward components and the metrics."""
        return {
            "lesion": self.target.name,
            **dict.fromkeys(REWARD_KEYS, 0.0),
            **_seeded(self.metrics),
            "pulse_void": False,
            "budget": self.target.budget,
        }

    def view(self) -> ResectionView:
        """The read-only view policies act on."""
        return ResectionView(self.surgery, self)


def _seeded(metrics: dict[str, float]) -> dict[str, float]:
    """The metrics without the wall time (what the seed fixes)."""
    return {key: value for key, value in metrics.items() if key != "wall_s"}


def _shifted(field: SignedDistanceField, shift: np.ndarray) -> SignedDistanceField:
    """``field`` moved by ``shift`` (3,), m."""
    return SignedDistanceField(field.values, field.origin + shift, field.spacing)


__all__ = ["ResectionTask", "ResectionView"]
