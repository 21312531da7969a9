r"""The lesion of a resection episode, placed on the tissue: its fields, work box, lattice and pulse budget.

A lesion is named by a spec (:func:`lesion_spec`): a test-manifest name (``"bowl_0"``), a train
seed (``"train_7"``), the path of a scan NPZ (``"lesion.npz"``) or a lesion config mapping
(``{"kind": ..., ...}``). :func:`draw_lesion` draws one of a split from a random generator.

:class:`ResectionTarget` puts it on the tissue, its tissue frame at ``top`` (the centre of the
block's pristine top surface):

- the *footprint* is the tissue grid's columns where :math:`\phi(x, y, -d_f) > 0`
  (:data:`~lasersim.lesion_generators.FOOTPRINT_DEPTH` below the surface); the *centre box* is
  its bounding box plus a margin (the action's centres);
- the signed target and critical fields are sampled once on a grid over the centre box plus a
  pulse's reach, :data:`FIELD_DEPTH` deep (the carving and the metrics use the same fields: a
  :class:`SampledLesion`);
- the *lattice* holds the nodes of a square lattice at pitch :math:`\sigma_{eq}` (the nominal
  profile's :meth:`~lasersim.beam_profile.BeamProfile.equivalent_sigma`, sigma for the Gaussian)
  over the footprint, in boustrophedon rows;
- the pulse budget is :math:`B = f\,(\lceil V / V_p\rceil + N)` with V the reachable target
  volume, :math:`V_p` one full pulse's volume (the profile's
  :meth:`~lasersim.beam_profile.BeamProfile.plane_integral`,
  :math:`2\pi\sigma^2 L_G` for the Gaussian), N the lattice sites and f the config's
  ``budget_factor`` (2: twice the volume-based minimum, plus twice the sites, since the margin
  is shaved by many shallow pulses).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lasersim.errors import ConfigError
from lasersim.lazy_import import lazy_module
from lasersim.lesion import Lesion, lesion_from_config
from lasersim.lesion_generators import FOOTPRINT_DEPTH
from lasersim.lesion_splits import SPLITS, read_manifest, train_config
from lasersim.resection_metrics import ResectionGrid
from lasersim.sdf import SignedDistanceField
from lasersim.units import MM3_PER_M3
from lasersim.validation import as_points

FIELD_DEPTH = 5e-3
"""Depth of the sampled fields, m (the deepest lesion, 3 mm, a tube below it, a margin)."""
FIELD_SPACING = 2e-4
"""Pitch of the sampled fields, m."""


def lesion_spec(spec) -> tuple[str, dict]:
    """Return (name, lesion config) of a spec (see the module docstring).

    Raises:
        ConfigError: an unknown name, a missing file or a bad config.
    """
    if isinstance(spec, Mapping):
        return str(spec.get("kind", "lesion")), dict(spec)
    if not isinstance(spec, (str, os.PathLike)):
        raise ConfigError(f"lesion must be a name, an NPZ path or a config mapping, got {type(spec).__name__}")
    text = os.fspath(spec)
    if text.endswith(".npz"):
        if not Path(text).is_file():
            raise ConfigError(f"lesion scan {text} does not exist")
        return Path(text).stem, {"kind": "scan", "path": str(Path(text).resolve())}
    if text.startswith("train_") and text[6:].isdigit():
        return text, train_config(int(text[6:]))
    entries = {entry["name"]: entry["lesion"] for entry in read_manifest()}
    if text not in entries:
        raise ConfigError(f"lesion {text!r} is neither a test lesion ({', '.join(entries)}), train_SEED nor a .npz")
    return text, entries[text]


def draw_lesion(split: str, rng: np.random.Generator) -> tuple[str, dict]:
    """Return (name, config) of a lesion of ``split`` drawn with ``rng``: a train seed, or a test-manifest entry.

    Raises:
        ConfigError: an unknown split.
    """
    if split == "train":
        return lesion_spec(f"train_{int(rng.integers(2**31 - 1))}")
    if split == "test":
        entries = read_manifest()
        entry = entries[int(rng.integers(len(entries)))]
        return entry["name"], entry["lesion"]
    raise ConfigError(f"split must be one of {list(SPLITS)}, got {split!r}")


@dataclass(frozen=True, eq=False)
class SampledLesion(Lesion):
    """A lesion whose fields are sampled grids in the world frame (what the tissue carves against).

    Its fields are read through :func:`lasersim.contour_kernel.field_values` (compiled, the floats of
    :meth:`~lasersim.sdf.SignedDistanceField.value` bit for bit, without its (8, N) temporaries): the metrics'
    column table samples them at some 10^5 points per lesion.
    """

    target: SignedDistanceField
    critical: SignedDistanceField | None = None
    _arrays: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        arrays = lazy_module("lasersim.field_kernel").field_arrays
        object.__setattr__(self, "_arrays", (arrays(self.target), None if self.critical is None else
                                             arrays(self.critical)))

    def signed_distance(self, points) -> np.ndarray:
        """Return the sampled phi at world ``points`` (N, 3), m."""
        return _field_values(points, self._arrays[0])

    def critical_distance(self, points) -> np.ndarray | None:
        """Return the sampled critical field at world ``points`` (N, 3), m, or None."""
        return None if self.critical is None else _field_values(points, self._arrays[1])

    def sampled_fields(self) -> tuple[SignedDistanceField, SignedDistanceField | None] | None:
        """Return the target and critical grids (None: no critical region); None for a subclass with distances of
        its own (its grids need not be its values)."""
        own = (type(self).signed_distance, type(self).critical_distance)
        if own != (SampledLesion.signed_distance, SampledLesion.critical_distance):
            return None
        return self.target, self.critical

    def healthy_below(self, points) -> np.ndarray:
        """Return where both fields are <= 0 at and everywhere below each of ``points`` (N, 3), (N,) bool.

        Below its box a sampled field is its bottom face's value less the distance to the box, so
        it only falls with depth: true where a point lies at or below each field's box and both
        values there are <= 0 (healthy all the way down).
        """
        points = np.asarray(points, dtype=np.float64)
        known = np.ones(len(points), dtype=bool)
        for sampled, arrays in zip((self.target, self.critical), self._arrays):
            if sampled is not None:
                known &= (points[:, 2] <= sampled.origin[2]) & (_field_values(points, arrays) <= 0.0)
        return known


def _field_values(points, arrays: tuple) -> np.ndarray:
    """:meth:`~lasersim.sdf.SignedDistanceField.value` at ``points`` (N, 3) of the field ``arrays``, compiled."""
    return lazy_module("lasersim.contour_kernel").field_values(np.ascontiguousarray(as_points(points)), *arrays)


def sample_lesion(lesion: Lesion, lower, upper, offset) -> SampledLesion:
    """Sample ``lesion``'s target and critical fields on a :data:`FIELD_SPACING` grid, its frame at ``offset``."""
    offset = np.asarray(offset, dtype=np.float64)
    target = lesion.field(lower, upper, FIELD_SPACING, offset=offset)
    critical = None
    if lesion.critical_distance(np.zeros((1, 3))) is not None:
        critical = SignedDistanceField.from_function(
            lambda p: lesion.critical_distance(p - offset), lower, upper, FIELD_SPACING)
    return SampledLesion(target, critical)


class ResectionTarget:
    """A lesion placed on a tissue grid (see the module docstring).

    Args:
        name: The lesion's name (reports).
        config: Its lesion config.
        grid_x, grid_y: The tissue grid's axes, m (world).
        pristine: (ny, nx) pristine heights, m.
        top: (3,) world centre of the pristine top surface (the lesion's frame origin).
        beam: The nominal profile (lattice pitch, pulse volume).
        margin: The centre box's margin around the footprint, m.
        reach: How far a pulse cuts from its centre, m (the fields' and metrics' margin, clipped to the grid).
        budget_factor: f of the budget.

    Raises:
        ConfigError: a bad lesion config, an empty footprint, or a centre box off the tissue.
    """

    def __init__(self, name: str, config: dict, grid_x, grid_y, pristine, top, beam, *, margin: float,
                 reach: float, budget_factor: float) -> None:
        self.name, self.config = name, dict(config)
        self.lesion = lesion_from_config(config)
        self.top = np.asarray(top, dtype=np.float64)
        gx, gy = np.meshgrid(grid_x, grid_y)
        below = np.column_stack((gx.ravel(), gy.ravel(), np.full(gx.size, -FOOTPRINT_DEPTH))) - [*self.top[:2], 0.0]
        inside = self.lesion.target_mask(below).reshape(gx.shape)
        if not inside.any():
            raise ConfigError(f"lesion {name!r} has no footprint on the tissue (no target under the surface)")
        low = np.array([gx[inside].min(), gy[inside].min()]) - margin
        high = np.array([gx[inside].max(), gy[inside].max()]) + margin
        self.box = (low, high)
        """Lower and upper (x, y) corners of the centre box, m (world)."""
        corner_low, corner_high = np.array([grid_x[0], grid_y[0]]), np.array([grid_x[-1], grid_y[-1]])
        if (low < corner_low).any() or (high > corner_high).any():
            raise ConfigError(f"lesion {name!r}: its centre box does not fit on the tissue grid")
        outer_low, outer_high = np.maximum(low - reach, corner_low), np.minimum(high + reach, corner_high)
        cols = slice(int(np.searchsorted(grid_x, outer_low[0])), int(np.searchsorted(grid_x, outer_high[0])) + 1)
        rows = slice(int(np.searchsorted(grid_y, outer_low[1])), int(np.searchsorted(grid_y, outer_high[1])) + 1)
        self.window = (rows, cols)
        """Rows and columns of the tissue grid the metrics cover."""
        surface = self.top[2]
        self.sampled = sample_lesion(
            self.lesion, [*outer_low, surface - FIELD_DEPTH], [*outer_high, surface + FIELD_SPACING], self.top)
        wx, wy = np.meshgrid(grid_x[cols], grid_y[rows])
        floor = np.asarray(pristine)[rows, cols] - FIELD_DEPTH  # the metrics table's bottom
        below = self.sampled.healthy_below(np.column_stack((wx.ravel(), wy.ravel(), floor.ravel())))
        self.grid = ResectionGrid(grid_x[cols], grid_y[rows], np.asarray(pristine)[rows, cols], self.sampled,
                                  depth=FIELD_DEPTH, healthy_below=below.reshape(floor.shape))
        """The metrics' column table over :attr:`window` (the true lesion)."""
        self.lattice = _lattice(inside, gx, gy, low, high, beam.equivalent_sigma())
        """(N, 2) lattice sites over the footprint, m (world), boustrophedon rows."""
        pulses = math.ceil(self.grid.target_mm3 / (beam.plane_integral() * MM3_PER_M3))
        self.budget = max(1, int(math.ceil(budget_factor * (pulses + len(self.lattice)))))
        """The pulse budget of an episode."""


def _lattice(inside: np.ndarray, gx: np.ndarray, gy: np.ndarray, low, high, pitch: float) -> np.ndarray:
    """Nodes at ``pitch`` centred in [low, high] whose nearest grid node is in the footprint (rows alternate)."""
    centre, half = (low + high) / 2, (high - low) / 2
    axes = [centre[k] + pitch * np.arange(-np.floor(half[k] / pitch), np.floor(half[k] / pitch) + 1) for k in (0, 1)]
    dx, dy = gx[0, 1] - gx[0, 0], gy[1, 0] - gy[0, 0]
    sites = []
    for j, y in enumerate(axes[1]):
        xs = axes[0] if j % 2 == 0 else axes[0][::-1]
        row = int(round((y - gy[0, 0]) / dy))
        sites.extend((x, y) for x in xs if inside[row, int(round((x - gx[0, 0]) / dx))])
    if not sites:  # a footprint thinner than the pitch: its centroid
        return np.array([[gx[inside].mean(), gy[inside].mean()]])
    return np.array(sites)
