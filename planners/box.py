r"""The box of incidence angles :math:`\theta_1 \le \theta \le \theta_2` (eq. 6) and its projection (eq. 10).

The projection onto a box, :math:`\arg\min_{\theta_1 \le \theta \le \theta_2} \lVert\theta - x\rVert`,
is a clip. The default box allows 30 degrees of tilt about x and y and fixes
:math:`\theta_z = 0`: with :math:`v_0` along z, :math:`\theta_z` spins the beam about
its own axis and changes nothing (the Jacobian's third column is zero there).
"""

from __future__ import annotations

import numpy as np

from lasersim.errors import ParameterError
from lasersim.validation import as_vector3

DEFAULT_LOWER = np.radians([-30.0, -30.0, 0.0])
"""Default lower bounds theta_1, radians."""
DEFAULT_UPPER = np.radians([30.0, 30.0, 0.0])
"""Default upper bounds theta_2, radians."""


def check_box(theta0, lower=DEFAULT_LOWER, upper=DEFAULT_UPPER) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return ``theta0``, ``lower``, ``upper`` as finite (3,) arrays after checking lower <= theta0 <= upper.

    Raises:
        ShapeError: a bound or ``theta0`` is not a (3,) array of numbers.
        NonFiniteError: a bound or ``theta0`` is NaN or infinite.
        ParameterError: the bounds are inverted, or ``theta0`` lies outside the box.
    """
    low = as_vector3(lower, "lower").copy()
    high = as_vector3(upper, "upper").copy()
    start = as_vector3(theta0, "theta0").copy()
    if (low > high).any():
        raise ParameterError(f"inverted bounds: lower {low.tolist()} exceeds upper {high.tolist()} (radians)")
    if ((start < low) | (start > high)).any():
        raise ParameterError(
            f"theta0 {start.tolist()} lies outside the box [{low.tolist()}, {high.tolist()}] (radians)"
        )
    return start, low, high


def project(theta: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Return the nearest point of the box to ``theta`` (eq. 10): a clip."""
    return np.clip(theta, lower, upper)
