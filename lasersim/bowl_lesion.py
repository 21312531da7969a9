r"""The ``bowl`` generator: the paper's Gaussian bowls (:class:`~lasersim.boundaries.GaussianBowl`), any size.

It draws the depth :math:`D` and the footprint diameter :math:`F` (the disc where the bowl is
deeper than :data:`~lasersim.lesion_generators.FOOTPRINT_DEPTH` :math:`t`) and sets the width
from :math:`D e^{-(F/2)^2 / 2w^2} = t`: :math:`w = F / (2 \sqrt{2 \ln(D / t)})`.
"""

from __future__ import annotations

import numpy as np

from lasersim.lesion_generators import FOOTPRINT_DEPTH, SAMPLE_ACROSS, register_generator, uniform_mm
from lasersim.units import MM_PER_M


@register_generator("bowl")
def sample_bowl(rng: np.random.Generator) -> dict:
    """Draw a ``gaussian_bowl`` config: D 0.25-2.9 mm, footprint 3.5-11.5 mm, centre within 1.5 mm of the origin."""
    depth = uniform_mm(rng, 0.25, 2.9)
    across = uniform_mm(rng, *(MM_PER_M * np.array(SAMPLE_ACROSS)))
    width = across / (2.0 * np.sqrt(2.0 * np.log(depth / FOOTPRINT_DEPTH)))
    return {"kind": "gaussian_bowl", "depth": depth, "width": float(width), "center_xy": uniform_mm(rng, -1.5, 1.5, 2)}
