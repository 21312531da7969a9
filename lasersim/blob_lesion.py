r"""The ``blob`` lesion and generator: an irregular, multi-lobed footprint over a bumpy boundary.

The footprint is the star-shaped region :math:`\rho < R(\vartheta)` about ``center_xy`` with

.. math::

    R(\vartheta) = R_0 \Big(1 + \sum_k A_k \cos\big((k + 2)\vartheta + \varphi_k\big)\Big),

a random Fourier series of 2, 3, ... lobes (:math:`\sum_k |A_k| < 1`); the boundary depth is

.. math::

    d = D\, (1 - s^2)\, \frac{1 + \sum_i a_i \exp(-|p - c_i|^2 / 2\ell_i^2)}{1 + \sum_i a_i},
    \quad s = \rho / R(\vartheta) < 1,

a paraboloid-like cavity modulated by a smoothed random field: Gaussian bumps of weight
:math:`a_i \ge 0` and length :math:`\ell_i` at :math:`c_i` (offsets from the centre), so
:math:`0.4 D \le \max d \le D` for :math:`\sum a_i \le 1.5`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lasersim.depth_lesion import DepthLesion, as_xy
from lasersim.errors import ParameterError
from lasersim.lesion import register_lesion
from lasersim.lesion_generators import SAMPLE_ACROSS, register_generator, uniform_mm
from lasersim.units import MM_PER_M
from lasersim.validation import as_array

_ANGLES = np.linspace(-np.pi, np.pi, 1441)


def _radius_factor(theta: np.ndarray, amplitudes: np.ndarray, phases: np.ndarray) -> np.ndarray:
    """Return R(theta) / R_0."""
    k = np.arange(len(amplitudes)) + 2.0
    return 1.0 + (amplitudes * np.cos(np.multiply.outer(theta, k) + phases)).sum(axis=-1)


@register_lesion("blob")
@dataclass(frozen=True)
class Blob(DepthLesion):
    """A multi-lobed lesion over a bumpy boundary (lengths in metres, angles in radians).

    Args:
        radius: R_0 > 0, the mean footprint radius.
        depth: D > 0.
        lobe_amplitudes: A_k for 2, 3, ... lobes, sum of |A_k| < 1.
        lobe_phases: phi_k, as many as amplitudes.
        bumps: rows (c_x, c_y, l, a) of the Gaussian bumps, offsets from the centre, l > 0, a >= 0.
        center_xy: centre of the footprint.
    """

    radius: float
    depth: float
    lobe_amplitudes: tuple[float, ...]
    lobe_phases: tuple[float, ...]
    bumps: tuple[tuple[float, float, float, float], ...] = ()
    center_xy: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        amplitudes = as_array(self.lobe_amplitudes, "lobe_amplitudes", (None,))
        phases = as_array(self.lobe_phases, "lobe_phases", (len(amplitudes),))
        bumps = as_array(self.bumps, "bumps", (None, 4)) if len(self.bumps) else np.empty((0, 4))
        if self.radius <= 0.0 or self.depth <= 0.0 or np.abs(amplitudes).sum() >= 1.0:
            raise ParameterError(f"blob needs radius > 0, depth > 0 and sum |lobe_amplitudes| < 1; got {self}")
        if (bumps[:, 2] <= 0.0).any() or (bumps[:, 3] < 0.0).any():
            raise ParameterError(f"blob bumps need length l > 0 and weight a >= 0; got {self.bumps}")
        object.__setattr__(self, "lobe_amplitudes", tuple(amplitudes.tolist()))
        object.__setattr__(self, "lobe_phases", tuple(phases.tolist()))
        object.__setattr__(self, "bumps", tuple(map(tuple, bumps.tolist())))
        object.__setattr__(self, "center_xy", tuple(as_array(self.center_xy, "center_xy", (2,)).tolist()))

    def boundary_depth(self, xy) -> np.ndarray:
        """Return d(x, y) (N,) under tissue-frame ``xy`` (N, 2), metres."""
        offsets = as_xy(xy) - self.center_xy
        theta = np.arctan2(offsets[:, 1], offsets[:, 0])
        s2 = (offsets**2).sum(axis=1) / (self.radius * _radius_factor(theta, *self._lobes())) ** 2
        field = np.ones(len(offsets))
        weights = 1.0
        for cx, cy, length, weight in self.bumps:
            field += weight * np.exp(-((offsets[:, 0] - cx) ** 2 + (offsets[:, 1] - cy) ** 2) / (2.0 * length**2))
            weights += weight
        return self.depth * np.maximum(1.0 - s2, 0.0) * field / weights

    def _lobes(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.lobe_amplitudes), np.array(self.lobe_phases)


@register_generator("blob")
def sample_blob(rng: np.random.Generator) -> dict:
    """Draw a ``blob`` config: 2-5 lobes, 3.5-11.5 mm across, D 0.5-2.9 mm, 2-5 bumps."""
    n_lobes = int(rng.integers(1, 5))
    amplitudes = rng.dirichlet(np.ones(n_lobes)) * rng.uniform(0.15, 0.45)
    phases = rng.uniform(-np.pi, np.pi, n_lobes)
    factor = _radius_factor(_ANGLES, amplitudes, phases)
    extent = max(np.ptp(factor * np.cos(_ANGLES)), np.ptp(factor * np.sin(_ANGLES)))  # across for R_0 = 1
    radius = uniform_mm(rng, *(MM_PER_M * np.array(SAMPLE_ACROSS))) / extent
    n_bumps = int(rng.integers(2, 6))
    bumps = np.column_stack((
        rng.uniform(-0.6, 0.6, (n_bumps, 2)) * radius,
        rng.uniform(0.15, 0.4, n_bumps) * radius,
        rng.dirichlet(np.ones(n_bumps)) * rng.uniform(0.5, 1.5),
    ))
    return {
        "kind": "blob",
        "radius": float(radius),
        "depth": uniform_mm(rng, 0.5, 2.9),
        "lobe_amplitudes": amplitudes.tolist(),
        "lobe_phases": phases.tolist(),
        "bumps": bumps.tolist(),
        "center_xy": uniform_mm(rng, -1.0, 1.0, 2),
    }
