r"""The target region of an episode: the boundary named by the config, and its signed field sampled on a grid.

The target is the tissue above an obstacle boundary (:mod:`lasersim.boundaries`' Gaussian
bowl, or a tilted plane), as a signed field :math:`\phi` (> 0 target, < 0 healthy)
sampled on a grid around the raster (:class:`lasersim.sdf.SignedDistanceField`).
"""

from __future__ import annotations

import numpy as np

from lasersim.boundaries import GaussianBowl, SlopedMargin
from lasersim.errors import ConfigError, LasersimError
from lasersim.sdf import SignedDistanceField
from lasersim.validation import as_array

_BOUNDARY_KEYS = {
    "gaussian_bowl": {"kind", "depth", "width", "center"},
    "tilted_plane": {"kind", "slope", "azimuth", "offset", "floor"},
}
_OPTIONAL_BOUNDARY_KEYS = {"floor"}


def check_boundary(boundary) -> None:
    """Check the config's ``boundary`` object: a known ``kind`` and exactly its keys.

    Raises:
        ConfigError: an unknown kind, a missing or an unknown key.
    """
    kind = boundary.get("kind") if isinstance(boundary, dict) else None
    if kind not in _BOUNDARY_KEYS:
        raise ConfigError(f"boundary kind must be one of {sorted(_BOUNDARY_KEYS)}, got {kind!r}")
    missing = _BOUNDARY_KEYS[kind] - set(boundary) - _OPTIONAL_BOUNDARY_KEYS
    unknown = set(boundary) - _BOUNDARY_KEYS[kind]
    if missing or unknown:
        raise ConfigError(
            f"boundary {kind!r} needs keys {sorted(_BOUNDARY_KEYS[kind])}; "
            f"missing {sorted(missing)}, unknown {sorted(unknown)}"
        )


def boundary_function(boundary: dict, top: np.ndarray):
    """The boundary's signed distance, a function of world points (N, 3) -> (N,)."""
    try:
        if boundary["kind"] == "tilted_plane":
            keys = ("slope", "azimuth", "offset")
            slope, azimuth, offset = (float(boundary[key]) for key in keys)
            floor = float(boundary.get("floor", 0.0))
            return SlopedMargin(slope, azimuth, offset, floor, tuple(top[:2]), float(top[2])).signed_distance
        center = top[:2] + as_array(boundary["center"], "boundary center", (2,))
        bowl = GaussianBowl(float(boundary["depth"]), float(boundary["width"]), tuple(center), float(top[2]))
    except (LasersimError, TypeError, ValueError) as exc:
        raise ConfigError(f"bad {boundary['kind']} boundary {boundary}: {exc}") from exc
    return bowl.signed_distance


def sample_field(phi, raster: np.ndarray, config, top: np.ndarray, max_depth: float) -> SignedDistanceField:
    """phi sampled on a grid covering the raster centres (P, 2), the cut depth and the margin."""
    margin = config.field_margin + config.raster_jitter
    lower = np.array([*(raster.min(axis=0) - margin), top[2] - max_depth])
    upper = np.array([*(raster.max(axis=0) + margin), top[2] + config.field_spacing])
    return SignedDistanceField.from_function(phi, lower, upper, config.field_spacing)
