r"""Data-driven Gaussian ablation model of one laser pulse (paper section II.A-C).

For a surface point :math:`q_i`, ablation centre :math:`q_c` and unit incident
vector :math:`v` (pointing from the laser into the tissue), with
:math:`r_i = q_i - q_c`:

.. math::

    s_i^2 = \lVert r_i \times v \rVert^2, \qquad
    d_i = L_G \exp\!\left(-\frac{s_i^2}{2\sigma_G^2}\right), \qquad
    Q_i = q_i + v\, d_i \quad \text{(eqs. 2-4)}.

:math:`s_i` is the distance of :math:`q_i` from the beam axis. The paper computes
it as the altitude of the triangle :math:`(p_c, q_c, q_i)` with Heron's formula
(:func:`heron_axis_distance`); the cross product gives the same number without
the cancellation of :math:`\lVert r\rVert^2 - (r\cdot v)^2` near the axis.

Jacobian (eq. 8, with the paper's slip corrected, DESIGN.md):

.. math::

    \frac{\partial Q_i}{\partial v} = d_i I + v\, g_i^\top,\quad
    g_i = \frac{\partial d_i}{\partial v} = \frac{d_i\,(r_i \cdot v)}{\sigma_G^2}\, r_i,\qquad
    \frac{\partial Q_i}{\partial \theta} = \frac{\partial Q_i}{\partial v}\frac{\partial v}{\partial \theta}.

(:math:`g_i` differentiates :math:`s^2 = \lVert r\rVert^2 - (r\cdot v)^2`; its
component along :math:`v` is irrelevant since :math:`v \cdot \partial v/\partial\theta = 0`.)

All lengths are metres, angles radians. Arrays: ``points`` (N, 3), ``center``
and ``v`` (3,).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from lasersim.rotation import PERPENDICULAR, incident_vector, incident_vector_jacobian
from lasersim.validation import as_array, as_direction, as_points, as_positive, as_vector3


def axis_distance(points, center, v) -> np.ndarray:
    """Return s_i, the distance of each point from the beam axis through ``center`` along ``v``, (N,)."""
    offsets = as_points(points) - as_vector3(center, "center")
    return np.linalg.norm(np.cross(offsets, as_direction(v, "v")), axis=1)


def heron_axis_distance(points, center, v, reference_length: float = 1.0) -> np.ndarray:
    r"""Return s_i the paper's way: altitude of triangle (p_c, q_c, q_i) by Heron's formula, (N,).

    Sides :math:`a = \lVert q_i - q_c\rVert`, :math:`b = \lVert q_i - p_c\rVert`,
    :math:`c = L_{ref}` with :math:`p_c = q_c - v L_{ref}` (eq. 1), area by the
    numerically stable ordering of Heron's formula (Kahan), :math:`s = 2A/c` (eq. 3).
    """
    center = as_vector3(center, "center")
    unit = as_direction(v, "v")
    length = as_positive(reference_length, "reference_length")
    q = as_points(points)
    a = np.linalg.norm(q - center, axis=1)
    b = np.linalg.norm(q - (center - unit * length), axis=1)
    c = np.full_like(a, length)
    x, y, z = np.sort(np.stack((a, b, c)), axis=0)[::-1]  # x >= y >= z
    product = (x + (y + z)) * (z - (x - y)) * (z + (x - y)) * (x + (y - z))
    area = 0.25 * np.sqrt(np.maximum(product, 0.0))
    return 2.0 * area / length


@dataclass(frozen=True)
class GaussianBeam:
    """Gaussian ablation profile: peak depth ``amplitude`` (L_G) and width ``sigma`` (sigma_G), metres."""

    amplitude: float
    sigma: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", as_positive(self.amplitude, "amplitude"))
        object.__setattr__(self, "sigma", as_positive(self.sigma, "sigma"))

    def _offsets_and_depth(self, points, center, unit: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        offsets = as_points(points) - as_vector3(center, "center")
        s_sq = np.einsum("ij,ij->i", c := np.cross(offsets, unit), c)
        return offsets, self.amplitude * np.exp(s_sq * (-0.5 / self.sigma**2))

    def depth(self, points, center, v) -> np.ndarray:
        """Return the depth of cut d_i along the beam (eq. 2), metres, (N,)."""
        return self._offsets_and_depth(points, center, as_direction(v, "v"))[1]

    def ablate(self, points, center, v) -> np.ndarray:
        """Return the points after the pulse, Q_i = q_i + v d_i (eq. 4), (N, 3)."""
        unit = as_direction(v, "v")
        offsets, depth = self._offsets_and_depth(points, center, unit)
        return offsets + as_vector3(center, "center") + depth[:, None] * unit

    def jacobian(self, points, center, theta, v0=PERPENDICULAR) -> np.ndarray:
        """Return dQ_i/dtheta (eq. 8, corrected), (N, 3, 3); row = component of Q, column = angle."""
        unit = incident_vector(theta, v0)
        dv = incident_vector_jacobian(theta, v0)
        offsets, depth = self._offsets_and_depth(points, center, unit)
        scale = depth * (offsets @ unit) / self.sigma**2
        g_dv = (scale[:, None] * offsets) @ dv  # (N, 3): g_i^T dv/dtheta
        return depth[:, None, None] * dv[None] + unit[None, :, None] * g_dv[:, None, :]

    def ablate_vjp(
        self, points, center, theta, v0=PERPENDICULAR
    ) -> tuple[np.ndarray, Callable[[np.ndarray], np.ndarray]]:
        r"""Return Q(theta) (N, 3) and its pull-back ``w -> sum_i w_i^T dQ_i/dtheta`` (3,).

        The pull-back never forms the (N, 3, 3) Jacobians:
        :math:`\sum_i w_i^\top J_i = \big(\sum_i d_i w_i + (w_i\cdot v)\,
        \tfrac{d_i (r_i\cdot v)}{\sigma^2} r_i\big)^\top \partial v/\partial\theta`.
        """
        unit = incident_vector(theta, v0)
        dv = incident_vector_jacobian(theta, v0)
        offsets, depth = self._offsets_and_depth(points, center, unit)
        along = offsets @ unit
        ablated = offsets + as_vector3(center, "center") + depth[:, None] * unit

        def pullback(cotangent) -> np.ndarray:
            w = as_array(cotangent, "cotangent", (len(depth), 3))
            weight = (w @ unit) * depth * along / self.sigma**2
            return (depth @ w + weight @ offsets) @ dv

        return ablated, pullback
