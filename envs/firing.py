r"""The beam the arm actually delivers: a ray from the laser site into the tissue.

The delivered direction is the laser site's +z axis in the world,
:math:`v = R_{site}\,e_z`, and the delivered ablation centre is where the ray
:math:`p_{site} + t\,v,\ t > 0` first meets the tissue heightfield (``mujoco.mj_ray``
restricted to the tissue geom's group, static geoms included). What is carved is
what the arm delivered, not what was planned. ``data`` must be up to date
(``mj_forward`` or :func:`lasersim.envs.arm.drive_to`, which ends with one).

Without an arm (``arm="none"``, the paper's point robot) :func:`planned_beam` delivers the
planned beam exactly: the ray from a virtual laser at the stand-off point :math:`q_c - s\,v`
along the planned :math:`v` onto the tissue heightfield alone (``mujoco.mj_rayHfield``). It is
the ray the arm modes cast from a perfectly placed site, so it meets the same (triangulated)
surface they carve from; a ray rather than the bilinear centre :math:`q_c` itself, because
MuJoCo's heightfield triangles and the bilinear interpolant differ inside a non-planar cell.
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


def planned_beam(
    model: mujoco.MjModel, data: mujoco.MjData, geom_id: int, center: np.ndarray, direction: np.ndarray,
    standoff: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Ablation centre and direction of the planned beam itself, no arm (module docstring).

    Args:
        model, data: The scene (the tissue geom's frame current in ``data``).
        geom_id: Tissue heightfield geom.
        center: (3,) planned ablation centre, m.
        direction: (3,) planned unit beam direction.
        standoff: Distance of the virtual laser from ``center`` along ``-direction``, m.

    Returns:
        ``(center (3,), direction (3,))``: where the ray from ``center - standoff * direction``
        along ``direction`` meets the heightfield, m, and a copy of ``direction``.

    Raises:
        BeamMissError: The ray misses the heightfield.
    """
    origin = center - standoff * direction
    distance = mujoco.mj_rayHfield(model, data, geom_id, origin, direction)
    if distance < 0:
        raise BeamMissError(
            f"the planned beam from {np.round(origin, 4).tolist()} along {np.round(direction, 4).tolist()} "
            f"misses the tissue"
        )
    return origin + distance * direction, direction.copy()
