r"""The beam the arm actually delivers: a ray from the laser site into the tissue.

The delivered direction is the laser site's +z axis in the world,
:math:`v = R_{site}\,e_z`, and the delivered ablation centre is where the ray
:math:`p_{site} + t\,v,\ t > 0` first meets the tissue heightfield (``mujoco.mj_ray``
restricted to the tissue geom's group, static geoms included). What is carved is
what the arm delivered, not what was planned. ``data`` must be up to date
(``mj_forward`` or :func:`lasersim.envs.arm.drive_to`, which ends with one).
"""

from __future__ import annotations

import mujoco
import numpy as np

from lasersim.errors import LasersimError, ParameterError


class BeamMissError(LasersimError):
    """The beam from the laser site does not hit the tissue."""


def beam_axis(data: mujoco.MjData, site_id: int) -> np.ndarray:
    """The laser site's +z axis in the world, :math:`R_{site}\\,e_z`: the beam direction, (3,) (a copy)."""
    return data.site_xmat[site_id].reshape(3, 3)[:, 2].copy()


def delivered_beam(
    model: mujoco.MjModel, data: mujoco.MjData, site_id: int, geom_id: int
) -> tuple[np.ndarray, np.ndarray]:
    """Ablation centre and direction the laser at ``site_id`` delivers onto ``geom_id``.

    Args:
        model, data: The scene, kinematics current.
        site_id: Laser site (+z = beam).
        geom_id: Tissue geom (the heightfield); only its geom group is ray-cast.

    Returns:
        ``(center (3,), direction (3,))``: world hit point, m, and unit beam direction.

    Raises:
        BeamMissError: The ray misses the tissue geom (or hits something else first
            in its group).
    """
    if not 0 <= site_id < model.nsite:
        raise ParameterError(f"site_id {site_id} out of range (model has {model.nsite})")
    if not 0 <= geom_id < model.ngeom:
        raise ParameterError(f"geom_id {geom_id} out of range (model has {model.ngeom})")
    origin = data.site_xpos[site_id].copy()
    direction = beam_axis(data, site_id)
    groups = np.zeros(mujoco.mjNGROUP, dtype=np.uint8)
    groups[model.geom_group[geom_id]] = 1
    hit = np.array([-1], dtype=np.int32)
    distance = mujoco.mj_ray(model, data, origin, direction, groups, 1, -1, hit)
    if hit[0] != geom_id or distance < 0:
        raise BeamMissError(
            f"the beam from {np.round(origin, 4).tolist()} along {np.round(direction, 4).tolist()} "
            f"misses the tissue"
        )
    return origin + distance * direction, direction
