r"""Super-Gaussian crater profile: :math:`d(s) = L \exp\!\big(-(s^2 / (2\sigma^2))^p\big)`.

The flat-bottomed (p > 1) or sharp-tipped (p < 1) generalisation of the paper's Gaussian
(p = 1), as fitted to real craters by the RATS work (arXiv 2511.17777). With
:math:`u = s^2 / (2\sigma^2)`:

.. math::

    d'(s^2) = -\frac{p\, u^{p-1}}{2\sigma^2}\, d, \qquad
    s_{max}(\delta) = \sigma \sqrt{2}\, \ln(L/\delta)^{1/(2p)}, \qquad
    \int d\, dA = 2\pi\sigma^2 L\, \Gamma(1 + 1/p).

For p < 1 the slope is unbounded at the axis (a cusp); :meth:`SuperGaussianBeam.radial_slope`
returns 0 exactly on it, which leaves the Jacobian exact there (the point's offset is along
the beam) for p >= 1/2; below 1/2 the gradient grows without bound near the axis. Metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from lasersim.beam_profile import BeamProfile, take_parameters
from lasersim.errors import ParameterError
from lasersim.units import M_PER_MM, MM_PER_M
from lasersim.validation import as_positive

SHAPE_EXPONENT_RANGE = (0.05, 20.0)
"""Supported shape exponents p: below 0.05 the plane integral overflows, above 20 the profile is a step."""


@dataclass(frozen=True)
class SuperGaussianBeam(BeamProfile):
    """Super-Gaussian profile: peak depth ``amplitude`` (m), width ``sigma`` (m), shape exponent ``shape_exponent``."""

    amplitude: float
    sigma: float
    shape_exponent: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", as_positive(self.amplitude, "amplitude"))
        object.__setattr__(self, "sigma", as_positive(self.sigma, "sigma"))
        p = as_positive(self.shape_exponent, "shape_exponent")
        low, high = SHAPE_EXPONENT_RANGE
        if not low <= p <= high:
            raise ParameterError(f"shape_exponent must lie in [{low}, {high}], got {p}")
        object.__setattr__(self, "shape_exponent", p)

    def _scaled(self, s_sq: np.ndarray) -> np.ndarray:
        """Return u = s^2 / (2 sigma^2)."""
        return s_sq * (0.5 / self.sigma**2)

    def _power_below(self, u: np.ndarray) -> np.ndarray:
        """Return u^(p-1), 0 on the axis for p < 1."""
        p = self.shape_exponent
        if p >= 1.0:
            return np.power(u, p - 1.0)
        return np.power(u, p - 1.0, out=np.zeros_like(u), where=u > 0.0)

    def radial_depth(self, s_sq: np.ndarray) -> np.ndarray:
        """Return d = L exp(-u^p), (N,)."""
        depth = np.power(self._scaled(s_sq), self.shape_exponent)
        np.negative(depth, out=depth)
        np.exp(depth, out=depth)
        depth *= self.amplitude
        return depth

    def radial_slope(self, s_sq: np.ndarray) -> np.ndarray:
        """Return dd/d(s^2) = -p u^(p-1) d / (2 sigma^2), (N,)."""
        return self.gradient_factor(s_sq, self.radial_depth(s_sq), np.full_like(s_sq, -0.5))

    def gradient_factor(self, s_sq: np.ndarray, depth: np.ndarray, along: np.ndarray) -> np.ndarray:
        """Return p u^(p-1) d (r.v) / sigma^2 from the depth already computed."""
        return depth * self.shape_exponent * self._power_below(self._scaled(s_sq)) * along / self.sigma**2

    def support_radius(self, depth: float) -> float:
        """Return sigma sqrt(2 ln(L / depth)^(1/p)); 0 when ``depth`` >= L."""
        depth = as_positive(depth, "depth")
        if depth >= self.amplitude:
            return 0.0
        return self.sigma * math.sqrt(2.0 * math.log(self.amplitude / depth) ** (1.0 / self.shape_exponent))

    def with_amplitude(self, amplitude: float) -> SuperGaussianBeam:
        """Return the profile with peak depth ``amplitude`` (m), same sigma and p."""
        return replace(self, amplitude=amplitude)

    def plane_integral(self) -> float:
        """Return 2 pi sigma^2 L Gamma(1 + 1/p), m^3."""
        return 2.0 * math.pi * self.sigma**2 * self.amplitude * math.gamma(1.0 + 1.0 / self.shape_exponent)

    def parameters_mm(self) -> dict[str, float]:
        """Return ``amplitude_mm``, ``sigma_mm`` and ``shape_exponent``."""
        return {
            "amplitude_mm": self.amplitude * MM_PER_M,
            "sigma_mm": self.sigma * MM_PER_M,
            "shape_exponent": self.shape_exponent,
        }

    @classmethod
    def from_parameters_mm(cls, parameters: dict) -> SuperGaussianBeam:
        """Build from ``amplitude_mm``, ``sigma_mm`` and ``shape_exponent``."""
        amplitude, sigma, p = take_parameters(cls.__name__, parameters, ("amplitude_mm", "sigma_mm", "shape_exponent"))
        return cls(as_positive(amplitude, "amplitude_mm") * M_PER_MM, as_positive(sigma, "sigma_mm") * M_PER_MM, p)
