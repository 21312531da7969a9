"""Seeded lesion generators: a name-to-function registry, each drawing a lesion config from a random generator.

A generator is a function ``sample(rng: numpy.random.Generator) -> dict`` returning a lesion
config (``{"kind": ..., **fields}``, metres and radians, JSON values) that
:func:`~lasersim.lesion.lesion_from_config` builds; :func:`register_generator` files it under a
name. Every generator keeps its lesions inside :data:`FOOTPRINT_RANGE` across and
:data:`DEPTH_RANGE` deep, where the footprint is the set of columns whose boundary lies deeper
than :data:`FOOTPRINT_DEPTH` and "across" is the larger side of its bounding box. Built in
(one file each): ``bowl``, ``sloped_margin``, ``blob``, ``terraced``, ``near_critical``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from lasersim.errors import ConfigError, ParameterError
from lasersim.lesion import Lesion, lesion_from_config
from lasersim.units import M_PER_MM

Sampler = Callable[[np.random.Generator], dict]

GENERATORS: dict[str, Sampler] = {}
"""The registry: generator name -> ``sample(rng) -> lesion config``."""
FOOTPRINT_RANGE = (3.0 * M_PER_MM, 12.0 * M_PER_MM)
"""Footprint size across (larger side of its bounding box), metres."""
DEPTH_RANGE = (0.2 * M_PER_MM, 3.0 * M_PER_MM)
"""Deepest point of the boundary under the pristine surface, metres."""
FOOTPRINT_DEPTH = 0.01 * M_PER_MM
"""A column belongs to the footprint where the boundary lies deeper than this, metres (the Gaussian bowl's tails)."""
SAMPLE_ACROSS = (3.5 * M_PER_MM, 11.5 * M_PER_MM)
"""Range the generators draw "across" from: inside FOOTPRINT_RANGE by a margin for their rims, metres."""


def register_generator(name: str) -> Callable[[Sampler], Sampler]:
    """Decorator: register ``sample(rng) -> lesion config`` under ``name`` in :data:`GENERATORS`.

    Raises:
        ParameterError: ``name`` already names another generator.
    """

    def register(sample: Sampler) -> Sampler:
        if GENERATORS.get(name, sample) is not sample:
            raise ParameterError(f"lesion generator {name!r} is already registered")
        GENERATORS[name] = sample
        return sample

    return register


def sample_config(generator: str, rng: np.random.Generator) -> dict:
    """Draw one lesion config from ``generator`` with ``rng``.

    Raises:
        ConfigError: an unknown generator name.
    """
    if generator not in GENERATORS:
        raise ConfigError(f"lesion generator must be one of {sorted(GENERATORS)}, got {generator!r}")
    return GENERATORS[generator](rng)


def generate(generator: str, seed: int) -> Lesion:
    """Return the lesion ``generator`` draws from ``numpy.random.default_rng(seed)`` (bit for bit per seed)."""
    return lesion_from_config(sample_config(generator, np.random.default_rng(seed)))


def uniform_mm(rng: np.random.Generator, low_mm: float, high_mm: float, size=None):
    """Draw uniformly between two lengths given in mm; return metres (a float, or a list for ``size``)."""
    value = rng.uniform(low_mm, high_mm, size) * M_PER_MM
    return value.tolist() if size is not None else float(value)
