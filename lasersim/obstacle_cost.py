r"""Obstacle cost of a signed distance (paper eq. 5, corrected as in DESIGN.md; after CHOMP).

With threshold :math:`\epsilon > 0` (metres) and :math:`\phi` the signed distance
(> 0 target, < 0 healthy):

.. math::

    C(\phi) = \begin{cases}
        -\phi + \epsilon / 2 & \phi < 0 \\
        (\phi - \epsilon)^2 / (2\epsilon) & 0 \le \phi \le \epsilon \\
        0 & \phi > \epsilon
    \end{cases}
    \qquad
    C'(\phi) = \frac{\operatorname{clip}(\phi, 0, \epsilon) - \epsilon}{\epsilon} \in [-1, 0].

:math:`C` is continuous with a continuous derivative (the printed eq. 5 is
neither); both are computed branch-free as
:math:`C = (\epsilon - c)^2 / 2\epsilon - \min(\phi, 0)`, :math:`c = \operatorname{clip}(\phi, 0, \epsilon)`.
Costs are lengths, metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lasersim.validation import as_array, as_positive

PAPER_THRESHOLD = 0.6e-3
"""The paper's collision threshold epsilon = 0.6 mm, metres."""


@dataclass(frozen=True)
class ObstacleCost:
    """The cost C(phi) and its derivative for a threshold ``eps`` (metres, > 0)."""

    eps: float = PAPER_THRESHOLD

    def __post_init__(self) -> None:
        object.__setattr__(self, "eps", as_positive(self.eps, "eps"))

    def value(self, phi) -> np.ndarray:
        """Return C(phi) (N,), metres, for signed distances ``phi`` (N,)."""
        return self.value_and_derivative(phi)[0]

    def derivative(self, phi) -> np.ndarray:
        """Return dC/dphi (N,), dimensionless."""
        return self.value_and_derivative(phi)[1]

    def value_and_derivative(self, phi) -> tuple[np.ndarray, np.ndarray]:
        """Return C(phi) and dC/dphi, each (N,)."""
        return self._unchecked(as_array(phi, "phi", (None,)))

    def _unchecked(self, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`value_and_derivative` for a finite float64 (N,) array (the planners' hot path)."""
        eps = self.eps
        clipped = np.clip(phi, 0.0, eps)
        margin = eps - clipped
        cost = margin * margin * (0.5 / eps) - np.minimum(phi, 0.0)
        return cost, margin * (-1.0 / eps)
