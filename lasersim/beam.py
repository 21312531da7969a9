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
(:func:`heron_axis_distance`); here :math:`\lVert r_i \times v\rVert^2 =
(r_i\cdot e_1)^2 + (r_i\cdot e_2)^2` with :math:`(e_1, e_2)` an orthonormal basis of
the plane perpendicular to :math:`v` gives the same number without the cancellation
of :math:`\lVert r\rVert^2 - (r\cdot v)^2` near the axis, and every projection the
model needs comes from one matrix product (no (N, 3) temporaries beyond the output).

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

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from lasersim.rotation import PERPENDICULAR, incident_vector_and_jacobian
from lasersim.validation import as_array, as_direction, as_points, as_positive, as_vector3


def _plane_basis(unit: np.ndarray) -> np.ndarray:
    """Return two orthonormal vectors spanning the plane perpendicular to ``unit``, (3, 2).

    Branch-free construction of Duff et al. (2017), well conditioned for every unit vector.
    """
    x, y, z = (float(c) for c in unit)
    sign = math.copysign(1.0, z)
    a = -1.0 / (sign + z)
    b = x * y * a
    return np.array([[1.0 + sign * x * x * a, b], [sign * b, sign + y * y * a], [-sign * x, -y]])


def _project(points, center, columns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r"""Return the validated points q (N, 3) and the rows :math:`(q_i - q_c) \cdot c_k`, (K, N).

    One matrix product ``columns.T @ q.T`` gives every projection the model needs
    with contiguous rows and no (N, 3) offset array.
    """
    q = as_points(points)
    projections = columns.T @ q.T
    projections -= (as_vector3(center, "center") @ columns)[:, None]
    return q, projections


def _squared_axis_distance(projections: np.ndarray) -> np.ndarray:
    """Return s^2 from the rows of the two plane-basis projections (first two rows), (N,)."""
    s_sq = projections[0] * projections[0]
    s_sq += projections[1] * projections[1]
    return s_sq


def axis_distance(points, center, v) -> np.ndarray:
    """Return s_i, the distance of each point from the beam axis through ``center`` along ``v``, (N,)."""
    _, projections = _project(points, center, _plane_basis(as_direction(v, "v")))
    return np.sqrt(_squared_axis_distance(projections))


def heron_axis_distance(points, center, v, reference_length: float = 1e-3) -> np.ndarray:
    r"""Return s_i the paper's way: altitude of triangle (p_c, q_c, q_i) by Heron's formula, (N,).

    Sides :math:`a = \lVert q_i - q_c\rVert`, :math:`b = \lVert q_i - p_c\rVert`,
    :math:`c = L_{ref}` with :math:`p_c = q_c - v L_{ref}` (eq. 1), area by the
    numerically stable ordering of Heron's formula (Kahan), :math:`s = 2A/c` (eq. 3).
    The paper sets :math:`L_{ref} = 1` mm; a reference length of the cavity's own
    scale keeps the triangle well conditioned (the result does not depend on it).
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

    def _depth(self, s_sq: np.ndarray) -> np.ndarray:
        """Turn s^2 (N,) into d = L_G exp(-s^2 / (2 sigma_G^2)) in place and return it."""
        s_sq *= -0.5 / self.sigma**2
        np.exp(s_sq, out=s_sq)
        s_sq *= self.amplitude
        return s_sq

    def _move(self, q: np.ndarray, depth: np.ndarray, unit: np.ndarray) -> np.ndarray:
        """Return Q = q + v d, (N, 3)."""
        moved = np.multiply.outer(depth, unit)
        moved += q
        return moved

    def depth(self, points, center, v) -> np.ndarray:
        """Return the depth of cut d_i along the beam (eq. 2), metres, (N,)."""
        _, projections = _project(points, center, _plane_basis(as_direction(v, "v")))
        return self._depth(_squared_axis_distance(projections))

    def ablate(self, points, center, v) -> np.ndarray:
        """Return the points after the pulse, Q_i = q_i + v d_i (eq. 4), (N, 3)."""
        unit = as_direction(v, "v")
        q, projections = _project(points, center, _plane_basis(unit))
        return self._move(q, self._depth(_squared_axis_distance(projections)), unit)

    def jacobian(self, points, center, theta, v0=PERPENDICULAR) -> np.ndarray:
        """Return dQ_i/dtheta (eq. 8, corrected), (N, 3, 3); row = component of Q, column = angle."""
        unit, dv = incident_vector_and_jacobian(theta, v0)
        _, projections = _project(points, center, np.column_stack((_plane_basis(unit), unit, dv)))
        depth = self._depth(_squared_axis_distance(projections))
        # Rows 2..5 become [d, g^T dv] with g^T dv = d (r.v) / sigma^2 (r^T dv).
        factors = projections[2:]
        factors[1:] *= depth * factors[0] / self.sigma**2
        factors[0] = depth
        # J_i = d_i dv + v (g_i^T dv): one (N, 4) @ (4, 9) product, flattened row-major.
        basis = np.zeros((4, 3, 3))
        basis[0] = dv
        for column in range(3):
            basis[1 + column, :, column] = unit
        return (factors.T @ basis.reshape(4, 9)).reshape(-1, 3, 3)

    def ablate_vjp(
        self, points, center, theta, v0=PERPENDICULAR
    ) -> tuple[np.ndarray, Callable[[np.ndarray], np.ndarray]]:
        r"""Return Q(theta) (N, 3) and its pull-back ``w -> sum_i w_i^T dQ_i/dtheta`` (3,).

        The pull-back never forms the (N, 3, 3) Jacobians:
        :math:`\sum_i w_i^\top J_i = \big(\sum_i d_i w_i + (w_i\cdot v)\,
        \tfrac{d_i (r_i\cdot v)}{\sigma^2} r_i\big)^\top \partial v/\partial\theta`.
        """
        unit, dv = incident_vector_and_jacobian(theta, v0)
        center = as_vector3(center, "center")
        q, projections = _project(points, center, np.column_stack((_plane_basis(unit), unit)))
        depth = self._depth(_squared_axis_distance(projections))
        scale = depth * projections[2] / self.sigma**2
        ablated = self._move(q, depth, unit)

        def pullback(cotangent) -> np.ndarray:
            w = as_array(cotangent, "cotangent", (len(depth), 3))
            weight = (w @ unit) * scale
            # sum_i weight_i r_i = sum_i weight_i q_i - (sum_i weight_i) q_c
            return (depth @ w + weight @ q - weight.sum() * center) @ dv

        return ablated, pullback
