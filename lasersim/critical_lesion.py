r"""The ``near_critical`` lesion and generator: any lesion with a critical tube (a vessel or nerve) near its margin.

The tube is the set of points within ``diameter / 2`` of the segment from ``start`` to
``end`` (tissue frame, metres); its :meth:`~lasersim.lesion.Lesion.critical_distance` is
:math:`r - |p - \Pi(p)|` with :math:`\Pi` the projection onto the segment (> 0 inside).
The target is the wrapped lesion's.

The generator draws a base lesion from another generator, a diameter of 0.35-0.95 mm and a
clearance of 0.25-1.4 mm (tube wall to target), and lays the tube horizontally either below
the deepest point or beside the wall, moving it along that direction by bisection until its
clearance to samples of the boundary surface (every :data:`CLEARANCE_PITCH`) equals the one drawn.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from lasersim.boundaries import GaussianBowl
from lasersim.depth_lesion import DepthLesion
from lasersim.errors import ParameterError
from lasersim.lesion import Lesion, lesion_from_config, register_lesion
from lasersim.lesion_generators import FOOTPRINT_DEPTH, register_generator, sample_config, uniform_mm
from lasersim.sdf import SignedDistanceField
from lasersim.units import M_PER_MM
from lasersim.validation import as_points, as_positive, as_vector3

BASE_GENERATORS = ("bowl", "sloped_margin", "blob", "terraced")
"""Generators the ``near_critical`` generator draws its base lesion from."""
CLEARANCE_PITCH = 0.04 * M_PER_MM
"""Pitch of the boundary samples and of the tube's axis samples the clearance is measured on, metres."""
_BISECTIONS = 30


@register_lesion("near_critical")
@dataclass(frozen=True)
class NearCritical(Lesion):
    """A lesion (``lesion``: a lesion config) with a critical tube (lengths in metres).

    Args:
        lesion: the config of the wrapped lesion, ``{"kind": ..., **fields}``.
        start: (3,) one end of the tube's axis, tissue frame.
        end: (3,) the other end.
        diameter: the tube's diameter, > 0.
    """

    lesion: dict[str, Any] = field(hash=False)  # a dict: left out of the hash, still compared
    start: tuple[float, float, float]
    end: tuple[float, float, float]
    diameter: float
    base: Lesion = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        start, end = as_vector3(self.start, "start"), as_vector3(self.end, "end")
        if np.array_equal(start, end):
            raise ParameterError("near_critical start and end must differ")
        object.__setattr__(self, "start", tuple(start.tolist()))
        object.__setattr__(self, "end", tuple(end.tolist()))
        object.__setattr__(self, "diameter", as_positive(self.diameter, "diameter"))
        object.__setattr__(self, "base", lesion_from_config(self.lesion))

    def signed_distance(self, points) -> np.ndarray:
        """Return the wrapped lesion's phi at tissue-frame ``points`` (N, 3), metres."""
        return self.base.signed_distance(points)

    def target_mask(self, points) -> np.ndarray:
        """Return the wrapped lesion's target mask at tissue-frame ``points`` (N, 3), (N,) bool (a subclass with a
        distance of its own: that distance's sign)."""
        if type(self).signed_distance is not NearCritical.signed_distance:
            return super().target_mask(points)
        return self.base.target_mask(points)

    def field(self, lower, upper, spacing, offset=(0.0, 0.0, 0.0)) -> SignedDistanceField:
        """A wrapped depth lesion's :meth:`~lasersim.depth_lesion.DepthLesion.field` (its distance sampled from the
        grid's columns); any other lesion's distance, or a subclass's own, sampled at the nodes (a scan's grid is not
        the one asked for)."""
        if type(self).signed_distance is NearCritical.signed_distance and type(self.base).field is DepthLesion.field:
            return self.base.field(lower, upper, spacing, offset)
        return super().field(lower, upper, spacing, offset)

    def axis_distance(self, points) -> np.ndarray:
        """Return the distance of ``points`` (N, 3) from the tube's axis segment, metres, (N,)."""
        q = as_points(points)
        start, end = np.array(self.start), np.array(self.end)
        axis = end - start
        t = np.clip((q - start) @ axis / (axis @ axis), 0.0, 1.0)
        return np.linalg.norm(q - (start + t[:, None] * axis), axis=1)

    def critical_distance(self, points) -> np.ndarray:
        """Return r - distance from the axis at ``points`` (N, 3), metres; > 0 inside the tube."""
        return 0.5 * self.diameter - self.axis_distance(points)


def boundary_depth(lesion: Lesion, xy) -> np.ndarray:
    """Return the boundary depth under ``xy`` (N, 2) of a depth lesion or a Gaussian bowl, metres.

    Raises:
        ParameterError: another kind of lesion (its boundary is not a heightfield in closed form).
    """
    if isinstance(lesion, DepthLesion):
        return lesion.boundary_depth(xy)
    if isinstance(lesion, GaussianBowl):
        return lesion.surface_z - lesion.height(xy)
    raise ParameterError(f"near_critical needs a depth lesion or a Gaussian bowl as base, got {type(lesion).__name__}")


def boundary_samples(lesion: Lesion, half_extent: float = 8.0 * M_PER_MM, pitch: float = CLEARANCE_PITCH) -> np.ndarray:
    """Return points (M, 3) of the boundary surface z = -d(x, y) over the footprint (d > FOOTPRINT_DEPTH / 10)."""
    axis = np.arange(-half_extent, half_extent + 0.5 * pitch, pitch)
    xy = np.stack(np.meshgrid(axis, axis), axis=-1).reshape(-1, 2)
    depth = boundary_depth(lesion, xy)
    keep = depth > 0.1 * FOOTPRINT_DEPTH
    return np.column_stack((xy[keep], -depth[keep]))


def _tube(anchor: np.ndarray, direction: np.ndarray, half_length: float) -> tuple[np.ndarray, np.ndarray]:
    return anchor - half_length * direction, anchor + half_length * direction


def _closer(tree: cKDTree, start: np.ndarray, end: np.ndarray, radius: float, gap: float) -> bool:
    """Whether the tube's clearance to the boundary samples, (the least distance of its axis samples) - ``radius``,
    is below ``gap``.

    The tree is asked only for neighbours within a bound a little above ``gap + radius`` (its search prunes the rest):
    every distance up to the bound comes back as the unbounded query gives it, and an axis sample without one lies
    farther than the bound, where the clearance exceeds ``gap`` however it is rounded.
    """
    count = int(np.ceil(np.linalg.norm(end - start) / CLEARANCE_PITCH)) + 1
    axis = start + np.linspace(0.0, 1.0, count)[:, None] * (end - start)
    bound = (gap + radius) * (1.0 + 1e-6) + 1e-9  # beyond it the clearance exceeds gap by far more than rounding
    return float(tree.query(axis, distance_upper_bound=bound)[0].min()) - radius < gap


@register_generator("near_critical")
def sample_near_critical(rng: np.random.Generator) -> dict:
    """Draw a ``near_critical`` config: a base lesion and a 0.35-0.95 mm tube 0.25-1.4 mm below or beside it."""
    config = sample_config(BASE_GENERATORS[int(rng.integers(len(BASE_GENERATORS)))], rng)
    base = lesion_from_config(config)
    radius = 0.5 * uniform_mm(rng, 0.35, 0.95)
    gap = uniform_mm(rng, 0.25, 1.4)
    beside = bool(rng.integers(2))
    heading = rng.uniform(-np.pi, np.pi)
    surface = boundary_samples(base)
    tree = cKDTree(surface)
    deepest = surface[np.argmin(surface[:, 2])]
    centroid = surface[:, :2].mean(axis=0)
    half_length = float(np.ptp(surface[:, :2], axis=0).max()) + 3.0 * M_PER_MM
    if beside:  # along the horizontal ray from the centroid, at half the deepest depth (at least r + 0.2 mm down)
        ray = np.array([np.cos(heading), np.sin(heading), 0.0])
        origin = np.array([*centroid, min(0.5 * deepest[2], -(radius + 0.2 * M_PER_MM))])
        direction = np.array([-ray[1], ray[0], 0.0])
    else:  # straight down from the deepest point, the axis horizontal along the heading
        ray = np.array([0.0, 0.0, -1.0])
        origin = deepest.copy()
        direction = np.array([np.cos(heading), np.sin(heading), 0.0])
    low, high = 0.0, half_length  # clearance grows with the step along the ray; bisect it to the gap drawn
    for _ in range(_BISECTIONS):
        middle = 0.5 * (low + high)
        if _closer(tree, *_tube(origin + middle * ray, direction, half_length), radius, gap):
            low = middle
        else:
            high = middle
    start, end = _tube(origin + high * ray, direction, half_length)
    return {"kind": "near_critical", "lesion": config, "start": start.tolist(), "end": end.tolist(),
            "diameter": 2.0 * radius}
