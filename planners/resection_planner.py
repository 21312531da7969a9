r"""The resection planner's loop state: floor, lattice, plan, and the next perpendicular pulse.

Set up once per episode from the first view (the pre-operative scan and the surface before any
pulse, :meth:`ResectionPlanner.setup`):

- the *window*: the columns where the scan has target :data:`~lasersim.lesion_generators.FOOTPRINT_DEPTH`
  under the surface, their bounding box grown by ``reach`` (the crater's support);
- the *floor* :math:`F` on the window's grid: the boundary (:class:`~lasersim.resection_metrics.ResectionGrid`
  of the scan: the first target segment under each column) raised by ``margin``, and at least a
  critical structure's top raised by ``critical_margin``; outside the footprint the pristine surface;
- the *lattice*: every ``stride``-th window node (pitch :math:`\approx` ``pitch``), where the wanted
  cut is sampled; its candidate centres are every ``center_stride``-th lattice node within
  ``center_margin`` of the footprint's bounding box (a pulse per centre at most, mostly: the
  pulse count is what the budget limits).

Before each pulse (:meth:`ResectionPlanner.next_pulse`) on the observed surface :math:`h`: the
wanted cut :math:`A = (h - F)_+` on the lattice is deconvolved by the crater
(:class:`~lasersim.planners.deconvolution.CraterDeconvolution`; the first plan from zero with
``iterations`` steps, then warm-started from the previous plan less the fired pulse with
``replan_iterations``), and the lattice site with the largest planned amplitude is fired at the
smaller of its plan and its safe amplitude (:func:`~lasersim.planners.safe_amplitude.safe_amplitude`
with gain :math:`\hat g (1 + \delta)`). A site whose safe amplitude is below ``min_amplitude`` is
dropped for the rest of the episode (the surface only goes down, so it stays unsafe). No site
left, or no planned amplitude above ``min_amplitude``: the planner is finished.

Closed loop, the model (:meth:`ResectionPlanner.observe`): the crater of the last perpendicular
pulse is the change of the surface (perpendicular pulses on a heightfield superpose), so its
volume and its second moment about its own centroid, against the nominal crater's at the
commanded centre, give the width scale :math:`\hat s = \sqrt{M_{ratio}}` and the delivered gain
:math:`\hat g = V_{ratio} / \hat s^2` (for profiles that scale their width); neither depends on
where the pulse landed, so the pointing error does not bias them (a peak read at the commanded
centre would). They are averaged over the pulses fired so far at more than :data:`OBSERVED_FRACTION` of the peak;
the plan's kernel follows them when either moves by more than :data:`MODEL_CHANGE`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from lasersim.errors import ConfigError, ParameterError
from lasersim.lesion import Lesion
from lasersim.lesion_generators import FOOTPRINT_DEPTH
from lasersim.planners.deconvolution import CraterDeconvolution, crater_kernel
from lasersim.planners.overcut_budget import BudgetPass
from lasersim.planners.safe_amplitude import safe_amplitude
from lasersim.planners.tilt_pass import Pulse, TiltPass
from lasersim.resection_metrics import ResectionGrid
from lasersim.rotation import PERPENDICULAR
from lasersim.validation import is_finite_number

MAX_ITERATIONS = 100_000
"""The most gradient steps a plan may take (about 70 x the first plan's default: minutes, not days)."""
SCAN_DEPTH = 5e-3
"""Depth of the scan's column table under the surface, m (the resection fields' depth)."""
MODEL_CHANGE = 0.01
"""Relative change of the estimated gain or width that rebuilds the plan's kernel."""
OBSERVED_FRACTION = 0.02
"""Smallest commanded amplitude, as a fraction of the nominal peak, whose crater updates the model."""


@dataclass(frozen=True)
class ResectSettings:
    """Settings of the resection planner (SI units).

    Attributes:
        margin: Floor above the boundary, m.
        critical_margin: Floor above a critical structure, m.
        amplitude_safety: delta, the fraction above the commanded amplitude a pulse may deliver.
        overcut_weight: w of the deconvolution.
        pitch: Pitch of the lattice the cut is planned on, m (rounded to a multiple of the grid's).
        center_stride: Centres on every this-many lattice nodes.
        center_margin: How far outside the footprint's bounding box centres may lie, m.
        iterations: Gradient steps of the first plan.
        replan_iterations: Gradient steps of each later plan (warm-started).
        min_amplitude: Smallest amplitude fired, as a fraction of the nominal peak.
        adapt: Estimate the delivered gain and width from the observed craters (closed loop).
        depth_tolerance: tau of the safe amplitude: how far the cavity may reach below the floor, m.
        core: eta of the safe amplitude: the fraction of its peak above which a crater's columns are checked.
        tilt: Tilt of the clean-up pass's wall pulses towards the wall, rad (0: perpendicular only; < 0: away).
        cleanup: Run the clean-up pass (:class:`~lasersim.planners.tilt_pass.TiltPass`) once the plan is done.
        cleanup_candidates: Residual nodes the clean-up pass tries per pulse.
        cleanup_residual: Smallest residual the clean-up pass aims at, m.
        cleanup_removed: Smallest residual volume a clean-up pulse must remove, m^3.
        cleanup_tolerance: tau of the clean-up pass, m (its pulses' tails may reach this far below the floor).
        lock_fired: A site fired at its planned amplitude takes no further pulse (the re-plans, on a
            surface the pointing and model errors moved, would otherwise spread the remainder over
            many sites in ever smaller pulses).
        stall_pulses: The plan is done (the clean-up pass takes over), or the clean-up pass is, once the
            residual above the floor fell by less than the fraction ``stall_drop`` over the last
            this-many pulses (pulses that land off their centre and cut tails, not residual), when the
            observed pointing error (:meth:`ResectionPlanner.pointing_error`) exceeds ``stall_pointing``
            (:meth:`ResectionPlanner.stalled`); the budget pass then ends the episode.
        stall_drop: See ``stall_pulses``.
        stall_pointing: See ``stall_pulses``, m.
        stop_residual: Finished once the residual above the floor (the sum of (h - F)_+ over the footprint)
            is at most this fraction of the first one.
        overcut_budget: Over-cut the budget pass (:class:`~lasersim.planners.overcut_budget.BudgetPass`, after
            the clean-up pass) may bring the episode's total to, as a fraction of the target volume (0: no pass).
        noisy_overcut_budget: The budget pass's ``overcut_budget`` when the craters land off their commanded
            centres (:meth:`ResectionPlanner.pointing_error` above ``stall_pointing``, as in the stall rule): there
            the plan and the clean-up pass stall with target left at the registered floor, which the pointing
            and registration errors move, and the budget pass is what removes it.
        overcut_price: lambda of the budget pass (residual volume an over-cut volume is worth).
        budget_candidates: Nodes the budget pass tries per pulse.

    Raises:
        ParameterError: a field of the wrong type (a bool where a number goes, a float where an int does;
            an int may stand for a float), a number that is not finite, or one out of its range.
    """

    margin: float = 0.0
    critical_margin: float = 3e-4
    amplitude_safety: float = 0.0
    overcut_weight: float = 50.0
    pitch: float = 2e-4
    center_stride: int = 2
    center_margin: float = 4e-4
    iterations: int = 1500
    replan_iterations: int = 6
    min_amplitude: float = 5e-3
    adapt: bool = True
    depth_tolerance: float = 5e-6
    core: float = 0.2
    tilt: float = 0.6
    cleanup: bool = True
    cleanup_candidates: int = 4
    cleanup_residual: float = 3e-6
    cleanup_removed: float = 1e-12
    cleanup_tolerance: float = 5e-6
    stop_residual: float = 0.0
    stall_pulses: int = 10
    stall_drop: float = 0.05
    stall_pointing: float = 2e-5
    lock_fired: bool = True
    overcut_budget: float = 0.008
    noisy_overcut_budget: float = 0.04
    overcut_price: float = 1.0
    budget_candidates: int = 24

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> ResectSettings:
        """Settings from a mapping of field names to values (a parsed JSON object, SI units).

        Raises:
            ConfigError: ``values`` is not a mapping, or names a field the settings do not have.
            ParameterError: a value of the wrong type or out of its range.
        """
        if not isinstance(values, Mapping):
            raise ConfigError(f"resect settings must be an object of field names, got {type(values).__name__}")
        names = [field.name for field in fields(cls)]
        for key in values:
            if key not in names:
                raise ConfigError(f"unknown resect setting {key!r} (one of {', '.join(names)})")
        return cls(**values)

    def __post_init__(self) -> None:
        for field in fields(self):  # the annotations are the names "float", "int", "bool"
            value, kind = getattr(self, field.name), field.type
            flag = isinstance(value, (bool, np.bool_))
            if kind == "bool":
                valid, wanted = flag, "a bool"
            elif kind == "int":
                valid, wanted = isinstance(value, (int, np.integer)) and not flag, "an int"
            else:
                valid, wanted = is_finite_number(value), "a finite number"
            if not valid:
                raise ParameterError(f"{field.name} must be {wanted}, got {value!r:.40}")
        for name in ("margin", "critical_margin", "amplitude_safety", "center_margin", "depth_tolerance",
                     "cleanup_tolerance", "overcut_budget", "noisy_overcut_budget", "overcut_price"):
            if not 0.0 <= getattr(self, name) < float("inf"):
                raise ParameterError(f"{name} must be finite and >= 0, got {getattr(self, name)}")
        if not 0.0 <= self.stall_drop < 1.0:
            raise ParameterError(f"stall_drop must be in [0, 1), got {self.stall_drop}")
        if not 0.0 <= self.stop_residual < 1.0:
            raise ParameterError(f"stop_residual must be in [0, 1), got {self.stop_residual}")
        for name in ("pitch", "min_amplitude"):
            if not getattr(self, name) > 0.0:
                raise ParameterError(f"{name} must be > 0, got {getattr(self, name)}")
        if not 0.0 <= self.core < 1.0:
            raise ParameterError(f"core must be in [0, 1), got {self.core}")
        if not self.overcut_weight >= 1.0:
            raise ParameterError(f"overcut_weight must be >= 1, got {self.overcut_weight}")
        if self.iterations < 0 or self.replan_iterations < 0 or self.center_stride < 1 or self.stall_pulses < 1:
            raise ParameterError("iterations and replan_iterations must be >= 0, center_stride and stall_pulses >= 1")
        if max(self.iterations, self.replan_iterations) > MAX_ITERATIONS:  # a plan's cost grows with them
            raise ParameterError(f"iterations and replan_iterations must be at most {MAX_ITERATIONS}, "
                                 f"got {self.iterations}, {self.replan_iterations}")
        if not abs(self.tilt) <= 1.2 or self.cleanup_candidates < 1 or self.budget_candidates < 1:
            raise ParameterError(f"tilt must be in [-1.2, 1.2] rad and cleanup_candidates, budget_candidates >= 1, "
                                 f"got {self.tilt}, {self.cleanup_candidates}, {self.budget_candidates}")


class _ScanLesion(Lesion):
    """The view's scan (world-frame fields) as a :class:`~lasersim.lesion.Lesion` for the column table."""

    def __init__(self, target, critical) -> None:
        self.target, self.critical = target, critical

    def signed_distance(self, points) -> np.ndarray:
        return self.target.value(points)

    def critical_distance(self, points) -> np.ndarray | None:
        return None if self.critical is None else self.critical.value(points)


@dataclass
class _Model:
    """The planning model: gain (delivered / commanded peak) and width scale, from observed craters."""

    gain: float = 1.0
    width: float = 1.0
    samples: int = 0


def _moments(crater: np.ndarray, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, float]:
    r"""Centroid (x, y) m and second moment about it, :math:`\sum |x - \bar x|^2 d / \sum d`, m^2, of a crater."""
    total = float(crater.sum())
    if not total > 0.0:
        return np.zeros(2), 0.0
    mx, my = float(crater.sum(axis=0) @ x) / total, float(crater.sum(axis=1) @ y) / total
    return np.array([mx, my]), float(crater.sum(axis=0) @ (x - mx) ** 2 + crater.sum(axis=1) @ (y - my) ** 2) / total


class ResectionPlanner:
    """The loop state of the module docstring.

    Args:
        settings: A :class:`ResectSettings`.
    """

    def __init__(self, settings: ResectSettings) -> None:
        self.settings = settings
        self.finished = False

    # -- set-up --------------------------------------------------------------------------------
    def setup(self, heights, grid_x, grid_y, field, critical, beam) -> None:
        """Window, floor, lattice and the first plan, from the surface before any pulse and the scan."""
        s, heights = self.settings, np.asarray(heights, dtype=np.float64)
        gx, gy = np.asarray(grid_x, dtype=np.float64), np.asarray(grid_y, dtype=np.float64)
        self.beam, self.peak = beam, float(beam.amplitude)
        dx = float(gx[1] - gx[0])
        mx, my = np.meshgrid(gx, gy)
        under = np.column_stack((mx.ravel(), my.ravel(), heights.ravel() - FOOTPRINT_DEPTH))
        inside = (np.asarray(field.value(under)) > 0.0).reshape(heights.shape)
        self.finished = not inside.any()
        if self.finished:
            return
        reach = beam.support_radius(1e-6 * self.peak)
        rows, cols = np.flatnonzero(inside.any(axis=1)), np.flatnonzero(inside.any(axis=0))
        pad = int(np.ceil(reach / dx))
        r0, r1 = max(rows[0] - pad, 0), min(rows[-1] + pad + 1, len(gy))
        c0, c1 = max(cols[0] - pad, 0), min(cols[-1] + pad + 1, len(gx))
        self.window = (slice(r0, r1), slice(c0, c1))
        self.x, self.y, self.dx = gx[c0:c1], gy[r0:r1], dx
        pristine = heights[self.window]
        table = ResectionGrid(self.x, self.y, pristine, _ScanLesion(field, critical), depth=SCAN_DEPTH)
        self.boundary_floor = np.where(table.footprint, pristine - table.reach + s.margin, pristine)
        critical_depth = table.critical_depth()
        self.critical_floor = np.where(np.isnan(critical_depth), -np.inf,
                                       pristine - np.nan_to_num(critical_depth) + s.critical_margin)
        self.floor = np.maximum(self.boundary_floor, self.critical_floor)
        self.stride = max(int(round(s.pitch / dx)), 1)
        lx, ly = self.x[:: self.stride], self.y[:: self.stride]
        low = np.array([gx[cols[0]], gy[rows[0]]]) - s.center_margin
        high = np.array([gx[cols[-1]], gy[rows[-1]]]) + s.center_margin
        self.allowed = ((lx[None, :] >= low[0]) & (lx[None, :] <= high[0])
                        & (ly[:, None] >= low[1]) & (ly[:, None] <= high[1]))
        sub = np.zeros_like(self.allowed)
        sub[:: s.center_stride, :: s.center_stride] = True
        self.allowed &= sub
        self.lattice_x, self.lattice_y = lx, ly
        self.footprint = table.footprint
        self.first_residual = self.residual(pristine)
        self._history: list[float] = []
        self.cleanup: TiltPass | None = None
        self.budget_pass: BudgetPass | None = None
        self.target_volume = self.dx**2 * float(np.sum(np.maximum(pristine - self.boundary_floor, 0.0)))
        self.model = _Model()
        self._ratios: list[tuple[float, float]] = []
        self._offsets: list[float] = []
        self._rebuild()
        self.plan = self.solver.solve(self.wanted(pristine), upper=self.peak,
                                      iterations=s.iterations)
        self._last: tuple[np.ndarray, int, int, float] | None = None

    def _rebuild(self) -> None:
        """The deconvolution's kernel from the current model (delivered crater per commanded amplitude)."""
        self.model_beam = self._model_beam()
        kernel = self.model.gain * crater_kernel(self.model_beam, self.stride * self.dx)
        self.solver = CraterDeconvolution(kernel, self.allowed.shape, self.settings.overcut_weight, self.allowed)

    def _model_beam(self):
        beam = self.beam
        if self.model.width != 1.0:
            try:
                beam = beam.with_width_scale(self.model.width)
            except ParameterError:
                pass
        return beam

    def residual(self, heights_window: np.ndarray) -> float:
        r"""The residual above the floor over the footprint, :math:`R = \sum_{footprint} (h - F)_+`, m.

        A sum of column heights on the window's grid (times ``dx ** 2``: the volume, m^3); what the
        stop rule (``stop_residual``) and the stall rule (:meth:`stalled`) compare.

        Args:
            heights_window: (ny, nx) surface heights on the window's grid, m.
        """
        return float(np.sum(np.maximum(heights_window - self.floor, 0.0)[self.footprint]))

    def wanted(self, heights_window: np.ndarray) -> np.ndarray:
        """The wanted cut :math:`A = (h - F)_+` on the lattice (every ``stride``-th window node), m.

        Args:
            heights_window: (ny, nx) surface heights on the window's grid, m.
        """
        room = heights_window - self.floor
        return np.maximum(room[:: self.stride, :: self.stride], 0.0)

    # -- the loop ------------------------------------------------------------------------------
    def observe(self, heights_window: np.ndarray) -> None:
        """Update the model from the last pulse's crater (the surface's change since it was planned)."""
        if self._last is None or not self.settings.adapt:
            return
        before, row, col, amplitude = self._last
        self._last = None
        if amplitude < OBSERVED_FRACTION * self.peak:
            return
        crater = np.maximum(before - heights_window, 0.0)
        s_sq = (self.x[None, :] - self.x[col]) ** 2 + (self.y[:, None] - self.y[row]) ** 2
        nominal = self.beam.with_amplitude(amplitude).radial_depth(s_sq)
        (landed, spread), (_, nominal_spread) = _moments(crater, self.x, self.y), _moments(nominal, self.x, self.y)
        spread_ratio = spread / nominal_spread
        volume_ratio = float(crater.sum() / nominal.sum())
        if not (spread_ratio > 0.0 and volume_ratio > 0.0):
            return
        self._offsets.append(float(np.hypot(landed[0] - self.x[col], landed[1] - self.y[row])))
        self._ratios.append((spread_ratio, volume_ratio))
        spreads, volumes = np.mean(self._ratios, axis=0)
        model = _Model(float(volumes / spreads), float(np.sqrt(spreads)), len(self._ratios))
        if max(abs(model.gain / self.model.gain - 1.0), abs(model.width / self.model.width - 1.0)) > MODEL_CHANGE:
            self.model = model
            self._rebuild()

    def next_pulse(self, heights_window) -> Pulse | None:
        """Re-plan on the observed window heights and return the next :class:`Pulse`, or None: finished."""
        if self.finished:
            return None
        s, heights_window = self.settings, np.asarray(heights_window, dtype=np.float64)
        residual = self.residual(heights_window)
        if residual <= s.stop_residual * self.first_residual:
            self.finished = True
            return None
        self._history.append(residual)
        stalled = self.stalled()
        if self.budget_pass is not None:
            if stalled:
                self.finished = True
                return None
            return self._budget_pulse(heights_window)
        if self.cleanup is not None:
            if stalled:
                return self._start_budget(heights_window)
            return self._cleanup_pulse(heights_window)
        self.observe(heights_window)
        if stalled:
            return self._start_cleanup(heights_window)
        self.plan = self.solver.solve(self.wanted(heights_window), start=self.plan,
                                      upper=self.peak, iterations=s.replan_iterations)
        smallest = s.min_amplitude * self.peak
        gain = self.safe_gain()
        radius = int(np.ceil(self.model_beam.support_radius(1e-6 * self.peak) / self.dx))
        order = np.argsort(-self.plan, axis=None, kind="stable")
        for flat in order:
            planned = float(self.plan.flat[flat])
            if planned < smallest:
                break
            i, j = np.unravel_index(flat, self.plan.shape)
            row, col = i * self.stride, j * self.stride
            rows = slice(max(row - radius, 0), row + radius + 1)
            cols = slice(max(col - radius, 0), col + radius + 1)
            s_sq = (self.x[cols][None, :] - self.x[col]) ** 2 + (self.y[rows][:, None] - self.y[row]) ** 2
            room = heights_window[rows, cols] - self.floor[rows, cols]
            safe = safe_amplitude(self.model_beam, s_sq.ravel(), room.ravel(), self.peak, gain=gain,
                                  tolerance=s.depth_tolerance, core=s.core)
            amplitude = min(planned, safe)
            if amplitude >= smallest:
                self.plan[i, j] = planned - amplitude
                if s.lock_fired and amplitude == planned:
                    self.allowed[i, j] = False  # fired as planned: the re-plans put the rest elsewhere
                self._last = (heights_window.copy(), row, col, amplitude)
                return Pulse(np.array([self.x[col], self.y[row]]), amplitude, PERPENDICULAR)
            self.allowed[i, j] = False  # the solver's mask: no pulse here any more
            self.plan[i, j] = 0.0
        return self._start_cleanup(heights_window)

    def _start_cleanup(self, heights_window: np.ndarray) -> Pulse | None:
        s = self.settings
        if not s.cleanup:
            return self._start_budget(heights_window)
        self._history = [self._history[-1]]
        self.cleanup = TiltPass(self.x, self.y, self.floor, self.footprint, self.model_beam, stride=self.stride,
                                tilt=s.tilt, candidates=s.cleanup_candidates, min_residual=s.cleanup_residual,
                                min_removed=s.cleanup_removed, tolerance=s.cleanup_tolerance,
                                core=s.core)
        return self._cleanup_pulse(heights_window)

    def _cleanup_pulse(self, heights_window: np.ndarray) -> Pulse | None:
        pulse = self.cleanup.next_pulse(heights_window, self.safe_gain(), self.peak)
        return self._start_budget(heights_window) if pulse is None else pulse

    def _start_budget(self, heights_window: np.ndarray) -> Pulse | None:
        s = self.settings
        self._history = [self._history[-1]]
        noisy = self.pointing_error() > s.stall_pointing
        budget = (s.noisy_overcut_budget if noisy else s.overcut_budget) * self.target_volume
        self.budget_pass = BudgetPass(self.x, self.y, self.boundary_floor, self.critical_floor, self.model_beam,
                                      stride=self.stride, budget=budget,
                                      price=s.overcut_price, candidates=s.budget_candidates,
                                      min_removed=s.cleanup_removed, tolerance=s.depth_tolerance)
        return self._budget_pulse(heights_window)

    def _budget_pulse(self, heights_window: np.ndarray) -> Pulse | None:
        pulse = self.budget_pass.next_pulse(heights_window, self.safe_gain(), self.peak)
        self.finished = pulse is None
        return pulse

    def safe_gain(self) -> float:
        """The gain a pulse may deliver: the estimated one times (1 + ``amplitude_safety``)."""
        return self.model.gain * (1.0 + self.settings.amplitude_safety)

    def stalled(self) -> bool:
        r"""The stall rule: the current pass has stopped making progress under pointing error.

        With :math:`R_1, \dots, R_k` the residuals (:meth:`residual`) seen by :meth:`next_pulse` in the
        current pass (plan, clean-up or budget; :math:`R_1` the one it was handed over at) and
        :math:`n` = ``stall_pulses``: stalled when :math:`k > n`, the pointing error (:meth:`pointing_error`)
        exceeds ``stall_pointing`` and :math:`R_k > (1 - \text{stall\_drop}) R_{k-n}` (the residual fell by
        less than the fraction ``stall_drop`` over the last :math:`n` pulses). :meth:`next_pulse` evaluates
        it on arrival, before it learns from the last crater, and hands over to the next pass (or finishes)
        when it holds.
        """
        s, history = self.settings, self._history
        return (len(history) > s.stall_pulses and self.pointing_error() > s.stall_pointing
                and history[-1] > (1.0 - s.stall_drop) * history[-1 - s.stall_pulses])

    def pointing_error(self) -> float:
        """Median distance of the observed craters' centroids from their commanded centres, m (0: none seen)."""
        return float(np.median(self._offsets)) if self._offsets else 0.0

    def idle_center(self) -> np.ndarray:
        """(x, y) of the window node with the most room above its floor (where a no-op pulse goes), m."""
        row, col = np.unravel_index(int(np.argmax(-self.floor)), self.floor.shape)
        return np.array([self.x[col], self.y[row]])


__all__ = ["ResectSettings", "ResectionPlanner", "SCAN_DEPTH"]
