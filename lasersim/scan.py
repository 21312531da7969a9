r"""Lesions from voxel scans: the NPZ format, its reader and writer, and the ``scan`` lesion.

An NPZ file holds (metres, tissue frame of :mod:`lasersim.lesion`):

- ``target``: bool (nx, ny, nz), True = tissue to remove;
- ``critical`` (optional): bool, the same shape, structures that must never be cut
  (disjoint from ``target``);
- ``spacing``: (3,) voxel pitch along x, y, z, finite and > 0;
- ``origin``: (3,) centre of voxel (0, 0, 0), finite.

Voxel centres are grid nodes: voxel (i, j, k) sits at ``origin + (i, j, k) * spacing``.
The grid should reach the pristine surface z = 0; voxels whose centre lies above it are
air and count with the target side of the field (as for the analytic boundaries), so
:math:`\phi > 0` over the tissue. At most :data:`MAX_SCAN_VOXELS` voxels: the signed field
of a scan holds a few float64 copies of the grid while it is built.

The signed field is :meth:`lasersim.sdf.SignedDistanceField.from_mask` of that mask;
outside the scanned box :math:`\phi` falls off as the field's outside policy says (tissue
the scan did not see is presumed healthy). In an episode config a scan is
``{"kind": "scan", "path": "lesion.npz"}``; a relative ``path`` is relative to the config
file when the config is read from JSON, else to the working directory; the tissue frame's
origin is the centre of the block's top surface, where the raster is centred unless the
config's ``raster_center`` moves it.
"""

from __future__ import annotations

import os
import zipfile
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from lasersim.errors import ConfigError
from lasersim.lesion import Lesion, register_lesion
from lasersim.output_folder import staged_file
from lasersim.sdf import SignedDistanceField
from lasersim.validation import as_vector3

MAX_SCAN_VOXELS = 1 << 24
"""Largest scan accepted, voxels (256^3; its field takes about 1.5 s and under 1 GB to build)."""
SCAN_KEYS = ("target", "critical", "spacing", "origin")
"""The arrays of a scan NPZ (``critical`` optional)."""
_AIR_TOLERANCE = 1e-6  # a voxel centre more than this fraction of h_z above z = 0 is air


@dataclass(frozen=True, eq=False)
class LesionScan:
    """A voxel scan of a lesion, validated (see the module docstring for the format).

    Args:
        target: (nx, ny, nz) bool, True = tissue to remove.
        spacing: (3,) voxel pitch, metres, > 0.
        origin: (3,) centre of voxel (0, 0, 0), metres.
        critical: None or a bool array shaped like ``target``, disjoint from it.
        source: where the scan came from, for error messages.

    Raises:
        ConfigError: naming the key: a wrong dtype or shape, a non-finite or non-positive
            spacing, too many voxels, a critical mask overlapping the target, or a target
            with no boundary (every voxel on one side, air counted as target).
    """

    target: np.ndarray
    spacing: np.ndarray
    origin: np.ndarray
    critical: np.ndarray | None = None
    source: str = "scan"

    def __post_init__(self) -> None:
        target = _mask(self.target, "target", self.source)
        critical = None if self.critical is None else _mask(self.critical, "critical", self.source)
        if critical is not None and critical.shape != target.shape:
            raise ConfigError(f"{self.source}: 'critical' has shape {critical.shape}, 'target' {target.shape}")
        if critical is not None and (critical & target).any():
            raise ConfigError(f"{self.source}: 'critical' overlaps 'target' in {int((critical & target).sum())} voxels")
        spacing = _vector(self.spacing, "spacing", self.source)
        if (spacing <= 0.0).any():
            raise ConfigError(f"{self.source}: 'spacing' must be > 0 along every axis, got {spacing.tolist()}")
        origin = _vector(self.origin, "origin", self.source)
        for name, value in (("target", target), ("critical", critical), ("spacing", spacing), ("origin", origin)):
            if value is not None:
                value.setflags(write=False)
            object.__setattr__(self, name, value)
        mask = self.field_mask
        if mask.all() or not mask.any():
            side = "target (air above z = 0 counts as target)" if mask.all() else "healthy"
            raise ConfigError(f"{self.source}: 'target' has no boundary: every voxel is {side}")

    @property
    def field_mask(self) -> np.ndarray:
        """The mask the field is built from: ``target`` or air (voxel centre above z = 0), (nx, ny, nz)."""
        z = self.origin[2] + self.spacing[2] * np.arange(self.target.shape[2])
        return self.target | (z > _AIR_TOLERANCE * self.spacing[2])

    def field(self) -> SignedDistanceField:
        """The signed field of :attr:`field_mask` on the scan's grid, tissue frame."""
        return SignedDistanceField.from_mask(self.field_mask, self.spacing, self.origin)


def _mask(value, key: str, source: str) -> np.ndarray:
    array = np.asarray(value)
    if array.dtype != np.bool_:
        raise ConfigError(f"{source}: '{key}' must be a bool array, got dtype {array.dtype}")
    if array.ndim != 3 or min(array.shape) < 2:
        raise ConfigError(f"{source}: '{key}' must be 3D with at least 2 voxels per axis, got shape {array.shape}")
    if array.size > MAX_SCAN_VOXELS:
        raise ConfigError(f"{source}: '{key}' has {array.size} voxels, more than the {MAX_SCAN_VOXELS} allowed")
    return np.array(array)  # an own copy, made read-only by the caller


def _vector(value, key: str, source: str) -> np.ndarray:
    array = np.asarray(value)
    if array.dtype.kind not in "iuf":
        raise ConfigError(f"{source}: '{key}' must be numeric, got dtype {array.dtype}")
    try:
        return as_vector3(array, key).copy()
    except ValueError as exc:  # ShapeError, NonFiniteError
        raise ConfigError(f"{source}: {exc}") from exc


def _check_header(archive: zipfile.ZipFile, key: str, source: str) -> None:
    """Reject an array too large for its key from its .npy header alone (nothing is allocated)."""
    try:
        with archive.open(f"{key}.npy") as handle:
            version = np.lib.format.read_magic(handle)
            read = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
            shape, _, _ = read(handle)
    except (KeyError, ValueError, OSError) as exc:
        raise ConfigError(f"{source}: '{key}' is not a readable .npy array ({exc})") from exc
    limit = MAX_SCAN_VOXELS if key in ("target", "critical") else 3
    if int(np.prod(shape, dtype=np.float64)) > limit:
        raise ConfigError(f"{source}: '{key}' has shape {shape}, more than the {limit} values allowed")


def load_scan(path: str | os.PathLike) -> LesionScan:
    """Read a scan NPZ (see the module docstring).

    Raises:
        ConfigError: an unreadable or non-NPZ file, a missing or unknown key, or any check of
            :class:`LesionScan`, naming the key.
    """
    source = f"scan {os.fspath(path)}"
    try:
        archive = zipfile.ZipFile(path)
    except (OSError, zipfile.BadZipFile) as exc:
        raise ConfigError(f"cannot read {source}: {getattr(exc, 'strerror', None) or exc}") from exc
    with archive:
        keys = {name.removesuffix(".npy") for name in archive.namelist()}
        missing = sorted({"target", "spacing", "origin"} - keys)
        unknown = sorted(keys - set(SCAN_KEYS))
        if missing or unknown:
            raise ConfigError(f"{source}: needs keys {list(SCAN_KEYS)} (critical optional); "
                              f"missing {missing}, unknown {unknown}")
        for key in keys:
            _check_header(archive, key, source)
    arrays = {}
    with np.load(path, allow_pickle=False) as npz:
        for key in keys:
            try:
                arrays[key] = npz[key]
            except ValueError as exc:  # object arrays need pickles
                raise ConfigError(f"{source}: '{key}' cannot be read: {exc}") from exc
    return LesionScan(arrays["target"], arrays["spacing"], arrays["origin"], arrays.get("critical"), source)


def save_scan(path: str | os.PathLike, target, spacing, origin, critical=None) -> None:
    """Write a scan NPZ (compressed), whole or not at all: checked first, then written beside and renamed.

    Raises:
        ConfigError: the arrays fail a check of :class:`LesionScan` (nothing is written).
    """
    scan = LesionScan(target, spacing, origin, critical, f"scan {os.fspath(path)}")
    arrays = {"target": scan.target, "spacing": scan.spacing, "origin": scan.origin}
    if scan.critical is not None:
        arrays["critical"] = scan.critical
    with staged_file(path, binary=True) as stream:
        np.savez_compressed(stream, **arrays)


@register_lesion("scan")
@dataclass(frozen=True)
class ScanLesion(Lesion):
    """The lesion of a scan NPZ at ``path`` (read at construction; its field built on first use).

    Args:
        path: the NPZ file; relative to the working directory (episode configs read from
            JSON resolve it against the config file's folder first).
    """

    path: str
    scan: LesionScan = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.path, (str, os.PathLike)):
            raise ConfigError(f"scan path must be a string, got {type(self.path).__name__}")
        object.__setattr__(self, "scan", load_scan(self.path))

    @cached_property
    def signed_field(self) -> SignedDistanceField:
        """:meth:`LesionScan.field` of the scan, built once."""
        return self.scan.field()

    def signed_distance(self, points) -> np.ndarray:
        """Return phi of the scan's field at tissue-frame ``points`` (N, 3), metres, (N,)."""
        return self.signed_field.value(points)

    @cached_property
    def critical_field(self) -> SignedDistanceField | None:
        """The signed field of the scan's ``critical`` mask (> 0 inside), built once; None without one."""
        critical = self.scan.critical
        if critical is None or not critical.any():
            return None
        return SignedDistanceField.from_mask(critical, self.scan.spacing, self.scan.origin)

    def critical_distance(self, points) -> np.ndarray | None:
        """Return the critical mask's signed field at tissue-frame ``points`` (N, 3), metres, or None."""
        return None if self.critical_field is None else self.critical_field.value(points)

    def field(self, lower, upper, spacing, offset=(0.0, 0.0, 0.0)) -> SignedDistanceField:
        """Return the scan's own field moved to where the tissue frame's origin is ``offset`` (3,).

        ``lower``, ``upper`` and ``spacing`` are ignored: the scan's voxel grid is the field's grid
        (resampling would only blur it); outside it the field's outside policy applies.
        """
        own = self.signed_field
        return SignedDistanceField(own.values, own.origin + as_vector3(offset, "offset"), own.spacing)
