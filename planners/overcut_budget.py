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

(times the cell area). Both are piecewise linear in :math:`a`, with breakpoints
:math:`t_x = R_x / (g k_x)` where a column turns from residual to over-cut, and the value
:math:`\text{removed} - \lambda\,\text{over}` (``price`` :math:`\lambda`) is concave: its slope
:math:`g \sum_{t_x > a} k_x - \lambda g \sum_{t_x < a} k_x` falls through zero at the
:math:`k`-weighted quantile :math:`1 / (1 + \lambda)` of the :math:`t_x`, the best amplitude, found
exactly by sorting. It is then capped by what is left of the budget (the over-cut observed so far,
:math:`\sum_x (F - h)_+`, counts against it; the over-cut's breakpoints give the exact amplitude that
spends it) and by a critical structure's floor on every column,
:math:`a \le \min_x (h - F_c + \tau)_+ / (g k)` (no core exemption), and by :math:`a_{max}`. Each
step tries the ``candidates`` nodes with the most residual under the crater
(:math:`\sum_x k(x - c) R(x)`, one FFT correlation on the lattice) and fires the one of largest value
that removes at least ``min_removed``; none:
the pass is finished.
"""

from __future__ import annotations

import numpy as np

from lasersim.errors import ParameterError
from lasersim.planners.deconvolution import CraterDeconvolution, crater_kernel
from lasersim.planners.tilt_pass import Pulse
from lasersim.rotation import PERPENDICULAR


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
        self.kernel = crater_kernel(beam, float(self.x[1] - self.x[0]))
        self._m = self.kernel.shape[0] // 2
        lattice_kernel = self.kernel[self._m % self.stride:: self.stride, self._m % self.stride:: self.stride]
        shape = self.floor[:: self.stride, :: self.stride].shape
        self._score = CraterDeconvolution(lattice_kernel, shape)

    def overcut(self, heights) -> float:
        """Over-cut so far, the volume of the window below the floor, m^3."""
        return self.cell * float(np.sum(np.maximum(self.floor - heights, 0.0)))

    def _best(self, k: np.ndarray, residual: np.ndarray, left: float, cap: np.ndarray):
        """Per candidate row: (amplitude m, removed m^3, over-cut m^3) of its best pulse (module docstring).

        ``k`` (n, N) depth per commanded amplitude of each candidate's columns (> 0), ``residual`` (n, N) m,
        ``cap`` (n,) the largest amplitude allowed, m.
        """
        t = residual / k
        order = np.argsort(t, axis=1, kind="stable")
        t, k, residual = (np.take_along_axis(a, order, axis=1) for a in (t, k, residual))
        below_k, below_r = np.cumsum(k, axis=1), np.cumsum(residual, axis=1)  # the columns over-cut once a >= t
        rows, total_k = np.arange(len(t)), below_k[:, -1]
        turn = np.minimum(np.argmax(below_k >= (total_k / (1.0 + self.price))[:, None], axis=1), t.shape[1] - 1)
        amplitude = np.maximum(np.minimum(t[rows, turn], cap), 0.0)
        over_t = self.cell * (t * below_k - below_r)  # the over-cut at each breakpoint, non-decreasing
        n = np.maximum(np.argmax(over_t >= left, axis=1), 1) - 1  # where it runs out: (t[n], t[n+1]]
        spent = np.where(over_t[:, -1] >= left, (left / self.cell + below_r[rows, n]) / below_k[rows, n], np.inf)
        amplitude = np.minimum(amplitude, spent)
        n = np.sum(t <= amplitude[:, None], axis=1) - 1  # the columns over-cut at the amplitude: 0..n
        cum_k = np.where(n >= 0, below_k[rows, np.maximum(n, 0)], 0.0)
        cum_r = np.where(n >= 0, below_r[rows, np.maximum(n, 0)], 0.0)
        over = self.cell * np.maximum(amplitude * cum_k - cum_r, 0.0)
        removed = self.cell * (cum_r + amplitude * (total_k - cum_k))
        return amplitude, removed, over

    def next_pulse(self, heights, gain: float, upper: float) -> Pulse | None:
        """The best pulse on the window ``heights`` (module docstring), or None: finished."""
        heights = np.asarray(heights, dtype=np.float64)
        left = self.budget - self.overcut(heights)
        residual = np.maximum(heights - self.floor, 0.0)
        if not left > 0.0 or not residual.max() > 0.0:
            return None
        m = self._m
        room = np.pad(np.maximum(heights - self.critical_floor + self.tolerance, 0.0), m, constant_values=np.inf)
        score = self._score.correlate(residual[:: self.stride, :: self.stride])
        flat = np.argsort(-score, axis=None, kind="stable")[: self.candidates]
        rows, cols = (index * self.stride for index in np.unravel_index(flat, score.shape))
        patch = np.add.outer(rows, np.arange(2 * m + 1))[:, :, None], np.add.outer(cols, np.arange(2 * m + 1))[:, None, :]
        use = self.kernel > 0.0
        k = gain * self.kernel[use]
        cap = np.minimum(upper, np.min(room[patch][:, use] / k, axis=1))
        amplitude, removed, over = self._best(np.broadcast_to(k, (len(flat), k.size)),
                                              np.pad(residual, m)[patch][:, use], left, cap)
        value = np.where(removed > self.min_removed, removed - self.price * over, -np.inf)
        best = int(np.argmax(value))
        if not value[best] > self.min_removed:
            return None
        return Pulse(np.array([self.x[cols[best]], self.y[rows[best]]]), float(amplitude[best]), PERPENDICULAR)


__all__ = ["BudgetPass"]
