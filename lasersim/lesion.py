r"""Lesions: a target region in the tissue frame, and the name-to-class registry configs build them from.

A lesion is the tissue meant to go, given by a signed distance :math:`\phi` (> 0 in the
target, < 0 in healthy tissue, metres) in the *tissue frame*: x, y on the pristine
surface with the raster (or lesion) centre at the origin, z = 0 the pristine surface,
z < 0 into the tissue. Above the surface :math:`\phi > 0` (air, which a pulse never
pushes points into, counts with the target).

Every implementation is a :class:`Lesion` subclass registered under a name with
:func:`register_lesion`; :func:`lesion_from_config` builds one from a mapping whose
``kind`` is that name and whose other keys are the class's own constructor arguments
(its dataclass fields), nothing else. A lesion may also have a critical region
(:meth:`Lesion.critical_distance`, > 0 inside it). Built in: ``gaussian_bowl``
(:class:`~lasersim.boundaries.GaussianBowl`), ``tilted_plane``
(:class:`~lasersim.boundaries.SlopedMargin`) and ``scan`` (:class:`~lasersim.scan.ScanLesion`,
a voxel scan NPZ). A user adds one file::

    from dataclasses import dataclass

    import numpy as np
    from lasersim.lesion import Lesion, register_lesion

    @register_lesion("slab")
    @dataclass(frozen=True)
    class Slab(Lesion):
        depth: float

        def signed_distance(self, points):
            return np.asarray(points)[:, 2] + self.depth

and names it in a config as ``{"kind": "slab", "depth": 0.002}`` once the file is
imported, or as ``{"kind": "my_module:Slab", ...}`` (the module importable from the
working directory or ``PYTHONPATH``), which imports it.
"""

from __future__ import annotations

import importlib
import inspect
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from typing import Any, TypeVar

import numpy as np

from lasersim.errors import ConfigError, LasersimError, ParameterError
from lasersim.sdf import SignedDistanceField
from lasersim.validation import as_vector3

LesionType = TypeVar("LesionType", bound=type)

LESIONS: dict[str, type[Lesion]] = {}
"""The registry: lesion kind -> class (filled by :func:`register_lesion`)."""


class Lesion(ABC):
    """A target region in the tissue frame (see the module docstring)."""

    @abstractmethod
    def signed_distance(self, points) -> np.ndarray:
        """Return phi at tissue-frame ``points`` (N, 3), metres, (N,); > 0 in the target."""

    def target_mask(self, points) -> np.ndarray:
        """Return where ``points`` (N, 3) lie in the target, ``signed_distance(points) > 0``, (N,) bool.

        A subclass whose distance is costly overrides it with a cheaper test of the same sign.
        """
        return self.signed_distance(points) > 0.0

    def sampled_fields(self) -> tuple[SignedDistanceField, SignedDistanceField | None] | None:
        """Return the grids whose values :meth:`signed_distance` and :meth:`critical_distance` are
        (:meth:`SignedDistanceField.value` of them, bit for bit), or None (the default: an analytic lesion).

        A caller that samples many points (the resection metrics' column table) reads such a lesion's grids
        through the compiled kernels.
        """
        return None

    def critical_distance(self, points) -> np.ndarray | None:
        """Return the signed distance to the critical region at ``points`` (N, 3), metres, (N,), or None.

        > 0 inside a structure that must never be cut (a vessel, a nerve), < 0 outside; None
        (the default) when the lesion has no critical region.
        """
        return None

    def field(self, lower, upper, spacing, offset=(0.0, 0.0, 0.0)) -> SignedDistanceField:
        """Return phi on a grid from ``lower`` to ``upper`` (3,) in steps of ``spacing``, metres.

        ``lower`` and ``upper`` are in a frame where the tissue frame's origin sits at ``offset``
        (3,) (default: the tissue frame itself), and so is the returned field. This samples
        :meth:`signed_distance` at the nodes; a lesion with a grid of its own (a scan) returns that.
        """
        shift = as_vector3(offset, "offset")
        return SignedDistanceField.from_function(lambda p: self.signed_distance(p - shift), lower, upper, spacing)


def register_lesion(name: str) -> Callable[[LesionType], LesionType]:
    """Class decorator: register a :class:`Lesion` subclass under ``name`` in :data:`LESIONS`.

    Raises:
        ParameterError: ``name`` already names another class, or the class is not a Lesion.
    """

    def register(cls: LesionType) -> LesionType:
        if not (isinstance(cls, type) and issubclass(cls, Lesion)):
            raise ParameterError(f"lesion {name!r} must be a Lesion subclass, got {cls!r}")
        if LESIONS.get(name, cls) is not cls:
            raise ParameterError(f"lesion kind {name!r} is already registered to {LESIONS[name].__qualname__}")
        LESIONS[name] = cls
        return cls

    return register


def lesion_class(kind: str) -> type[Lesion]:
    """Return the class of lesion ``kind``: a registered name, or ``"module.path:ClassName"``.

    Raises:
        ConfigError: an unknown name, a module that does not import, or not a Lesion class.
    """
    if isinstance(kind, str) and kind in LESIONS:
        return LESIONS[kind]
    if not (isinstance(kind, str) and ":" in kind):
        raise ConfigError(f"boundary kind must be one of {sorted(LESIONS)} or 'module:Class', got {kind!r}")
    module_name, _, class_name = kind.partition(":")
    try:
        cls = getattr(importlib.import_module(module_name), class_name)
    except (ImportError, AttributeError, ValueError, SyntaxError) as exc:
        raise ConfigError(f"boundary kind {kind!r}: cannot import it ({exc})") from exc
    if not (isinstance(cls, type) and issubclass(cls, Lesion)):
        raise ConfigError(f"boundary kind {kind!r} is not a lasersim.lesion.Lesion subclass")
    return cls


def lesion_from_config(config: Mapping[str, Any]) -> Lesion:
    """Build a lesion from ``{"kind": name, **constructor arguments}`` (JSON values: lists for tuples).

    Raises:
        ConfigError: not a mapping, an unknown kind, missing or unknown keys (named), or a bad
            value (the class's own error, prefixed with the kind).
    """
    if not isinstance(config, Mapping) or "kind" not in config:
        raise ConfigError(f"boundary must be a JSON object with a 'kind', got {config!r}")
    kind = config["kind"]
    cls = lesion_class(kind)
    parameters = inspect.signature(cls).parameters.values()
    keys = {p.name for p in parameters if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}
    required = {p.name for p in parameters if p.name in keys and p.default is p.empty}
    given = set(config) - {"kind"}
    missing, unknown = sorted(required - given), sorted(given - keys)
    if missing or unknown:
        raise ConfigError(
            f"boundary {kind!r} takes keys {sorted(keys)} (required {sorted(required)}); "
            f"missing {missing}, unknown {unknown}"
        )
    try:
        return cls(**{key: config[key] for key in given})
    except (LasersimError, TypeError, ValueError) as exc:
        raise ConfigError(f"boundary {kind!r}: {exc}") from exc
