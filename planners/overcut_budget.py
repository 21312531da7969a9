r"""The budget pass: perpendicular pulses that spend an over-cut budget where it buys the most residual.

The plan and the clean-up pass keep every crater's core above the floor, so a lesion as narrow
as the crater's core (or a wedge at a wall) keeps target that no such pulse reaches. This pass
trades: each perpendicular pulse of amplitude :math:`a` at lattice node :math:`c` lowers the
column :math:`x` by :math:`g\,a\,k(x - c)` (:func:`~lasersim.planners.deconvolution.crater_kernel`,
the model's gain :math:`g`; pulses superpose), so on the observed surface :math:`h` with the
boundary floor :math:`F` (the residual :math:`R = (h - F)_+`, 0 outside the footprint) it
removes and over-cuts

.. math::

    \text{removed} = \sum_x \min(g a k, R), \qquad \text{over} = \sum_x (g a k - R)_+

(times the cell area). Each step tries the ``candidates`` nodes with the most residual under
the crater (:math:`\sum_x k(x - c) R(x)`, one FFT correlation on the lattice) at the amplitudes
:data:`LEVELS` of the peak, and fires the one with the largest
:math:`\text{removed} - \lambda\,\text{over}` (``price`` :math:`\lambda`) among those whose over-cut
fits in what is left of the budget (the over-cut observed so far, :math:`\sum_x (F - h)_+`, counts
against it) and that keep every column above a critical structure's floor
(:math:`g a k \le (h - F_c + \tau)_+`, all columns: no core exemption). None worth ``min_removed``:
the pass is finished.
"""

from __future__ import annotations

import numpy as np

from lasersim.errors import ParameterError
from lasersim.planners.deconvolution import CraterDeconvolution, crater_kernel
from lasersim.planners.tilt_pass import Pulse
from lasersim.rotation import PERPENDICULAR

LEVELS = np.geomspace(5e-3, 1.0, 24)
"""Amplitudes tried per node, as fractions of the peak."""


class BudgetPass:
    """The budget pass of the module docstring on one window.

    Args:
        x, y: The window's axes, m.
        floor: (ny, nx) boundary floor F (the pristine surface outside the footprint), m.
        critical_floor: (ny, nx) floor of the critical structures (-inf where none), m.
        beam: The planning profile (the model's width).
        stride: Candidate nodes on every this-many window nodes.
        budget: Over-cut volume the episode may spend in all, m^3.
        price: lambda, residual volume an over-cut volume is worth, >= 0.
        candidates: Nodes tried per pulse.
        min_removed: Smallest residual volume a pulse must remove, m^3.
        tolerance: tau of the critical check, m.

    Raises:
        ParameterError: budget or price < 0, candidates < 1.
    """

    def __init__(self, x, y, floor, critical_floor, beam, *, stride: int, budget: float, price: float,
                 candidates: int, min_removed: float, tolerance: float) -> None:
        if not (budget >= 0.0 and price >= 0.0) or candidates < 1:
            raise ParameterError(f"need budget >= 0, price >= 0 and candidates >= 1, got {budget}, {price}, "
                                 f"{candidates}")
        self.x, self.y = np.asarray(x), np.asarray(y)
        self.floor, self.critical_floor = np.asarray(floor), np.asarray(critical_floor)
        self.cell = float((self.x[1] - self.x[0]) * (self.y[1] - self.y[0]))
        self.stride, self.budget, self.price = int(stride), float(budget), float(price)
        self.candidates, self.min_removed, self.tolerance = int(candidates), float(min_removed), float(tolerance)
        self.peak = float(beam.radial_depth(np.zeros(1))[0])
        self.kernel = crater_kernel(beam, float(self.x[1] - self.x[0]))
        self._m = self.kernel.shape[0] // 2
        lattice_kernel = self.kernel[self._m % self.stride:: self.stride, self._m % self.stride:: self.stride]
        shape = self.floor[:: self.stride, :: self.stride].shape
        self._score = CraterDeconvolution(lattice_kernel, shape)

    def overcut(self, heights) -> float:
        """Over-cut so far, the volume of the window below the floor, m^3."""
        return self.cell * float(np.sum(np.maximum(self.floor - heights, 0.0)))

    def next_pulse(self, heights, gain: float, upper: float) -> Pulse | None:
        """The best pulse on the window ``heights`` (module docstring), or None: finished."""
        heights = np.asarray(heights, dtype=np.float64)
        left = self.budget - self.overcut(heights)
        residual = np.maximum(heights - self.floor, 0.0)
        if not left > 0.0 or not residual.max() > 0.0:
            return None
        room = np.maximum(heights - self.critical_floor + self.tolerance, 0.0)
        score = self._score.correlate(residual[:: self.stride, :: self.stride])
        order = np.argsort(-score, axis=None, kind="stable")[: self.candidates]
        cuts = gain * upper * LEVELS[:, None, None] * self.kernel  # (levels, 2m+1, 2m+1)
        m, (ny, nx) = self._m, heights.shape
        best, best_value = None, self.min_removed
        for flat in order:
            i, j = np.unravel_index(flat, score.shape)
            row, col = i * self.stride, j * self.stride
            r0, r1, c0, c1 = max(row - m, 0), min(row + m + 1, ny), max(col - m, 0), min(col + m + 1, nx)
            cut = cuts[:, r0 - row + m: r1 - row + m, c0 - col + m: c1 - col + m]
            local = residual[r0:r1, c0:c1]
            removed = self.cell * np.minimum(cut, local).sum(axis=(1, 2))
            over = self.cell * np.maximum(cut - local, 0.0).sum(axis=(1, 2))
            ok = (over <= left) & np.all(cut <= room[r0:r1, c0:c1], axis=(1, 2))
            value = np.where(ok, removed - self.price * over, -np.inf)
            level = int(np.argmax(value))
            if value[level] > best_value and removed[level] > self.min_removed:
                best_value = float(value[level])
                best = Pulse(np.array([self.x[col], self.y[row]]), float(upper * LEVELS[level]), PERPENDICULAR)
        return best


__all__ = ["BudgetPass", "LEVELS"]
