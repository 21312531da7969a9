r"""The ``terraced`` lesion and generator: a thin superficial layer beside a deep pocket.

In a frame at ``center_xy`` turned by ``azimuth`` (u, v), the layer fills the ellipse of
semi-axes (a, b) to a thickness :math:`t` (its rim tapered by
:func:`~lasersim.depth_lesion.rim_window` over :math:`r` of the approximate distance
:math:`\min(a, b)\,(1 - \sqrt{(u/a)^2 + (v/b)^2})`), and a pocket of depth :math:`P` and radius
:math:`R_p` centred at (u_p, 0) digs below it: :math:`d = \max(d_\text{layer}, P (1 - \rho_p^2 / R_p^2))`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lasersim.depth_lesion import DepthLesion, rim_window
from lasersim.errors import ParameterError
from lasersim.lesion import register_lesion
from lasersim.lesion_generators import SAMPLE_ACROSS, register_generator, uniform_mm
from lasersim.sloped_lesion import frame_coordinates
from lasersim.units import MM_PER_M
from lasersim.validation import as_array


@register_lesion("terraced")
@dataclass(frozen=True)
class Terraced(DepthLesion):
    """A superficial layer with a deep pocket at one side (lengths in metres, angles in radians).

    Args:
        semi_axes: (a, b) of the layer's ellipse, > 0.
        thickness: t > 0 of the layer.
        rim: r > 0, width of the layer's rim taper.
        pocket_u: u_p, the pocket's centre along the ellipse's long axis.
        pocket_radius: R_p > 0.
        pocket_depth: P > 0.
        azimuth: direction of the ellipse's first axis.
        center_xy: centre of the ellipse.
    """

    semi_axes: tuple[float, float]
    thickness: float
    rim: float
    pocket_u: float
    pocket_radius: float
    pocket_depth: float
    azimuth: float = 0.0
    center_xy: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        axes = as_array(self.semi_axes, "semi_axes", (2,))
        values = as_array([self.thickness, self.rim, self.pocket_radius, self.pocket_depth], "terraced", (4,))
        if (axes <= 0.0).any() or (values <= 0.0).any():
            raise ParameterError(f"terraced needs semi_axes, thickness, rim, pocket_radius, pocket_depth > 0: {self}")
        object.__setattr__(self, "semi_axes", tuple(axes.tolist()))
        object.__setattr__(self, "center_xy", tuple(as_array(self.center_xy, "center_xy", (2,)).tolist()))

    def boundary_depth(self, xy) -> np.ndarray:
        """Return d(x, y) (N,) under tissue-frame ``xy`` (N, 2), metres."""
        u, v = frame_coordinates(xy, self.center_xy, self.azimuth)
        a, b = self.semi_axes
        inside = min(a, b) * (1.0 - np.hypot(u / a, v / b))
        layer = self.thickness * rim_window(inside, self.rim)
        pocket = self.pocket_depth * np.maximum(1.0 - ((u - self.pocket_u) ** 2 + v**2) / self.pocket_radius**2, 0.0)
        return np.maximum(layer, pocket)


@register_generator("terraced")
def sample_terraced(rng: np.random.Generator) -> dict:
    """Draw a ``terraced`` config: 3.5-11.5 mm long, layer 0.2-0.45 mm, pocket 1-2.9 mm deep near one end."""
    a = 0.5 * uniform_mm(rng, *(MM_PER_M * np.array(SAMPLE_ACROSS)))
    b = a * rng.uniform(0.45, 0.8)
    radius = b * rng.uniform(0.5, 0.9)
    return {
        "kind": "terraced",
        "semi_axes": [a, float(b)],
        "thickness": uniform_mm(rng, 0.2, 0.45),
        "rim": float(min(uniform_mm(rng, 0.2, 0.5), 0.4 * b)),
        "pocket_u": float(rng.choice([-1.0, 1.0]) * rng.uniform(0.3, 0.9) * (a - radius)),
        "pocket_radius": float(radius),
        "pocket_depth": uniform_mm(rng, 1.0, 2.9),
        "azimuth": float(rng.uniform(-np.pi, np.pi)),
        "center_xy": uniform_mm(rng, -1.5, 1.5, 2),
    }
