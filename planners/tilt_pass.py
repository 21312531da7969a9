r"""The clean-up pass: tilted (and perpendicular) pulses at the residual the perpendicular plan leaves.

Perpendicular Gaussian craters superpose into smooth cuts: next to a steep wall of the
boundary they leave a wedge of target (the cut cannot drop by the wall's height within a
crater's width without cutting the wall). A beam tilted by :math:`\theta` towards the wall
carves the crater along its axis :math:`v` (:meth:`lasersim.tissue.TissueState.carve`, the
crater model with shadowing): a surface point at distance :math:`s` from the axis moves by
:math:`d(s)\,v`, so the crater's flank on the side ``v`` leans to is steepened by the shear
:math:`\tan\theta` and reaches into the wedge.

Each step (:meth:`TiltPass.next_pulse`), on the observed surface :math:`h` and the floor
:math:`F`: the lattice nodes with the most residual :math:`(h - F)_+` (at least ``min_residual``) are tried
in that order until ``candidates`` of them have a useful pulse (a node without one is not tried
again: the surface only goes down), each perpendicular and tilted by ``tilt`` towards
the floor's uphill direction :math:`\nabla F / |\nabla F|` (the wall). An option must reach its
centre first (:func:`~lasersim.planners.line_of_sight.line_of_sight_clear`); its amplitude is
the largest whose predicted cavity (the nominal crater, times the gain :math:`g`, carved on
:math:`h`) cuts every column of its core (where the full-amplitude cut :math:`C_1` is at least
:math:`\eta \max C_1`) by at most :math:`(h - F + \tau)_+ + \epsilon` (the safe
amplitude's rule): :math:`C_1` gives the linear estimate
:math:`a = a_{max} \min_x \text{allowed}/C_1`, checked by carving and shrunk by
:data:`SHRINK` until safe. The option removing the most residual volume is fired; none
removing ``min_removed``: the pass is finished.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from lasersim.planners.line_of_sight import line_of_sight_clear
from lasersim.planners.safe_amplitude import NEGLIGIBLE_DEPTH
from lasersim.tissue import TargetEverywhere, TissueState

SHRINK = 0.7
"""Factor an unsafe amplitude estimate is multiplied by before it is carved again."""
SHRINK_STEPS = 6
"""Carvings per option after the linear estimate before it is given up."""


class Pulse(NamedTuple):
    """A planned pulse: centre (x, y) m, commanded amplitude m, beam direction (3,) (unit, v_z < 0)."""

    center: np.ndarray
    amplitude: float
    direction: np.ndarray


def tilted_direction(uphill, tilt: float) -> np.ndarray:
    r"""The unit beam direction tilted by ``tilt`` rad towards the horizontal ``uphill`` (2,): :math:`(\sin\theta\,u, -\cos\theta)`."""
    u = np.asarray(uphill, dtype=np.float64)
    return np.array([np.sin(tilt) * u[0], np.sin(tilt) * u[1], -np.cos(tilt)])


def carve_window(heights, x, y, beam, center, amplitude: float, direction) -> np.ndarray:
    """``heights`` (ny, nx) after one pulse of ``beam`` at surface point (x, y) ``center``, m (the crater model)."""
    return _carved(TissueState(x, y, heights, TargetEverywhere()), beam, center, amplitude, direction)


def _carved(state: TissueState, beam, center, amplitude: float, direction) -> np.ndarray:
    """:func:`carve_window` on the planning copy ``state`` of the heights (its carve is pure: one copy serves many)."""
    xy = np.asarray(center, dtype=np.float64)
    point = np.array([xy[0], xy[1], float(state.height_at(xy))])
    (rows, cols), new = state.carve(point, direction, beam.with_amplitude(amplitude))
    out = np.array(state.heights, dtype=np.float64)
    if new.size:
        out[rows, cols] = new
    return out


class TiltPass:
    """The clean-up pass of the module docstring on one window.

    Args:
        x, y: The window's axes, m.
        floor: (ny, nx) floor F, m.
        footprint: (ny, nx) bool, the columns whose residual counts.
        beam: The nominal profile.
        stride: Candidate nodes on every this-many window nodes.
        tilt: theta, rad.
        candidates: Nodes tried per pulse.
        min_residual: Smallest residual at a candidate node, m.
        min_removed: Smallest residual volume a pulse must remove, m^3.
        tolerance: tau, m.
        core: eta: only the columns the full-amplitude pulse cuts by at least eta of its deepest cut are
            checked (the tails never vanish).
    """

    def __init__(self, x, y, floor, footprint, beam, *, stride: int, tilt: float, candidates: int,
                 min_residual: float, min_removed: float, tolerance: float, core: float) -> None:
        self.x, self.y, self.floor, self.beam = np.asarray(x), np.asarray(y), np.asarray(floor), beam
        self.footprint = np.asarray(footprint, bool)
        self.stride, self.tilt, self.candidates = int(stride), float(tilt), int(candidates)
        self.min_residual, self.min_removed, self.tolerance, self.core = min_residual, min_removed, tolerance, core
        self.cell = float((self.x[1] - self.x[0]) * (self.y[1] - self.y[0]))
        grad_y, grad_x = np.gradient(self.floor, self.y, self.x)
        norm = np.hypot(grad_x, grad_y)
        self.uphill = np.where(norm > 0.0, np.stack((grad_x, grad_y)) / np.maximum(norm, 1e-300), 0.0)
        self.steep = norm > 0.2
        self.blocked = np.zeros(self.floor.shape, bool)

    def _options(self, row: int, col: int):
        yield np.array([0.0, 0.0, -1.0])
        if self.tilt != 0.0 and self.steep[row, col]:
            yield tilted_direction(self.uphill[:, row, col], self.tilt)

    def _safe(self, state: TissueState, allowed, center, direction, gain: float, upper: float):
        """(amplitude, new heights) of the largest safe pulse found on the planning copy ``state``, or None
        (``allowed``: the depth each column may lose, m)."""
        heights = state.heights
        full = heights - _carved(state, self.beam, center, gain * upper, direction)
        if not full.max() > NEGLIGIBLE_DEPTH:
            return None
        core = full >= self.core * full.max()
        amplitude = upper * min(1.0, float(np.min(allowed[core] / full[core])))
        for _ in range(SHRINK_STEPS):
            if amplitude < 1e-3 * upper:
                return None
            new = _carved(state, self.beam, center, gain * amplitude, direction)
            if np.all((heights - new <= allowed)[core]):
                return amplitude, new
            amplitude *= SHRINK
        return None

    def next_pulse(self, heights, gain: float, upper: float) -> Pulse | None:
        """The best pulse on the window ``heights`` (module docstring), or None: finished."""
        heights = np.asarray(heights, dtype=np.float64)
        residual = np.where(self.footprint & ~self.blocked, np.maximum(heights - self.floor, 0.0), 0.0)
        lattice = residual[:: self.stride, :: self.stride]
        order = np.argsort(-lattice, axis=None, kind="stable")
        best, best_removed, feasible = None, self.min_removed, 0
        state = TissueState(self.x, self.y, heights, TargetEverywhere())  # every trial carves this one copy
        allowed = np.maximum(heights - self.floor + self.tolerance, 0.0) + NEGLIGIBLE_DEPTH
        for flat in order:
            if feasible >= self.candidates:
                break
            i, j = np.unravel_index(flat, lattice.shape)
            if lattice[i, j] < self.min_residual:
                break
            row, col = i * self.stride, j * self.stride
            center = np.array([self.x[col], self.y[row]])
            point = np.array([center[0], center[1], heights[row, col]])
            found = False
            for direction in self._options(row, col):
                if direction[2] > -1.0 and not line_of_sight_clear(heights, self.x, self.y, point, direction):
                    continue
                safe = self._safe(state, allowed, center, direction, gain, upper)
                if safe is None:
                    continue
                removed = self.cell * float(np.sum(np.minimum(heights - safe[1], residual)))
                found |= removed > self.min_removed
                if removed > best_removed:
                    best, best_removed = Pulse(center, safe[0], direction), removed
            if found:
                feasible += 1
            else:
                self.blocked[row, col] = True
        return best


__all__ = ["Pulse", "TiltPass", "carve_window", "tilted_direction"]
