r"""Analytic obstacle boundaries: the paper's Gaussian-shaped bowls (section III, Tests 2-3).

A bowl of depth :math:`D` and width (standard deviation) :math:`w` centred at
:math:`(c_x, c_y)` under a tissue surface at height :math:`z_s` is the surface

.. math::

    z = b(x, y) = z_s - D \exp\!\left(-\frac{(x - c_x)^2 + (y - c_y)^2}{2 w^2}\right).

The target region (tissue meant to go) is the tissue above the bowl,
:math:`b(x, y) < z \le z_s`; healthy tissue lies below it. The signed distance
is the exact Euclidean distance to the bowl surface, positive above it (target,
and the air over the tissue, which a pulse never pushes points into) and
negative below (healthy). The surface is one of revolution, so the nearest point
lies in the meridian plane of the query point: the 1D problem
:math:`\min_\rho (\rho - \rho_0)^2 + (\beta(\rho) - z_0)^2` over the profile
:math:`\beta(\rho) = z_s - D e^{-\rho^2 / 2w^2}` is solved by sampling its
bracket and the curved part :math:`\rho < 4w`, then safeguarded Newton from the best
sample of each. Checked against dense sampling: typically within 1e-9 m, at worst
about 0.5 um where two basins are nearly equidistant (a hundredth of a voxel). The
distance runs through :mod:`lasersim.bowl_kernel` (numba, a pass per stage around numpy's
``exp``: 3-4x the numpy reference, ``signed_distance(..., compiled=False)``, with its floats bit
for bit): sampling a train bowl's field is most of a new lesion's reset in the resection env.
:meth:`GaussianBowl.target_mask` tells the sign alone from the height.

:func:`project_bowls` returns the six bowls of the experiments, from narrower
than the beam (:math:`w < \sigma_G = 0.6486` mm) to much wider. The paper uses six
Gaussian-shaped boundaries of various widths but gives no widths, depth or centre:
those (``PROJECT_BOWL_*``) are this project's choice.

:class:`SlopedMargin` is the default episode's boundary: a lesion margin that
descends into the tissue along a plane, optionally with a superficial target layer.

Both are :class:`~lasersim.lesion.Lesion` s registered as ``gaussian_bowl`` and
``tilted_plane``: an episode config names them by kind with their fields as keys
(:func:`~lasersim.lesion.lesion_from_config`); :meth:`~lasersim.lesion.Lesion.field`
samples their signed distance on a grid.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass, field

import numpy as np

from lasersim.errors import ParameterError
from lasersim.lazy_import import lazy_module
from lasersim.lesion import Lesion, register_lesion
from lasersim.units import M_PER_MM
from lasersim.validation import as_array, as_points, as_positive

PROJECT_BOWL_WIDTHS = tuple(width * M_PER_MM for width in (0.5, 0.65, 0.85, 1.2, 1.7, 2.5))
"""Bowl widths w of the experiments, metres (ours): 0.77, 1.0, 1.3, 1.9, 2.6 and 3.9 sigma_G of the paper's beam.

The narrow ones cannot hold the cavity at any angle (the paper's "contour smaller than the
sample surface", cost stays above zero), the middle ones need a tilted pulse, the wide ones
are safe from most angles."""
PROJECT_BOWL_DEPTH = 2.0 * M_PER_MM
"""Bowl depth D, metres (ours): about the 1.44 mm deep pulse plus the 0.6 mm threshold."""
PROJECT_BOWL_CENTER = (0.5 * M_PER_MM, 0.3 * M_PER_MM)
"""Bowl centre (x, y) from the ablation centre, metres (ours): off-axis, so the best pulse is tilted."""

_SAMPLES = 24  # samples of the bracket and of the curved part before Newton refinement
_MASK_REACH = 1e100
"""Largest coordinate magnitude (m) at which :meth:`GaussianBowl.target_mask` tells the sign from the height."""
_COMPILED = importlib.util.find_spec("numba") is not None
"""Whether :meth:`GaussianBowl.signed_distance` runs through :mod:`lasersim.bowl_kernel` (else the numpy reference)."""
_CHUNK = 1 << 14
_NEWTON_STEPS = 12


@register_lesion("gaussian_bowl")
@dataclass(frozen=True)
class GaussianBowl(Lesion):
    """Gaussian-shaped bowl boundary under a flat tissue surface (lengths in metres).

    Args:
        depth: D, depth of the bowl's bottom below the surface, > 0.
        width: w, the Gaussian's standard deviation, > 0.
        center_xy: (c_x, c_y) of the bowl's axis.
        surface_z: z_s, height of the tissue surface.
    """

    depth: float
    width: float
    center_xy: tuple[float, float] = (0.0, 0.0)
    surface_z: float = 0.0
    _center: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "depth", as_positive(self.depth, "depth"))
        object.__setattr__(self, "width", as_positive(self.width, "width"))
        center = as_array(self.center_xy, "center_xy", (2,))
        object.__setattr__(self, "center_xy", (float(center[0]), float(center[1])))
        object.__setattr__(self, "surface_z", float(as_array(self.surface_z, "surface_z", ())))
        object.__setattr__(self, "_center", center)

    def _profile(self, rho: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return beta(rho), beta'(rho), beta''(rho) of the meridian profile."""
        inv_w2 = 1.0 / self.width**2
        dip = self.depth * np.exp(-0.5 * inv_w2 * rho**2)
        return self.surface_z - dip, dip * rho * inv_w2, dip * inv_w2 * (1.0 - inv_w2 * rho**2)

    def _beta(self, rho: np.ndarray) -> np.ndarray:
        """Return beta(rho) alone, the floats of :meth:`_profile`'s first output."""
        inv_w2 = 1.0 / self.width**2
        return self.surface_z - self.depth * np.exp(-0.5 * inv_w2 * rho**2)

    def height(self, xy) -> np.ndarray:
        """Return the bowl's height b(x, y) under each (x, y) of ``xy`` (N, 2), metres, (N,)."""
        offsets = as_array(xy, "xy", (None, 2)) - self._center
        return self._beta(np.hypot(offsets[:, 0], offsets[:, 1]))

    def contains(self, points) -> np.ndarray:
        """Return True for points (N, 3) in the target region b(x, y) < z <= surface_z, (N,)."""
        q = as_points(points)
        return (q[:, 2] > self.height(q[:, :2])) & (q[:, 2] <= self.surface_z)

    def signed_distance(self, points, compiled: bool = True) -> np.ndarray:
        """Return the Euclidean signed distance to the bowl surface (N,), metres; > 0 above it.

        ``compiled`` False, or numba not installed: the numpy reference (:mod:`lasersim.bowl_kernel` gives its
        floats bit for bit).
        """
        q = as_points(points)
        out = np.empty(len(q))
        distance = self._compiled_distance if compiled and _COMPILED else self._signed_distance
        for start in range(0, len(q), _CHUNK):
            block = slice(start, start + _CHUNK)
            out[block] = distance(q[block])
        return out

    def _compiled_distance(self, q: np.ndarray) -> np.ndarray:
        """:meth:`_signed_distance` through :mod:`lasersim.bowl_kernel`: a compiled pass per stage, numpy's ``exp``."""
        kernel = lazy_module("lasersim.bowl_kernel")
        n = len(q)
        inv_w2 = 1.0 / self.width**2
        scale = -0.5 * inv_w2
        rho0 = np.hypot(q[:, 0] - self._center[0], q[:, 1] - self._center[1])
        z0 = q[:, 2]
        vertical = z0 - self._beta(rho0)
        ramp = np.arange(_SAMPLES) / (_SAMPLES - 1)
        samples, exps = np.empty((n, 2 * _SAMPLES)), np.empty((n, 2 * _SAMPLES))
        kernel.sample_arguments(rho0, vertical, ramp, 4.0 * self.width, scale, samples, exps)
        np.exp(exps, out=exps)
        rho, lo, hi, step = np.empty(2 * n), np.empty(2 * n), np.empty(2 * n), np.empty(2 * n)
        kernel.best_samples(rho0, z0, vertical, samples, exps, self.surface_z, self.depth,
                            4.0 * self.width / (_SAMPLES - 1), scale, rho, lo, hi, step)
        rho0_twice, z0_twice = np.tile(rho0, 2), np.tile(z0, 2)
        for _ in range(_NEWTON_STEPS):
            np.exp(step, out=step)
            kernel.newton_step(rho, rho0_twice, z0_twice, lo, hi, step, self.surface_z, self.depth, inv_w2, scale)
        np.exp(step, out=step)
        out = np.empty(n)
        kernel.nearest_distance(rho, rho0, z0, step, vertical, self.surface_z, self.depth, out)
        return out

    def _signed_distance(self, q: np.ndarray) -> np.ndarray:
        rho0 = np.hypot(q[:, 0] - self._center[0], q[:, 1] - self._center[1])
        z0 = q[:, 2]
        vertical = z0 - self._beta(rho0)
        # The nearest profile point lies within |vertical| of rho0 (the vertical drop is a path to the
        # surface). Sample that bracket uniformly and, separately, the curved part rho < 4 w; refine the
        # best sample of each set by Newton (two starts: a wall and a flat basin can be near-equal).
        reach = np.abs(vertical)
        low, high = np.maximum(rho0 - reach, 0.0), rho0 + reach
        ramp = np.arange(_SAMPLES) / (_SAMPLES - 1)
        wide = low[:, None] + (high - low)[:, None] * ramp
        curved = np.clip(4.0 * self.width * ramp, low[:, None], high[:, None])
        starts, spreads = [], []
        for samples, spread in ((wide, (high - low) / (_SAMPLES - 1)), (curved, 4.0 * self.width / (_SAMPLES - 1))):
            gap = (samples - rho0[:, None]) ** 2 + (self._beta(samples) - z0[:, None]) ** 2
            starts.append(samples[np.arange(len(q)), np.argmin(gap, axis=1)])
            spreads.append(np.broadcast_to(spread, rho0.shape))
        rho, spread = np.concatenate(starts), np.concatenate(spreads)
        rho0, z0 = np.tile(rho0, 2), np.tile(z0, 2)
        lo, hi = np.maximum(rho - spread, 0.0), rho + spread
        for _ in range(_NEWTON_STEPS):  # Newton on g'(rho) = 0, bisection where it would leave the bracket
            beta, slope, curve = self._profile(rho)
            first = (rho - rho0) + (beta - z0) * slope
            second = 1.0 + slope**2 + (beta - z0) * curve
            lo = np.where(first < 0.0, rho, lo)
            hi = np.where(first > 0.0, rho, hi)
            newton = rho - first / np.where(second > 0.0, second, np.inf)
            rho = np.where((second > 0.0) & (newton > lo) & (newton < hi), newton, 0.5 * (lo + hi))
        distance = np.hypot(rho - rho0, self._beta(rho) - z0).reshape(2, -1).min(axis=0)
        distance = np.minimum(distance, reach)
        return np.where(vertical >= 0.0, distance, -distance)

    def target_mask(self, points) -> np.ndarray:
        """``signed_distance(points) > 0`` without the distance: the point lies strictly above the bowl (the distance
        to the surface, which does not hold it, is then positive), (N,) bool.

        The distance itself decides for coordinates beyond :data:`_MASK_REACH` (where its arithmetic may overflow
        to NaN) and in a subclass with a distance of its own.
        """
        q = as_points(points)
        if type(self).signed_distance is not GaussianBowl.signed_distance or not (np.abs(q) < _MASK_REACH).all():
            return super().target_mask(q)
        return q[:, 2] - self.height(q[:, :2]) > 0.0


@register_lesion("tilted_plane")
@dataclass(frozen=True)
class SlopedMargin(Lesion):
    r"""A lesion margin descending into the tissue along a plane (lengths in metres, angles in radians).

    The plane meets the surface :math:`z = z_s` on the line :math:`a \cdot (x, y) = o`, with
    :math:`a = (\cos\psi, \sin\psi)`, and descends at ``slope`` :math:`\alpha` along
    :math:`a`; the target lies above it:
    :math:`\phi_p = \sin\alpha\,(a \cdot (x, y) - o) + \cos\alpha\,(z - z_s)`, the exact
    signed distance to the plane. With ``floor`` :math:`F > 0` the target also holds the
    layer :math:`z > z_s - F` everywhere: :math:`\phi = \max(\phi_p, z - z_s + F)`, the
    union, exact in healthy tissue (a lower bound of the distance inside the target).

    Args:
        slope: alpha in (0, pi/2).
        azimuth: psi, direction of descent in the surface plane.
        offset: o, signed distance of the surface line from ``origin_xy`` along a.
        floor: F >= 0, thickness of the superficial target layer.
        origin_xy: (x, y) the offset is measured from.
        surface_z: z_s, height of the tissue surface.
    """

    slope: float
    azimuth: float = 0.0
    offset: float = 0.0
    floor: float = 0.0
    origin_xy: tuple[float, float] = (0.0, 0.0)
    surface_z: float = 0.0

    def __post_init__(self) -> None:
        values = as_array([self.slope, self.azimuth, self.offset, self.floor, self.surface_z], "margin", (5,))
        if not 0.0 < values[0] < np.pi / 2:
            raise ParameterError(f"slope must be in (0, pi/2) rad, got {self.slope}")
        if values[3] < 0.0:
            raise ParameterError(f"floor must be >= 0 m, got {self.floor}")
        origin = as_array(self.origin_xy, "origin_xy", (2,))
        object.__setattr__(self, "origin_xy", (float(origin[0]), float(origin[1])))

    def signed_distance(self, points) -> np.ndarray:
        """Return phi at points (N, 3), metres, (N,); > 0 in the target."""
        q = as_points(points)
        along = np.array([np.cos(self.azimuth), np.sin(self.azimuth)])
        plane = np.sin(self.slope) * ((q[:, :2] - self.origin_xy) @ along - self.offset)
        plane += np.cos(self.slope) * (q[:, 2] - self.surface_z)
        return plane if self.floor == 0.0 else np.maximum(plane, q[:, 2] - (self.surface_z - self.floor))


def project_bowls(
    center_xy=PROJECT_BOWL_CENTER, surface_z: float = 0.0, depth: float = PROJECT_BOWL_DEPTH
) -> tuple[GaussianBowl, ...]:
    """Return the six bowls of Tests 2-3, narrowest first (widths :data:`PROJECT_BOWL_WIDTHS`)."""
    return tuple(GaussianBowl(depth, width, tuple(center_xy), surface_z) for width in PROJECT_BOWL_WIDTHS)
