r"""Free-form radial crater profile: a monotone piecewise-cubic depth d(s) on knots in s.

Knots :math:`0 = s_0 < s_1 < \dots < s_K` carry depths :math:`d_0 \ge d_1 \ge \dots \ge d_K = 0`
(the crater ends at the last knot; :math:`d = 0` beyond). Between knots, d is the cubic
Hermite interpolant with the Fritsch-Carlson (PCHIP) slopes :math:`m_k` at interior knots
(0 where the neighbouring secants differ in sign or vanish, else their weighted harmonic
mean) and :math:`m_0 = m_K = 0`. The interpolant is monotone and continuously
differentiable; :math:`d'(0) = 0` makes it smooth across the beam axis, so that

.. math::

    d'(s^2) = \frac{d'(s)}{2s}, \qquad d'(s^2)\big|_{s=0} = \frac{d''(0)}{2}
    = \frac{3(d_1 - d_0)}{s_1^2} - \frac{m_1}{s_1},

is finite everywhere and the planner's gradient exists. The plane integral
:math:`2\pi\int_0^{s_K} d(s)\, s\, ds` is exact (3-point Gauss-Legendre per interval).
Metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lasersim.beam_profile import BeamProfile, take_parameters
from lasersim.errors import ParameterError
from lasersim.units import M_PER_MM, MM_PER_M
from lasersim.validation import as_array, as_positive

_GAUSS_NODES, _GAUSS_WEIGHTS = np.polynomial.legendre.leggauss(3)
_SUPPORT_SAMPLES = 513
"""Samples of the bracketing interval in :meth:`RadialBeam.support_radius` (conservative by h / 512)."""


def pchip_slopes(knots: np.ndarray, depths: np.ndarray) -> np.ndarray:
    """Return the Fritsch-Carlson slopes dd/ds at the knots (K + 1,), with 0 at both ends."""
    h = np.diff(knots)
    secant = np.diff(depths) / h
    slopes = np.zeros_like(depths)
    left, right = secant[:-1], secant[1:]
    w1, w2 = 2.0 * h[1:] + h[:-1], h[1:] + 2.0 * h[:-1]
    same = left * right > 0.0
    harmonic = (w1 + w2) / (w1 / np.where(same, left, 1.0) + w2 / np.where(same, right, 1.0))
    slopes[1:-1] = np.where(same, harmonic, 0.0)
    return slopes


def _interval(knots: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return each s's interval k, its width h and the local coordinate t in [0, 1] (s clipped to the last knot)."""
    s = np.minimum(s, knots[-1])
    k = np.clip(np.searchsorted(knots, s, side="right") - 1, 0, len(knots) - 2)
    h = knots[k + 1] - knots[k]
    return k, h, (s - knots[k]) / h


def hermite_depth(knots: np.ndarray, depths: np.ndarray, slopes: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Return the cubic Hermite interpolant of (knots, depths) with knot slopes ``slopes`` at ``s`` (N,), 0 beyond."""
    k, h, t = _interval(knots, s)
    y0, y1, m0, m1 = depths[k], depths[k + 1], slopes[k], slopes[k + 1]
    u = 1.0 - t
    return (1.0 + 2.0 * t) * u * u * y0 + t * t * (3.0 - 2.0 * t) * y1 + t * u * h * (u * m0 - t * m1)


@dataclass(frozen=True, eq=False)
class RadialBeam(BeamProfile):
    """Monotone radial profile: ``knots`` s_k (m, from 0, increasing) and ``depths`` d_k (m, non-increasing to 0)."""

    knots: np.ndarray
    depths: np.ndarray

    def __post_init__(self) -> None:
        knots = as_array(self.knots, "knots", (None,)).copy()
        depths = as_array(self.depths, "depths", (None,)).copy()
        if len(knots) < 2 or len(depths) != len(knots):
            raise ParameterError(f"need at least 2 knots and one depth per knot, got {len(knots)} and {len(depths)}")
        if knots[0] != 0.0 or not (np.diff(knots) > 0.0).all():
            raise ParameterError("knots must start at 0 and increase strictly")
        if not (np.diff(depths) <= 0.0).all():
            raise ParameterError("depths must be non-increasing away from the axis (a monotone profile)")
        if depths[-1] != 0.0 or not depths[0] > 0.0:
            raise ParameterError(f"depths must start > 0 and end at 0, got {depths[0]} ... {depths[-1]}")
        for name, array in (("knots", knots), ("depths", depths)):
            array.setflags(write=False)
            object.__setattr__(self, name, array)
        slopes = pchip_slopes(knots, depths)
        slopes.setflags(write=False)
        object.__setattr__(self, "_slopes", slopes)

    @property
    def amplitude(self) -> float:
        """Peak depth d_0, metres."""
        return float(self.depths[0])

    def _evaluate(self, s: np.ndarray) -> np.ndarray:
        """Return d(s) (N,)."""
        return hermite_depth(self.knots, self.depths, self._slopes, s)

    def _derivative(self, s: np.ndarray) -> np.ndarray:
        """Return dd/ds (N,) (0 beyond the last knot)."""
        k, h, t = _interval(self.knots, s)
        y0, y1, m0, m1 = self.depths[k], self.depths[k + 1], self._slopes[k], self._slopes[k + 1]
        return 6.0 * t * (t - 1.0) * (y0 - y1) / h + (3.0 * t - 1.0) * (t - 1.0) * m0 + t * (3.0 * t - 2.0) * m1

    def radial_depth(self, s_sq: np.ndarray) -> np.ndarray:
        """Return d(s) at s = sqrt(s_sq), (N,)."""
        return self._evaluate(np.sqrt(s_sq))

    def radial_slope(self, s_sq: np.ndarray) -> np.ndarray:
        """Return dd/d(s^2) = d'(s) / (2 s), and d''(0) / 2 on the axis, (N,)."""
        s = np.sqrt(s_sq)
        h = self.knots[1]
        on_axis = 3.0 * (self.depths[1] - self.depths[0]) / h**2 - self._slopes[1] / h
        return np.divide(self._derivative(s), 2.0 * s, out=np.full_like(s, on_axis), where=s > 0.0)

    def support_radius(self, depth: float) -> float:
        """Return the radius beyond which d < ``depth``; 0 when ``depth`` > d_0 (conservative by < h / 512)."""
        depth = as_positive(depth, "depth")
        if depth > self.amplitude:
            return 0.0
        k = int(np.argmax(self.depths < depth))  # first knot below depth (the last knot is 0)
        s = np.linspace(self.knots[k - 1], self.knots[k], _SUPPORT_SAMPLES) if k > 0 else self.knots[:1]
        return float(s[min(int(np.argmax(self._evaluate(s) < depth)), len(s) - 1)])

    def with_amplitude(self, amplitude: float) -> RadialBeam:
        """Return the profile with every depth scaled by ``amplitude`` / d_0."""
        return RadialBeam(self.knots, self.depths * (as_positive(amplitude, "amplitude") / self.amplitude))

    def plane_integral(self) -> float:
        """Return 2 pi int d(s) s ds, m^3 (exact for the piecewise cubic)."""
        low, h = self.knots[:-1], np.diff(self.knots)
        s = low[:, None] + 0.5 * h[:, None] * (1.0 + _GAUSS_NODES)
        values = self._evaluate(s.ravel()).reshape(s.shape) * s
        return float(2.0 * math.pi * (0.5 * h * (values @ _GAUSS_WEIGHTS)).sum())

    def parameters_mm(self) -> dict[str, list[float]]:
        """Return ``knots_mm`` and ``depths_mm``."""
        return {"knots_mm": (self.knots * MM_PER_M).tolist(), "depths_mm": (self.depths * MM_PER_M).tolist()}

    @classmethod
    def from_parameters_mm(cls, parameters: dict) -> RadialBeam:
        """Build from ``knots_mm`` and ``depths_mm`` (lists)."""
        knots, depths = take_parameters(cls.__name__, parameters, ("knots_mm", "depths_mm"))
        return cls(as_array(knots, "knots_mm", (None,)) * M_PER_MM, as_array(depths, "depths_mm", (None,)) * M_PER_MM)
