r"""Where and how deep: non-negative deconvolution of the wanted cut by the perpendicular crater.

Perpendicular pulses superpose on a heightfield: a pulse of amplitude :math:`a_k` at centre
:math:`c_k` lowers every column :math:`x` by :math:`a_k\,k(x - c_k)`, with
:math:`k(x) = d(|x|^2) / L` the profile's depth per unit amplitude (:math:`L` its peak,
:math:`k(0) = 1`), so a plan's cut is the convolution :math:`C = k * a` of the amplitude map
:math:`a` on a lattice of centres. Given the wanted cut :math:`A \ge 0` (the remaining target
down to the floor the cavity must keep) the plan minimises

.. math::

    f(a) = \tfrac12 \sum_x \left[(A - C)_+^2 + w\,(C - A)_+^2\right],
    \qquad 0 \le a \le a_{max},\ a = 0 \text{ off the allowed centres},

residual plus :math:`w` times over-cut squared, by accelerated projected gradient (FISTA with
gradient restart): :math:`\nabla f = k \star r`, :math:`r = u\,(C - A)`, :math:`u = w` where
over-cut, 1 elsewhere; step :math:`1 / (w \max|\hat k|^2)` (the Lipschitz bound of
:math:`\nabla f`). Convolutions are zero-padded FFTs (linear, not circular), on the lattice
itself (the wanted cut is sampled at the lattice's nodes), in single precision (amplitudes of
0.01-1 mm to 1e-7 relative: far below a micrometre).
"""

from __future__ import annotations

import numpy as np
from scipy import fft

from lasersim.errors import ParameterError
from lasersim.validation import as_array


def crater_kernel(beam, pitch: float) -> np.ndarray:
    """The perpendicular crater per unit amplitude on a square lattice of ``pitch`` (m): (2m+1, 2m+1), peak 1.

    m covers the profile's support down to 1e-6 of its peak; :math:`k(x) = d(|x|^2)/d(0)`.
    """
    if not pitch > 0.0:
        raise ParameterError(f"pitch must be > 0, got {pitch}")
    peak = float(beam.radial_depth(np.zeros(1))[0])
    m = int(np.ceil(beam.support_radius(1e-6 * peak) / pitch))
    offsets = np.arange(-m, m + 1) * pitch
    s_sq = offsets[None, :] ** 2 + offsets[:, None] ** 2
    return beam.radial_depth(s_sq) / peak


class CraterDeconvolution:
    """The plan's convolution operator and its projected-gradient solver on one lattice (module docstring).

    Args:
        kernel: (2m+1, 2m+1) crater per unit amplitude on the lattice (:func:`crater_kernel`).
        shape: (ny, nx) of the lattice the amplitudes and the wanted cut live on.
        overcut_weight: w of the objective, >= 1.
        allowed: (ny, nx) bool, the nodes that may hold a pulse (None: all); the step is
            1 / (w ||K M||^2) for this mask M.

    Raises:
        ParameterError: a kernel that is not odd-square, or w < 1.
    """

    def __init__(self, kernel, shape: tuple[int, int], overcut_weight: float = 20.0, allowed=None) -> None:
        kernel = np.asarray(kernel, dtype=np.float64)
        if kernel.ndim != 2 or kernel.shape[0] != kernel.shape[1] or kernel.shape[0] % 2 == 0:
            raise ParameterError(f"kernel must be (2m+1, 2m+1), got {kernel.shape}")
        if not overcut_weight >= 1.0:
            raise ParameterError(f"overcut_weight must be >= 1, got {overcut_weight}")
        self.kernel, self.shape, self.overcut_weight = kernel, (int(shape[0]), int(shape[1])), float(overcut_weight)
        self._m = kernel.shape[0] // 2
        self._fft_shape = tuple(fft.next_fast_len(n + 2 * self._m, real=True) for n in self.shape)
        self._k_hat = fft.rfft2(kernel.astype(np.float32), self._fft_shape)
        self.mask = np.ones(self.shape, bool) if allowed is None else np.asarray(allowed, bool).reshape(self.shape)
        self.step = 1.0 / (self.overcut_weight * self._norm_squared())
        """Gradient step, 1/Lipschitz."""

    def _norm_squared(self, iterations: int = 30) -> float:
        r""":math:`\|K M\|^2` (M: the centre mask) by power iteration, 5 % above (a safe Lipschitz bound)."""
        bound = float(np.abs(self._k_hat).max()) ** 2
        if self.mask.all():
            return bound
        a = self.mask.astype(np.float64)
        value = 0.0
        for _ in range(iterations):
            a = self.correlate(self.convolve(a)) * self.mask
            value = float(np.linalg.norm(a))
            if value == 0.0:
                return bound
            a /= value
        return min(1.05 * value, bound)

    def convolve(self, amplitudes: np.ndarray) -> np.ndarray:
        """The plan's cut :math:`k * a` on the lattice, (ny, nx), same units as ``amplitudes``."""
        full = fft.irfft2(fft.rfft2(np.asarray(amplitudes, np.float32), self._fft_shape) * self._k_hat, self._fft_shape)
        m = self._m
        return full[m: m + self.shape[0], m: m + self.shape[1]]

    def correlate(self, residual: np.ndarray) -> np.ndarray:
        """The adjoint :math:`k \\star r` (the kernel is symmetric: equal to :meth:`convolve`)."""
        return self.convolve(residual)

    def objective(self, amplitudes: np.ndarray, wanted: np.ndarray) -> float:
        """f(a) of the module docstring, m^2."""
        gap = self.convolve(amplitudes) - wanted
        return 0.5 * float(np.sum(np.where(gap > 0.0, self.overcut_weight, 1.0) * gap**2))

    def solve(self, wanted, *, start=None, upper: float = np.inf, iterations: int = 1500) -> np.ndarray:
        """Minimise f over the box by FISTA with gradient restart; return the amplitudes (ny, nx).

        Args:
            wanted: (ny, nx) wanted cut A >= 0 on the lattice, m.
            start: (ny, nx) warm start (None: zeros); projected first.
            upper: a_max, m.
            iterations: gradient steps, >= 0.

        Raises:
            ShapeError, NonFiniteError: bad arrays.
        """
        wanted = as_array(wanted, "wanted", self.shape)
        mask = self.mask
        a = np.zeros(self.shape) if start is None else np.clip(as_array(start, "start", self.shape), 0.0, upper) * mask
        y, t, w, step = a.copy(), 1.0, self.overcut_weight, self.step
        for _ in range(int(iterations)):
            gap = self.convolve(y) - wanted
            gradient = self.correlate(np.where(gap > 0.0, w * gap, gap))
            new = np.clip(y - step * gradient, 0.0, upper) * mask
            if np.sum(gradient * (new - a)) > 0.0:  # restart: the momentum points uphill
                t, y = 1.0, a.copy()
                continue
            t_new = 0.5 * (1.0 + np.sqrt(1.0 + 4.0 * t * t))
            y = new + ((t - 1.0) / t_new) * (new - a)
            a, t = new, t_new
        return a


__all__ = ["CraterDeconvolution", "crater_kernel"]
