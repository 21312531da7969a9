r"""Held-out error by pulse and the choice among fitted crater models.

Points of one pulse share its crater, so they are not independent samples: the held-out
error is k-fold cross-validation **by pulse** (pulse j, in sorted order, is in fold
j mod k), each fold's points predicted by the model fitted to the other folds. A
flexible model that only fits noise gains nothing there.

``auto`` takes the model with the lowest held-out RMSE, then prefers a simpler one
(fewer parameters) whose held-out mean squared error is not worse by more than
:data:`NOISE_STANDARD_ERRORS` standard errors of the paired difference
:math:`\overline{e_m^2 - e_{best}^2}`, clustered by pulse:

.. math::

    SE = \frac{1}{N}\sqrt{\frac{J}{J-1}\sum_j \big(D_j - n_j \bar D\big)^2},\qquad
    D_j = \sum_{i \in j} (e_{m,i}^2 - e_{best,i}^2),

with :math:`n_j` the points of pulse j. Without held-out errors (a single pulse) the
choice falls back to the lowest BIC, :math:`N \ln(RSS/N) + P \ln N`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

DEFAULT_FOLDS = 5
NOISE_STANDARD_ERRORS = 2.0
"""How many standard errors a simpler model's held-out error may exceed the best's and still be chosen."""


def pulse_folds(pulses: np.ndarray, folds: int = DEFAULT_FOLDS) -> np.ndarray | None:
    """Return each point's fold (N,) from its pulse id, or None with fewer than 2 pulses."""
    ranks = np.unique(pulses, return_inverse=True)[1].reshape(-1)
    n_pulses = int(ranks.max()) + 1
    if n_pulses < 2:
        return None
    return ranks % min(folds, n_pulses)


def bic(residuals: np.ndarray, n_parameters: int) -> float:
    """Return the Bayesian information criterion N ln(RSS / N) + P ln N of Gaussian residuals."""
    n = len(residuals)
    return n * math.log(max(float(residuals @ residuals), 1e-300) / n) + n_parameters * math.log(n)


def _paired_standard_error(difference: np.ndarray, pulses: np.ndarray) -> float:
    """Return the pulse-clustered standard error of the mean of ``difference`` (N,)."""
    ranks = np.unique(pulses, return_inverse=True)[1].reshape(-1)
    sums = np.bincount(ranks, weights=difference)
    counts = np.bincount(ranks)
    n_pulses = len(sums)
    mean = difference.mean()
    spread = float(((sums - counts * mean) ** 2).sum()) * n_pulses / max(n_pulses - 1, 1)
    return math.sqrt(spread) / len(difference)


def choose_model(
    heldout: Mapping[str, np.ndarray | None],
    n_parameters: Mapping[str, int],
    bics: Mapping[str, float],
    pulses: np.ndarray,
) -> str:
    """Return the chosen model (module docstring) from each model's held-out residuals (N,) or None."""
    scored = {name: errors for name, errors in heldout.items() if errors is not None}
    if not scored:
        return min(bics, key=bics.get)
    squared = {name: errors**2 for name, errors in scored.items()}
    best = min(squared, key=lambda name: squared[name].mean())

    def within_noise(name: str) -> bool:  # True for ``best`` itself, so a model is always found
        difference = squared[name] - squared[best]
        return difference.mean() <= NOISE_STANDARD_ERRORS * _paired_standard_error(difference, pulses)

    return next(name for name in sorted(squared, key=lambda name: n_parameters[name]) if within_noise(name))
