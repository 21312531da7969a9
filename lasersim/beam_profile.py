r"""The ablation model of one laser pulse for any radial crater profile (paper section II.A-C).

For a surface point :math:`q_i`, ablation centre :math:`q_c` and unit incident
vector :math:`v` (pointing from the laser into the tissue), with
:math:`r_i = q_i - q_c`:

.. math::

    s_i^2 = \lVert r_i \times v \rVert^2, \qquad
    d_i = d(s_i^2), \qquad
    Q_i = q_i + v\, d_i \quad \text{(eqs. 2-4)}.

:math:`s_i` is the distance of :math:`q_i` from the beam axis and :math:`d` the
profile's radial depth of cut (the paper's Gaussian is :class:`~lasersim.beam.GaussianBeam`).
The paper computes :math:`s_i` as the altitude of the triangle :math:`(p_c, q_c, q_i)`
with Heron's formula (:func:`heron_axis_distance`); here :math:`\lVert r_i \times v\rVert^2 =
(r_i\cdot e_1)^2 + (r_i\cdot e_2)^2` with :math:`(e_1, e_2)` an orthonormal basis of
the plane perpendicular to :math:`v` gives the same number without the cancellation
of :math:`\lVert r\rVert^2 - (r\cdot v)^2` near the axis; every projection the
model needs is a three-term elementwise sum in a fixed order (:func:`_project`).

Jacobian (eq. 8, with the paper's slip corrected, DESIGN.md):

.. math::

    \frac{\partial Q_i}{\partial v} = d_i I + v\, g_i^\top,\quad
    g_i = \frac{\partial d_i}{\partial v} = -2\,d'(s_i^2)\,(r_i \cdot v)\, r_i,\qquad
    \frac{\partial Q_i}{\partial \theta} = \frac{\partial Q_i}{\partial v}\frac{\partial v}{\partial \theta}.

(:math:`g_i` differentiates :math:`s^2 = \lVert r\rVert^2 - (r\cdot v)^2`; its
component along :math:`v` is irrelevant since :math:`v \cdot \partial v/\partial\theta = 0`.)

A profile implements :class:`BeamProfile`'s abstract methods (the radial depth, its
derivative, the support radius, the amplitude scaling, the plane integral and its
parameters); :meth:`BeamProfile.depth`, :meth:`~BeamProfile.ablate`,
:meth:`~BeamProfile.jacobian` and :meth:`~BeamProfile.ablate_vjp` are written once here.

All lengths are metres, angles radians. Arrays: ``points`` (N, 3), ``center``
and ``v`` (3,).
"""

from __future__ import annotations

import abc
import importlib.util
import math
from collections.abc import Callable

import numpy as np

from lasersim.errors import ParameterError
from lasersim.lazy_import import lazy_module
from lasersim.rotation import PERPENDICULAR, incident_vector_and_jacobian
from lasersim.validation import as_array, as_direction, as_points, as_positive, as_vector3

_COMPILED = importlib.util.find_spec("numba") is not None
"""Whether :func:`_project` runs compiled (numba imported on the first projection, not on import)."""

FOOTPRINT_DEPTH_FRACTION = math.exp(-8.0)
"""Depth, as a fraction of the peak, at the rim of a pulse's footprint (4 sigma for the Gaussian, 0.03 %)."""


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

    Each row is written out as elementwise sums in a fixed order,
    :math:`p_k = ((c_{0k} x + c_{1k} y) + c_{2k} z) - ((c_{0k} x_c + c_{1k} y_c) + c_{2k} z_c)`,
    so that a compiled kernel computing the same sums gets the same floats (a BLAS product
    rounds as its blocking and vector width dictate; lasersim.envs.pulse_batch_kernel relies on this).
    With numba installed the sums run compiled in one pass (:mod:`lasersim.projection_kernel`), else
    in numpy: the same floats.
    """
    q = as_points(points)
    if _COMPILED:
        return q, lazy_module("lasersim.projection_kernel").project(q, as_vector3(center, "center"), columns)
    cx, cy, cz = as_vector3(center, "center").tolist()
    x, y, z = np.ascontiguousarray(q.T)  # contiguous coordinates: each pass below streams through memory
    projections = np.empty((columns.shape[1], len(q)))
    term = np.empty(len(q))
    for row, (c0, c1, c2) in zip(projections, columns.T.tolist()):
        np.multiply(x, c0, out=row)
        row += np.multiply(y, c1, out=term)
        row += np.multiply(z, c2, out=term)
        row -= (c0 * cx + c1 * cy) + c2 * cz
    return q, projections


def _squared_axis_distance(projections: np.ndarray) -> np.ndarray:
    """Return s^2 from the rows of the two plane-basis projections (first two rows), (N,)."""
    s_sq = projections[0] * projections[0]
    s_sq += projections[1] * projections[1]
    return s_sq


def _move(q: np.ndarray, depth: np.ndarray, unit: np.ndarray) -> np.ndarray:
    """Return Q = q + v d, (N, 3)."""
    moved = np.multiply.outer(depth, unit)
    moved += q
    return moved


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


class BeamProfile(abc.ABC):
    r"""A radially symmetric crater profile: depth of cut :math:`d(s^2)` at distance s from the beam axis.

    Subclasses define the radial depth and its derivative, the support radius, amplitude
    scaling, the plane integral and their parameters; the kinematic model (depth, ablate,
    Jacobian, vector-Jacobian product) is implemented here once. ``amplitude`` is the
    peak depth :math:`L = d(0)`, metres. The depth must be non-increasing in s and
    non-negative.
    """

    amplitude: float

    # -- what a profile defines ----------------------------------------------------------------
    @abc.abstractmethod
    def radial_depth(self, s_sq: np.ndarray) -> np.ndarray:
        """Return d(s^2), metres, for squared axis distances ``s_sq`` (N,) in m^2 (a new array)."""

    @abc.abstractmethod
    def radial_slope(self, s_sq: np.ndarray) -> np.ndarray:
        """Return dd/d(s^2) (N,), 1/m, at ``s_sq`` (N,) m^2; finite everywhere, 0 beyond the support."""

    @abc.abstractmethod
    def support_radius(self, depth: float) -> float:
        """Return the axis distance s, metres, beyond which the cut is shallower than ``depth`` (m, > 0)."""

    @abc.abstractmethod
    def with_amplitude(self, amplitude: float) -> BeamProfile:
        """Return the same shape scaled to peak depth ``amplitude`` (m): d -> d * amplitude / L."""

    def with_width_scale(self, factor: float) -> BeamProfile:
        """Return the same profile widened about its axis by ``factor`` > 0: d(s) -> d(s / factor).

        Raises:
            ParameterError: this profile offers no width scaling (the base class has no generic
                parameterisation of the width; a profile overrides this to offer one).
        """
        raise ParameterError(f"{type(self).__name__} offers no width scaling (with_width_scale)")

    @abc.abstractmethod
    def plane_integral(self) -> float:
        r"""Return :math:`\int d\, dA = \pi \int_0^\infty d(u)\, du` over the plane normal to the beam, m^3."""

    @abc.abstractmethod
    def parameters_mm(self) -> dict[str, float | list[float]]:
        """Return the profile's parameters in the parameter table's units (mm), keys with the unit."""

    @classmethod
    @abc.abstractmethod
    def from_parameters_mm(cls, parameters: dict) -> BeamProfile:
        """Build the profile from :meth:`parameters_mm`'s keys; a missing or extra key is a ParameterError."""

    # -- derived -------------------------------------------------------------------------------
    def depth_into(self, s_sq: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Write d(s^2) into ``out`` (N,), which does not alias ``s_sq``, and return it.

        The model passes a spent row of its projections, so a profile that overrides this
        (the Gaussian does) allocates no temporary.
        """
        out[...] = self.radial_depth(s_sq)
        return out

    def gradient_factor(self, s_sq: np.ndarray, depth: np.ndarray, along: np.ndarray) -> np.ndarray:
        r"""Return :math:`c_i = -2\,d'(s_i^2)\,(r_i\cdot v)`, so that :math:`\partial d_i/\partial v = c_i r_i`.

        Args:
            s_sq: (N,) squared axis distances, m^2.
            depth: (N,) ``radial_depth(s_sq)``, metres (a profile may use it to save work).
            along: (N,) :math:`r_i \cdot v`, metres.
        """
        return -2.0 * self.radial_slope(s_sq) * along

    def footprint_radius(self) -> float:
        """Return the radius of a pulse's footprint, metres: where the cut falls below 0.03 % of its peak."""
        return self.support_radius(self.amplitude * FOOTPRINT_DEPTH_FRACTION)

    def equivalent_sigma(self) -> float:
        r"""Return the width of the Gaussian with the same peak and plane integral, :math:`\sqrt{V / (2\pi L)}`, m."""
        return math.sqrt(self.plane_integral() / (2.0 * math.pi * self.amplitude))

    # -- the kinematic model, once for every profile -------------------------------------------
    def depth(self, points, center, v) -> np.ndarray:
        """Return the depth of cut d_i along the beam (eq. 2), metres, (N,)."""
        _, projections = _project(points, center, _plane_basis(as_direction(v, "v")))
        return self.depth_into(_squared_axis_distance(projections), projections[0])

    def ablate(self, points, center, v) -> np.ndarray:
        """Return the points after the pulse, Q_i = q_i + v d_i (eq. 4), (N, 3)."""
        unit = as_direction(v, "v")
        q, projections = _project(points, center, _plane_basis(unit))
        return _move(q, self.depth_into(_squared_axis_distance(projections), projections[0]), unit)

    def jacobian(self, points, center, theta, v0=PERPENDICULAR) -> np.ndarray:
        """Return dQ_i/dtheta (eq. 8, corrected), (N, 3, 3); row = component of Q, column = angle."""
        unit, dv = incident_vector_and_jacobian(theta, v0)
        _, projections = _project(points, center, np.column_stack((_plane_basis(unit), unit, dv)))
        s_sq = _squared_axis_distance(projections)
        depth = self.depth_into(s_sq, projections[0])
        # Rows 2..5 become [d, g^T dv] with g^T dv = c (r^T dv).
        factors = projections[2:]
        factors[1:] *= self.gradient_factor(s_sq, depth, factors[0])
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
        :math:`\sum_i w_i^\top J_i = \big(\sum_i d_i w_i + (w_i\cdot v)\, c_i\, r_i\big)^\top
        \partial v/\partial\theta` with :math:`c_i` of :meth:`gradient_factor`.
        """
        unit, dv = incident_vector_and_jacobian(theta, v0)
        center = as_vector3(center, "center")
        q, projections = _project(points, center, np.column_stack((_plane_basis(unit), unit)))
        s_sq = _squared_axis_distance(projections)
        depth = self.depth_into(s_sq, projections[0])
        scale = self.gradient_factor(s_sq, depth, projections[2])
        ablated = _move(q, depth, unit)

        def pullback(cotangent) -> np.ndarray:
            w = as_array(cotangent, "cotangent", (len(depth), 3))
            weight = (w @ unit) * scale
            # sum_i weight_i r_i = sum_i weight_i q_i - (sum_i weight_i) q_c
            return (depth @ w + weight @ q - weight.sum() * center) @ dv

        return ablated, pullback


def take_parameters(profile: str, parameters, keys: tuple[str, ...]) -> list:
    """Return ``parameters[key]`` for ``keys`` in order; a missing or extra key is a :class:`ParameterError`."""
    if not isinstance(parameters, dict):
        raise ParameterError(f"{profile} parameters must be a mapping, got {type(parameters).__name__}")
    missing = [key for key in keys if key not in parameters]
    unknown = sorted(set(parameters) - set(keys))
    if missing or unknown:
        raise ParameterError(
            f"{profile} takes parameters {list(keys)}; missing {missing}, unknown {unknown}"
        )
    return [parameters[key] for key in keys]
