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

from lasersim.errors import NonFiniteError
from lasersim.lesion import Lesion
from lasersim.sdf import SignedDistanceField, node_axes
from lasersim.validation import as_array, as_points, as_vector3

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
        """Return the boundary depth d >= 0 under tissue-frame ``xy`` (N, 2), metres, (N,); 0 outside.

        Pointwise: each row's d depends on that row alone (the distance evaluates it once per column, on whichever
        columns it is given)."""

    def signed_distance(self, points) -> np.ndarray:
        """Return phi = (z + d) / sqrt(1 + |grad d|^2) at tissue-frame ``points`` (N, 3), metres, (N,).

        d and its gradient are evaluated once per run of consecutive points with equal (x, y) (the
        samples of a column, as :mod:`lasersim.resection_metrics` orders them).
        """
        q = as_points(points)
        xy, runs = _columns(q)
        return self._rise(q, xy, runs) / np.repeat(self._stretch(xy), runs)

    def target_mask(self, points) -> np.ndarray:
        """Return ``signed_distance(points) > 0`` at tissue-frame ``points`` (N, 3), (N,) bool, d's gradient evaluated
        only where z + d > 0.

        phi's denominator sqrt(1 + |grad d|^2) is at least 1 (or NaN), so phi > 0 needs z + d > 0 (the
        same float as phi's numerator); there the quotient decides, as :meth:`signed_distance` rounds it (a stretch
        that overflows, a quotient that underflows). A subclass with a distance of its own takes that distance's sign.
        """
        if type(self).signed_distance is not DepthLesion.signed_distance:
            return super().target_mask(points)
        q = as_points(points)
        rise = self._rise(q, *_columns(q))
        mask = rise > 0.0
        above = np.flatnonzero(mask)  # where the footprint's boundary lies below the points: the stretch decides
        if above.size:
            xy, runs = _columns(q[above])
            mask[above] = rise[above] / np.repeat(self._stretch(xy), runs) > 0.0
        return mask

    def field(self, lower, upper, spacing, offset=(0.0, 0.0, 0.0)) -> SignedDistanceField:
        """:meth:`~lasersim.lesion.Lesion.field` from the grid's columns: d and its gradient at each (x, y) node once,
        phi = (z + d) / sqrt(1 + |grad d|^2) at every z node (the floats of the points' :meth:`signed_distance`,
        without the points). A subclass with a distance of its own samples that distance."""
        if type(self).signed_distance is not DepthLesion.signed_distance:
            return super().field(lower, upper, spacing, offset)
        shift = as_vector3(offset, "offset")
        low, step, (x, y, z) = node_axes(lower, upper, spacing)
        x, y, z = x - shift[0], y - shift[1], z - shift[2]  # the nodes in the tissue frame, as p - shift
        if not all(np.isfinite(axis).all() for axis in (x, y, z)):  # as the points' as_points would refuse them
            raise NonFiniteError("points contains NaN or infinity")
        xy = np.column_stack((np.repeat(x, len(y)), np.tile(y, len(x))))  # the columns in the nodes' order
        values = (z[None, :] + self.boundary_depth(xy)[:, None]) / self._stretch(xy)[:, None]
        return SignedDistanceField(values.reshape(len(x), len(y), len(z)), low, step)

    def _rise(self, q: np.ndarray, xy: np.ndarray, runs: np.ndarray) -> np.ndarray:
        """z + d at the points ``q`` (N, 3) of the columns ``xy`` (:func:`_columns`), metres, (N,)."""
        return q[:, 2] + np.repeat(self.boundary_depth(xy), runs)

    def _stretch(self, xy: np.ndarray) -> np.ndarray:
        """sqrt(1 + |grad d|^2) at ``xy`` (M, 2), d's gradient a central difference over :data:`GRADIENT_STEP`."""
        h = GRADIENT_STEP
        steps = (np.array([h, 0.0]), np.array([0.0, h]))
        slope = [(self.boundary_depth(xy + step) - self.boundary_depth(xy - step)) / (2.0 * h) for step in steps]
        return np.sqrt(1.0 + slope[0] ** 2 + slope[1] ** 2)


def _columns(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The (x, y) of each run of consecutive points of ``q`` (N, 3) with equal (x, y), and the runs' lengths."""
    starts = np.flatnonzero(np.concatenate(([True], (q[1:, :2] != q[:-1, :2]).any(axis=1))))
    return q[starts, :2], np.diff(np.append(starts, len(q)))


def as_xy(xy) -> np.ndarray:
    """Return ``xy`` as a float (N, 2) array (ShapeError otherwise)."""
    return as_array(xy, "xy", (None, 2))
