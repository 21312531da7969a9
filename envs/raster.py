"""The raster of an episode: its lattice of pulse centres, and the check that it fits the tissue and the target."""

from __future__ import annotations

import numpy as np

from lasersim.errors import ConfigError


def raster_lattice(config, top: np.ndarray) -> np.ndarray:
    """Raster centres (P, 2) in the world, boustrophedon rows, repeated per pass.

    Args:
        config: The :class:`~lasersim.envs.episode_config.EpisodeConfig` (``raster_*`` keys).
        top: (3,) centre of the tissue block's top surface, m.
    """
    half = np.array(config.raster_size) / 2
    counts = np.floor(2 * half / config.raster_spacing + 1e-9).astype(int) + 1
    axes = [(np.arange(n) - (n - 1) / 2) * config.raster_spacing for n in counts]
    xs, ys = np.meshgrid(*axes)  # row j at y = axes[1][j]
    xs[1::2] = xs[1::2, ::-1]  # boustrophedon: odd rows run backwards
    keep = np.ones(xs.shape, dtype=bool)
    if config.raster_shape == "ellipse":
        keep = (xs / max(half[0], 1e-12)) ** 2 + (ys / max(half[1], 1e-12)) ** 2 <= 1 + 1e-9
    rows = np.column_stack((xs[keep], ys[keep]))  # row-major: row by row, in firing order
    if not len(rows):
        raise ConfigError("the raster holds no pulse centre")
    centres = top[:2] + np.array(config.raster_center) + rows
    return np.tile(centres, (config.raster_passes, 1))


def check_raster(raster: np.ndarray, phi, config, beam, grid_x: np.ndarray, grid_y: np.ndarray, top: np.ndarray) -> None:
    """Raster footprints must lie on the tissue block, and its centres over the target.

    Raises:
        ConfigError: a heightfield coarser than an eighth of the footprint radius, a footprint off the tissue grid
            (``grid_x``, ``grid_y``), or a centre over healthy tissue.
    """
    pitch = max(grid_x[1] - grid_x[0], grid_y[1] - grid_y[0])
    if pitch > beam.footprint_radius() / 8:
        raise ConfigError(
            f"scene hfield_shape: the heightfield's node pitch {pitch * 1e3:.3g} mm is coarser than an eighth of a "
            f"pulse's footprint radius ({beam.footprint_radius() * 1e3 / 8:.3g} mm), so a pulse would carve too few "
            f"nodes; use more nodes"
        )
    reach = max(beam.footprint_radius(), config.contour_radius) + config.raster_jitter
    low, high = raster.min(axis=0) - reach, raster.max(axis=0) + reach
    if low[0] < grid_x[0] or low[1] < grid_y[0] or high[0] > grid_x[-1] or high[1] > grid_y[-1]:
        raise ConfigError(
            f"target outside the tissue: the raster's pulses reach x in [{low[0]:.4f}, {high[0]:.4f}] m, "
            f"y in [{low[1]:.4f}, {high[1]:.4f}] m; the tissue spans x in [{grid_x[0]:.4f}, {grid_x[-1]:.4f}], "
            f"y in [{grid_y[0]:.4f}, {grid_y[-1]:.4f}]"
        )
    surface = np.column_stack((raster, np.full(len(raster), top[2])))
    outside = phi(surface) <= 0.0
    if outside.any():
        where = np.round((raster[np.argmax(outside)] - top[:2]) * 1e3, 3).tolist()
        raise ConfigError(f"target outside the tissue: raster centre {where} mm is over healthy tissue (phi <= 0)")
