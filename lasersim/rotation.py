r"""Rotation model of the incident vector (paper appendix).

.. math::

    v(\theta) = R_x(\theta_x)\, R_y(\theta_y)\, R_z(\theta_z)\, \frac{v_0}{\lVert v_0 \rVert}

``theta`` is in radians; ``v0`` is normalised so that ``v`` is a unit vector.
With ``v0`` along z, :math:`\theta_z` changes nothing and the Jacobian has
rank 2; that is expected.
"""

from __future__ import annotations

import math

import numpy as np

from lasersim.validation import as_direction, as_vector3

PERPENDICULAR = np.array([0.0, 0.0, -1.0])
"""The perpendicular pulse: straight down into a surface facing +z (read-only, shared by every default)."""
PERPENDICULAR.setflags(write=False)


def rotation_matrix(theta) -> np.ndarray:
    """Return ``Rx(theta_x) @ Ry(theta_y) @ Rz(theta_z)``, shape (3, 3)."""
    return np.column_stack([incident_vector(theta, axis) for axis in np.eye(3)])


def incident_vector_and_jacobian(theta, v0=PERPENDICULAR) -> tuple[np.ndarray, np.ndarray]:
    r"""Return ``v(theta)`` (3,) and :math:`\partial v / \partial \theta` (3, 3) in one pass.

    With :math:`u = v_0/\lVert v_0\rVert`, :math:`w = R_z u`, :math:`p = R_y w`,
    :math:`v = R_x p`: column x is :math:`R_x' p`, column y :math:`R_x R_y' w`,
    column z :math:`R_x R_y R_z' u`. Scalar arithmetic: a planner calls this once
    per iteration, where numpy's per-call overhead would dominate.
    """
    tx, ty, tz = as_vector3(theta, "theta")
    ux, uy, uz = as_direction(v0, "v0")
    cx, sx, cy, sy, cz, sz = (
        math.cos(tx), math.sin(tx), math.cos(ty), math.sin(ty), math.cos(tz), math.sin(tz)
    )
    w0, w1, w2 = cz * ux - sz * uy, sz * ux + cz * uy, uz
    p0, p1, p2 = cy * w0 + sy * w2, w1, -sy * w0 + cy * w2
    vector = np.array([p0, cx * p1 - sx * p2, sx * p1 + cx * p2])
    dy0, dy2 = -sy * w0 + cy * w2, -cy * w0 - sy * w2  # R_y' w (middle entry 0)
    dz0, dz1 = -sz * ux - cz * uy, cz * ux - sz * uy  # R_z' u (last entry 0)
    ry_dz0, ry_dz2 = cy * dz0, -sy * dz0  # R_y R_z' u (middle entry dz1)
    jacobian = np.array(
        [
            [0.0, dy0, ry_dz0],
            [-sx * p1 - cx * p2, -sx * dy2, cx * dz1 - sx * ry_dz2],
            [cx * p1 - sx * p2, cx * dy2, sx * dz1 + cx * ry_dz2],
        ]
    )
    return vector, jacobian


def incident_vector(theta, v0=PERPENDICULAR) -> np.ndarray:
    """Return the unit incident vector ``v(theta)``, shape (3,)."""
    return incident_vector_and_jacobian(theta, v0)[0]


def incident_vector_jacobian(theta, v0=PERPENDICULAR) -> np.ndarray:
    r"""Return :math:`\partial v / \partial \theta`, shape (3, 3), column j = d v / d theta_j."""
    return incident_vector_and_jacobian(theta, v0)[1]


def angle_between(a, b) -> float:
    """Angle between directions ``a`` and ``b`` (3,), rad: :math:`\\mathrm{atan2}(|a \\times b|, a \\cdot b)`.

    Accurate for small angles, where :math:`\\arccos(a \\cdot b)` loses its digits; neither
    vector needs to be unit length.
    """
    a, b = as_vector3(a, "a"), as_vector3(b, "b")
    (a0, a1, a2), (b0, b1, b2) = a.tolist(), b.tolist()
    cross = np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])  # np.cross's products, cheaper
    return float(np.arctan2(np.linalg.norm(cross), a @ b))


def angles_from_direction(v) -> np.ndarray:
    r"""Return ``theta = (tx, ty, 0)`` with ``incident_vector(theta) == v`` for ``v0 = (0, 0, -1)``.

    With :math:`v = R_x R_y (0,0,-1) = (-\sin t_y,\ \sin t_x \cos t_y,\ -\cos t_x \cos t_y)`:
    :math:`t_y = \arcsin(-v_x)`, :math:`t_x = \operatorname{atan2}(v_y, -v_z)`.
    """
    unit = as_direction(v, "v")
    return np.array([np.arctan2(unit[1], -unit[2]), np.arcsin(np.clip(-unit[0], -1.0, 1.0)), 0.0])
