r"""Lesions reachable from above: the target is everything above a boundary surface inside a footprint.

A :class:`DepthLesion` is given by its boundary depth :math:`d(x, y) \ge 0` below the pristine
surface z = 0 of the tissue frame (metres), zero outside the footprint. The target is
:math:`-d(x, y) < z`; with the air above the surface it is the super-level set of
:math:`f = z + d(x, y)`. Its signed field is the first-order distance to that surface,

.. math::

    \phi(x, y, z) = \frac{z + d(x, y)}{\sqrt{1 + |\nabla d|^2}},

exact on planes, with the exact zero set and sign everywhere (so every volume of
:mod:`lasersim.resection_metrics` is exact); the gradient is a central difference of
:math:`d` over :data:`GRADIENT_STEP`. Subclasses implement :meth:`DepthLesion.boundary_depth` only.

:func:`smooth_step` and :func:`rim_window` are the tapers the generators shape their rims with.
"""

from __future__ import annotations

from abc import abstractmethod

import numpy as np

from lasersim.lesion import Lesion
from lasersim.validation import as_array, as_points

GRADIENT_STEP = 1e-6
"""Step of the central difference of d(x, y) in phi's normalisation, metres."""


def smooth_step(s) -> np.ndarray:
    """Return 3 s^2 - 2 s^3 of ``s`` clipped to [0, 1]: 0 at s <= 0, 1 at s >= 1, flat at both ends."""
    t = np.clip(np.asarray(s, dtype=np.float64), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def rim_window(inside, rim: float) -> np.ndarray:
    """Return :func:`smooth_step` of ``inside / rim``: 0 outside a footprint, 1 deeper than ``rim`` inside.

    Args:
        inside: distance into the footprint (< 0 outside), metres.
        rim: width of the taper, metres, > 0.
    """
    return smooth_step(np.asarray(inside, dtype=np.float64) / rim)


class DepthLesion(Lesion):
    """A lesion given by its boundary depth d(x, y) under the pristine surface (see the module docstring)."""

    @abstractmethod
    def boundary_depth(self, xy) -> np.ndarray:
        """Return the boundary depth d >= 0 under tissue-frame ``xy`` (N, 2), metres, (N,); 0 outside."""

    def signed_distance(self, points) -> np.ndarray:
        """Return phi = (z + d) / sqrt(1 + |grad d|^2) at tissue-frame ``points`` (N, 3), metres, (N,).

        d and its gradient are evaluated once per run of consecutive points with equal (x, y) (the
        samples of a column, as :mod:`lasersim.resection_metrics` orders them).
        """
        q = as_points(points)
        starts = np.flatnonzero(np.concatenate(([True], (q[1:, :2] != q[:-1, :2]).any(axis=1))))
        xy = q[starts, :2]
        h = GRADIENT_STEP
        steps = (np.array([h, 0.0]), np.array([0.0, h]))
        slope = [(self.boundary_depth(xy + step) - self.boundary_depth(xy - step)) / (2.0 * h) for step in steps]
        runs = np.diff(np.append(starts, len(q)))
        depth = np.repeat(self.boundary_depth(xy), runs)
        return (q[:, 2] + depth) / np.repeat(np.sqrt(1.0 + slope[0] ** 2 + slope[1] ** 2), runs)

def as_xy(xy) -> np.ndarray:
    """Return ``xy`` as a float (N, 2) array (ShapeError otherwise)."""
    return as_array(xy, "xy", (None, 2))
