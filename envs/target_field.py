r"""The target region of an episode: the lesion its config names, placed on the tissue, and its signed field.

The config's ``boundary`` object is a lesion of the core registry
(:func:`lasersim.lesion.lesion_from_config`: ``kind`` plus the class's own fields):
``gaussian_bowl``, ``tilted_plane``, ``scan`` (a voxel scan NPZ) or a user's class. The
lesion lives in the tissue frame, whose origin is the centre of the block's pristine top
surface, ``top`` (``raster_center`` moves the raster in that frame; at its default (0, 0)
the raster centre is the origin, as the scan format has it); its signed field :math:`\phi` (> 0 target,
< 0 healthy) is sampled on a grid around the raster (an analytic lesion) or is the
scan's own voxel grid (:class:`lasersim.sdf.SignedDistanceField`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from lasersim.lesion import Lesion
from lasersim.sdf import SignedDistanceField


def boundary_function(lesion: Lesion, top: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    """The lesion's signed distance as a function of world points (N, 3) -> (N,), the tissue frame at ``top`` (3,)."""
    return lambda points: lesion.signed_distance(points - top)


def sample_field(lesion: Lesion, raster: np.ndarray, config, top: np.ndarray, max_depth: float) -> SignedDistanceField:
    """phi in the world on a grid covering the raster centres (P, 2), the cut depth and the margin."""
    margin = config.field_margin + config.raster_jitter
    lower = np.array([*(raster.min(axis=0) - margin), top[2] - max_depth])
    upper = np.array([*(raster.max(axis=0) + margin), top[2] + config.field_spacing])
    return lesion.field(lower, upper, config.field_spacing, offset=top)
