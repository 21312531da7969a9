r"""The paper's Gaussian crater profile (eq. 2): :math:`d(s) = L_G \exp(-s^2 / (2\sigma_G^2))`.

.. math::

    d'(s^2) = -\frac{d}{2\sigma_G^2}, \qquad
    \frac{\partial d_i}{\partial v} = \frac{d_i\,(r_i \cdot v)}{\sigma_G^2}\, r_i, \qquad
    s_{max}(\delta) = \sigma_G \sqrt{2 \ln(L_G/\delta)}, \qquad
    \int d\, dA = 2\pi\sigma_G^2 L_G.

The kinematic model (ablate, Jacobian, VJP) is :class:`~lasersim.beam_profile.BeamProfile`'s.
Metres throughout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from lasersim.beam_profile import BeamProfile, axis_distance, heron_axis_distance, take_parameters
from lasersim.units import M_PER_MM, MM_PER_M
from lasersim.validation import as_positive

__all__ = ["GaussianBeam", "axis_distance", "heron_axis_distance"]


@dataclass(frozen=True)
class GaussianBeam(BeamProfile):
    """Gaussian ablation profile: peak depth ``amplitude`` (L_G) and width ``sigma`` (sigma_G), metres."""

    amplitude: float
    sigma: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", as_positive(self.amplitude, "amplitude"))
        object.__setattr__(self, "sigma", as_positive(self.sigma, "sigma"))

    def radial_depth(self, s_sq: np.ndarray) -> np.ndarray:
        """Return d = L_G exp(-s^2 / (2 sigma_G^2)), (N,)."""
        return self.depth_into(s_sq, np.empty_like(s_sq))

    def depth_into(self, s_sq: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Write L_G exp(-s^2 / (2 sigma_G^2)) into ``out`` without a temporary."""
        np.multiply(s_sq, -0.5 / self.sigma**2, out=out)
        np.exp(out, out=out)
        out *= self.amplitude
        return out

    def radial_slope(self, s_sq: np.ndarray) -> np.ndarray:
        """Return dd/d(s^2) = -d / (2 sigma_G^2), (N,)."""
        return self.radial_depth(s_sq) * (-0.5 / self.sigma**2)

    def gradient_factor(self, s_sq: np.ndarray, depth: np.ndarray, along: np.ndarray) -> np.ndarray:
        """Return d (r.v) / sigma_G^2 from the depth already computed (no second exponential)."""
        return depth * along / self.sigma**2

    def support_radius(self, depth: float) -> float:
        """Return sigma_G sqrt(2 ln(L_G / depth)); 0 when ``depth`` >= L_G."""
        depth = as_positive(depth, "depth")
        if depth >= self.amplitude:
            return 0.0
        return self.sigma * math.sqrt(2.0 * float(np.log(self.amplitude / depth)))  # numpy's log; sqrt is exact

    def with_amplitude(self, amplitude: float) -> GaussianBeam:
        """Return the beam with peak depth ``amplitude`` (m) and the same sigma.

        A :class:`GaussianBeam` itself (once a pulse) is built without ``dataclasses.replace``: its fields set as its
        ``__post_init__`` sets them, the checked sigma kept.
        """
        if type(self) is not GaussianBeam:
            return replace(self, amplitude=amplitude)
        beam = object.__new__(GaussianBeam)
        object.__setattr__(beam, "amplitude", as_positive(amplitude, "amplitude"))
        object.__setattr__(beam, "sigma", self.sigma)
        return beam

    def with_width_scale(self, factor: float) -> GaussianBeam:
        """Return the beam with width ``factor`` x sigma_G (> 0) and the same peak depth."""
        return replace(self, sigma=self.sigma * as_positive(factor, "factor"))

    def plane_integral(self) -> float:
        """Return 2 pi sigma_G^2 L_G, m^3."""
        return 2.0 * math.pi * self.sigma**2 * self.amplitude

    def parameters_mm(self) -> dict[str, float]:
        """Return ``amplitude_mm`` and ``sigma_mm``."""
        return {"amplitude_mm": self.amplitude * MM_PER_M, "sigma_mm": self.sigma * MM_PER_M}

    @classmethod
    def from_parameters_mm(cls, parameters: dict) -> GaussianBeam:
        """Build from ``amplitude_mm`` and ``sigma_mm``."""
        amplitude, sigma = take_parameters(cls.__name__, parameters, ("amplitude_mm", "sigma_mm"))
        return cls(as_positive(amplitude, "amplitude_mm") * M_PER_MM, as_positive(sigma, "sigma_mm") * M_PER_MM)
