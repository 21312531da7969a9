"""The memory an episode configuration implies, checked against the budget before anything is built.

:func:`check_episode_budget` turns the size keys of an
:class:`~lasersim.envs.episode_config.EpisodeConfig` into the element counts of the arrays they
imply and checks each with :func:`lasersim.budget.check_budget` (limit
:data:`lasersim.budget.ARRAY_BUDGET_BYTES` per array):

* ``raster_size`` / ``raster_spacing`` / ``raster_passes``: the pulse centres,
  :math:`(\\lfloor s_x / p \\rfloor + 1)(\\lfloor s_y / p \\rfloor + 1)\\,n_{passes}` points of 3 float64;
* ``field_spacing``: the signed-field grid over the raster plus ``field_margin`` (and jitter) on
  each side and the heightfield's depth, :math:`n_x n_y n_z` nodes, each sampled at a 3D point;
* ``contour_spacing``: the square lattice of contour points, :math:`(2\\lfloor r / p \\rfloor + 1)^2`
  points of 3 float64.

(The planner's ``grid`` ``resolution`` and ``multistart`` ``seeds`` are checked by the planners,
``scene.hfield_shape`` by :class:`~lasersim.envs.scene.SceneConfig`, the env's ``patch_size`` by
:class:`~lasersim.envs.ablation_task.AblationTask`.)
"""

from __future__ import annotations

from lasersim.budget import check_budget

_POINT_BYTES = 24  # one 3D point of float64


def check_episode_budget(config, max_depth: float) -> None:
    """Raise :class:`~lasersim.errors.ConfigError` if a size key of ``config`` implies an array over budget.

    Args:
        config: The episode configuration (its numeric keys already validated).
        max_depth: The heightfield's depth below the surface (scene ``max_depth``), m.
    """
    sx, sy = config.raster_size
    pitch = config.raster_spacing
    check_budget("raster_size / raster_spacing / raster_passes",
                 {"raster_size": list(config.raster_size), "raster_spacing": pitch, "raster_passes": config.raster_passes},
                 (sx // pitch + 1, sy // pitch + 1, config.raster_passes), _POINT_BYTES)
    step = config.field_spacing
    border = 2 * (config.field_margin + config.raster_jitter)
    check_budget("field_spacing", step, ((sx + border) / step + 2, (sy + border) / step + 2, max_depth / step + 3),
                 _POINT_BYTES)
    side = 2 * (config.contour_radius // config.contour_spacing) + 1
    check_budget("contour_spacing", config.contour_spacing, (side, side), _POINT_BYTES)
