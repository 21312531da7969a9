r"""Orientation objective over an ablated contour (paper eq. 6) and its analytic gradient.

For surface points :math:`q_i`, ablation centre :math:`q_c` and incidence angles
:math:`\theta` (radians):

.. math::

    f(\theta) = \sum_i C\big(\phi(Q_i(\theta))\big), \qquad
    \nabla f = \sum_i C'(\phi_i)\, \nabla\phi(Q_i)^\top \frac{\partial Q_i}{\partial\theta}.

The gradient is a vector-Jacobian product: the per-point cotangents
:math:`w_i = C'(\phi_i) \nabla\phi(Q_i)` go through
:meth:`~lasersim.beam_profile.BeamProfile.ablate_vjp`'s pull-back, never through
(N, 3, 3) Jacobians. :meth:`ContourObjective.evaluate` also hands out the
per-point costs and a gradient of any weighted sum of them, which is what the
paper's data selection needs (the gradient of the selected points only).
Costs are metres; gradients metres per radian.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from lasersim.beam_profile import BeamProfile
from lasersim.obstacle_cost import PAPER_THRESHOLD, ObstacleCost
from lasersim.rotation import PERPENDICULAR, incident_vector, rotation_matrix
from lasersim.sdf import SignedDistanceField
from lasersim.validation import as_array, as_direction, as_points, as_vector3


def contour_cost(
    beam: BeamProfile,
    field_value: Callable[[np.ndarray], np.ndarray],
    points: np.ndarray,
    center: np.ndarray,
    direction: np.ndarray,
    cost: ObstacleCost,
) -> float:
    r"""Return the paper's contour cost :math:`f = \sum_i C(\phi(Q_i))` of one pulse along a unit ``direction``, m.

    :math:`Q_i` are the ``points`` (N, 3) ablated by ``beam`` at ``center`` (3,) along ``direction`` (3,),
    :math:`\phi` is ``field_value`` (points (N, 3) -> finite (N,) float64, m) and :math:`C` is ``cost``.
    The one evaluation :meth:`ContourObjective.value` and the surgery's recorded cost share (the
    latter with a compiled field lookup of the same values, and no objective built per pulse).
    """
    return float(cost._unchecked(field_value(beam.ablate(points, center, direction)))[0].sum())


def _rotation_matrices(angles: np.ndarray) -> np.ndarray:
    """Return R(theta) = Rx Ry Rz for each row of ``angles`` (M, 3), from one matrix per distinct angle."""
    factors = []
    for axis in range(3):
        distinct, inverse = np.unique(angles[:, axis], return_inverse=True)
        single = np.zeros((len(distinct), 3))
        single[:, axis] = distinct
        factors.append(np.array([rotation_matrix(theta) for theta in single])[inverse])
    return factors[0] @ factors[1] @ factors[2]


class ContourObjective:
    """f(theta) = sum_i C(phi(Q_i(theta))) for one pulse at ``center`` over ``points``.

    Args:
        beam: the Gaussian ablation model.
        field: signed distance of the obstacle boundary (> 0 target), metres.
        points: (N, 3) surface points before the pulse, metres.
        center: (3,) ablation centre q_c, metres.
        eps: collision threshold of the cost, metres.
        v0: (3,) incident vector at theta = 0 (perpendicular pulse by default).
    """

    def __init__(
        self,
        beam: BeamProfile,
        field: SignedDistanceField,
        points,
        center,
        eps: float = PAPER_THRESHOLD,
        v0=PERPENDICULAR,
    ) -> None:
        self.beam = beam
        self.field = field
        self.points = as_points(points).copy()
        self.center = as_vector3(center, "center").copy()
        self.cost = ObstacleCost(eps)
        self.v0 = as_direction(v0, "v0")

    @property
    def n_points(self) -> int:
        """Number of contour points N."""
        return len(self.points)

    def ablated(self, theta) -> np.ndarray:
        """Return the points after a pulse at angles ``theta``, Q_i(theta), (N, 3)."""
        return self.beam.ablate(self.points, self.center, incident_vector(theta, self.v0))

    def point_costs(self, theta) -> np.ndarray:
        """Return C(phi(Q_i(theta))) per point, (N,), metres."""
        return self.cost.value_and_derivative(self.field.value(self.ablated(theta)))[0]

    def value(self, theta) -> float:
        """Return f(theta), metres (:func:`contour_cost`)."""
        return contour_cost(self.beam, self.field.value, self.points, self.center, incident_vector(theta, self.v0),
                            self.cost)

    def _evaluate(self, theta) -> tuple[np.ndarray, np.ndarray, np.ndarray, Callable[[np.ndarray], np.ndarray]]:
        """Return C_i, C'(phi_i), grad phi(Q_i) and the beam's pull-back at ``theta``."""
        ablated, pullback = self.beam.ablate_vjp(self.points, self.center, theta, self.v0)
        phi, grad_phi = self.field.value_and_gradient(ablated)
        costs, slope = self.cost.value_and_derivative(phi)
        return costs, slope, grad_phi, pullback

    def evaluate(self, theta) -> tuple[np.ndarray, Callable[[np.ndarray], np.ndarray]]:
        r"""Return the per-point costs (N,) and ``gradient(weights (N,)) -> (3,)`` of :math:`\sum_i w_i C_i`."""
        costs, slope, grad_phi, pullback = self._evaluate(theta)

        def gradient(weights) -> np.ndarray:
            scale = as_array(weights, "weights", (len(costs),)) * slope
            return pullback(scale[:, None] * grad_phi)

        return costs, gradient

    def value_and_grad(self, theta) -> tuple[float, np.ndarray]:
        """Return f(theta) (metres) and its gradient (3,), metres per radian."""
        costs, slope, grad_phi, pullback = self._evaluate(theta)
        grad_phi *= slope[:, None]  # the cotangents w_i = C'(phi_i) grad phi_i, in place
        return float(costs.sum()), pullback(grad_phi)

    def values(self, thetas) -> np.ndarray:
        r"""Return f at each row of ``thetas`` (M, 3), (M,), with one depth and one field call for all M x N points.

        The depth only depends on the point's distance from the beam axis, which a common
        rotation keeps: :math:`d(r_i, R_m v_0) = d(R_m^\top r_i, v_0)` with :math:`R_m = R(\theta_m)`.
        """
        angles = as_array(thetas, "thetas", (None, 3))
        if len(angles) == 0:
            return np.zeros(0)
        rotations = _rotation_matrices(angles)  # (M, 3, 3)
        local = (self.points - self.center) @ rotations  # (M, N, 3): rows R_m^T r_i
        depth = self.beam.depth(local.reshape(-1, 3), np.zeros(3), self.v0).reshape(len(angles), -1)
        ablated = self.points + (rotations @ self.v0)[:, None, :] * depth[:, :, None]
        phi = self.field.value(ablated.reshape(-1, 3))
        return self.cost.value_and_derivative(phi)[0].reshape(len(angles), -1).sum(axis=1)
