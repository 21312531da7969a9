r"""Rotation model of the incident vector (paper appendix).

.. math::

    v(\theta) = R_x(\theta_x)\, R_y(\theta_y)\, R_z(\theta_z)\, \frac{v_0}{\lVert v_0 \rVert}

``theta`` is in radians; ``v0`` is normalised so that ``v`` is a unit vector.
With ``v0`` along z, :math:`\theta_z` changes nothing and the Jacobian has
rank 2; that is expected.
"""

from __future__ import annotations

import numpy as np

from lasersim.validation import as_direction, as_vector3

PERPENDICULAR = np.array([0.0, 0.0, -1.0])
"""The perpendicular pulse: straight down into a surface facing +z."""


def _rotations(theta: np.ndarray) -> tuple[np.ndarray, ...]:
    """Return Rx, Ry, Rz and their derivatives with respect to their own angle."""
    cx, cy, cz = np.cos(theta)
    sx, sy, sz = np.sin(theta)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]])
    ry = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
    rz = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])
    drx = np.array([[0.0, 0.0, 0.0], [0.0, -sx, -cx], [0.0, cx, -sx]])
    dry = np.array([[-sy, 0.0, cy], [0.0, 0.0, 0.0], [-cy, 0.0, -sy]])
    drz = np.array([[-sz, -cz, 0.0], [cz, -sz, 0.0], [0.0, 0.0, 0.0]])
    return rx, ry, rz, drx, dry, drz


def rotation_matrix(theta) -> np.ndarray:
    """Return ``Rx(theta_x) @ Ry(theta_y) @ Rz(theta_z)``, shape (3, 3)."""
    rx, ry, rz, *_ = _rotations(as_vector3(theta, "theta"))
    return rx @ ry @ rz


def incident_vector(theta, v0=PERPENDICULAR) -> np.ndarray:
    """Return the unit incident vector ``v(theta)``, shape (3,)."""
    rx, ry, rz, *_ = _rotations(as_vector3(theta, "theta"))
    return rx @ ry @ rz @ as_direction(v0, "v0")


def incident_vector_jacobian(theta, v0=PERPENDICULAR) -> np.ndarray:
    r"""Return :math:`\partial v / \partial \theta`, shape (3, 3), column j = d v / d theta_j."""
    rx, ry, rz, drx, dry, drz = _rotations(as_vector3(theta, "theta"))
    unit = as_direction(v0, "v0")
    return np.column_stack((drx @ ry @ rz @ unit, rx @ dry @ rz @ unit, rx @ ry @ drz @ unit))


def angles_from_direction(v) -> np.ndarray:
    r"""Return ``theta = (tx, ty, 0)`` with ``incident_vector(theta) == v`` for ``v0 = (0, 0, -1)``.

    With :math:`v = R_x R_y (0,0,-1) = (-\sin t_y,\ \sin t_x \cos t_y,\ -\cos t_x \cos t_y)`:
    :math:`t_y = \arcsin(-v_x)`, :math:`t_x = \operatorname{atan2}(v_y, -v_z)`.
    """
    unit = as_direction(v, "v")
    return np.array([np.arctan2(unit[1], -unit[2]), np.arcsin(np.clip(-unit[0], -1.0, 1.0)), 0.0])
