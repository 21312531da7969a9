r"""The ``sloped_margin`` lesion and generator: today's default margin (a plane descending into the tissue

under a superficial layer) inside a rectangular footprint.

In the footprint's frame (u along the descent, azimuth :math:`\psi`, v across it, centred on
``center_xy``) the rectangle is :math:`|u| \le a`, :math:`|v| \le b`, and

.. math::

    d(u, v) = W(u, v) \min\big(D, \max(F, \tan\alpha\,(u + a - o))\big),

a layer of thickness :math:`F` that deepens at slope :math:`\alpha` from :math:`u = o - a`
(the default episode's margin, whose plane meets the surface 6 mm left of the raster's
centre), capped at :math:`D`; :math:`W` is :func:`~lasersim.depth_lesion.rim_window` of the
distance into the rectangle over the rim width :math:`r`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lasersim.depth_lesion import DepthLesion, as_xy, rim_window
from lasersim.errors import ParameterError
from lasersim.lesion import register_lesion
from lasersim.lesion_generators import SAMPLE_ACROSS, register_generator, uniform_mm
from lasersim.units import MM_PER_M
from lasersim.validation import as_array


def frame_coordinates(xy, center_xy, azimuth: float) -> tuple[np.ndarray, np.ndarray]:
    """Return (u, v) of tissue-frame ``xy`` (N, 2) in a frame at ``center_xy`` turned by ``azimuth``, metres."""
    offsets = as_xy(xy) - np.asarray(center_xy, dtype=np.float64)
    c, s = np.cos(azimuth), np.sin(azimuth)
    return offsets[:, 0] * c + offsets[:, 1] * s, -offsets[:, 0] * s + offsets[:, 1] * c


@register_lesion("sloped_margin")
@dataclass(frozen=True)
class SlopedPocket(DepthLesion):
    """A sloped margin under a superficial layer in a rectangle (lengths in metres, angles in radians).

    Args:
        half_size: (a, b), half the rectangle's sides along and across the descent, > 0.
        slope: alpha in (0, pi/2).
        floor: F > 0, the superficial layer's thickness.
        depth: D >= F, the cap of the descent.
        rim: r > 0, width of the rim's taper.
        offset: o, where the descent starts, from the rectangle's shallow edge.
        azimuth: psi, direction of descent.
        center_xy: centre of the rectangle.
    """

    half_size: tuple[float, float]
    slope: float
    floor: float
    depth: float
    rim: float
    offset: float = 0.0
    azimuth: float = 0.0
    center_xy: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        half = as_array(self.half_size, "half_size", (2,))
        values = as_array([self.slope, self.floor, self.depth, self.rim, self.offset, self.azimuth], "margin", (6,))
        if (half <= 0.0).any() or not 0.0 < values[0] < np.pi / 2 or values[1] <= 0.0 or values[3] <= 0.0:
            raise ParameterError(f"sloped_margin needs half_size, floor, rim > 0 and slope in (0, pi/2); got {self}")
        if values[2] < values[1]:
            raise ParameterError(f"sloped_margin depth {self.depth} must be >= floor {self.floor}")
        object.__setattr__(self, "half_size", tuple(half.tolist()))
        object.__setattr__(self, "center_xy", tuple(as_array(self.center_xy, "center_xy", (2,)).tolist()))

    def boundary_depth(self, xy) -> np.ndarray:
        """Return d(x, y) (N,) under tissue-frame ``xy`` (N, 2), metres."""
        u, v = frame_coordinates(xy, self.center_xy, self.azimuth)
        a, b = self.half_size
        inside = np.minimum(a - np.abs(u), b - np.abs(v))
        margin = np.minimum(self.depth, np.maximum(self.floor, np.tan(self.slope) * (u + a - self.offset)))
        return rim_window(inside, self.rim) * margin


@register_generator("sloped_margin")
def sample_sloped_margin(rng: np.random.Generator) -> dict:
    """Draw a ``sloped_margin`` config: 3.5-11.5 mm long, slope 15-45 deg, layer 0.2-0.6 mm, cap <= 2.9 mm."""
    length = uniform_mm(rng, *(MM_PER_M * np.array(SAMPLE_ACROSS)))
    width = length * rng.uniform(0.5, 1.0)
    floor = uniform_mm(rng, 0.2, 0.6)
    rim = float(min(uniform_mm(rng, 0.3, 1.0), 0.4 * width))
    return {
        "kind": "sloped_margin",
        "half_size": [0.5 * length, 0.5 * width],
        "slope": float(np.deg2rad(rng.uniform(15.0, 45.0))),
        "floor": floor,
        "depth": uniform_mm(rng, MM_PER_M * floor + 0.3, 2.9),
        "rim": rim,
        "offset": float(rng.uniform(0.0, 0.4) * length),
        "azimuth": float(rng.uniform(-np.pi, np.pi)),
        "center_xy": uniform_mm(rng, -1.5, 1.5, 2),
    }
