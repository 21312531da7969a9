r"""Procedure time of a resection (ours): the arm's moves at its joints' speed limits plus the laser's firing.

The paper times no procedure, so this is our estimate, in seconds:

.. math:: T = \sum_{k=1}^{n} \max_j \frac{|q_{k,j} - q_{k-1,j}|}{\dot q_j^{\max}} + n \, t_{\mathrm{fire}},

over the joint configurations :math:`q_0` (before the first pulse) ... :math:`q_n` (at each of the
:math:`n` pulses), with :math:`\dot q_j^{\max}` the URDF's ``<limit velocity>`` of joint :math:`j`
(the UR5's 3.15 rad/s) and :math:`t_{\mathrm{fire}}` = :data:`FIRING_S` per pulse. Each move is
taken as a synchronous point-to-point move with the slowest joint at full speed and no
acceleration phase, so the move time is a lower bound on what a real controller would take; it is
there to price a plan's pulse count and travel, not to predict a clinical duration. Without an arm
(``arm="none"``) the joints never move and :math:`T` is the firing time alone.
"""

from __future__ import annotations

import xml.etree.ElementTree as ElementTree

import numpy as np

from lasersim.envs.robots import RobotSpec
from lasersim.envs.robots.loading import urdf_path
from lasersim.errors import ConfigError

FIRING_S = 0.1
"""Assumed firing time of one pulse, s (ours: the paper gives no pulse duration)."""


def joint_speed_limits(spec: RobotSpec) -> np.ndarray:
    """Return the URDF's ``<limit velocity>`` of each of ``spec.joints``, rad/s.

    Raises:
        ConfigError: A joint is missing from the URDF or has no positive velocity limit.
    """
    joints = {joint.get("name"): joint for joint in ElementTree.parse(urdf_path(spec)).getroot().findall("joint")}
    limits = []
    for name in spec.joints:
        limit = joints[name].find("limit") if name in joints else None
        speed = float(limit.get("velocity", "nan")) if limit is not None else float("nan")
        if not speed > 0.0:
            raise ConfigError(f"robot {spec.name!r}: joint {name!r} has no positive <limit velocity> in its URDF")
        limits.append(speed)
    return np.array(limits)


def procedure_time_s(joint_path: np.ndarray, speed_limits: np.ndarray, n_pulses: int,
                     firing_s: float = FIRING_S) -> float:
    """Return :math:`T` of the module docstring for ``joint_path`` (n_moves + 1, n_joints), rad, s."""
    moves = np.abs(np.diff(np.asarray(joint_path, dtype=np.float64), axis=0)) / speed_limits
    return float(moves.max(axis=1, initial=0.0).sum() + n_pulses * firing_s)


__all__ = ["FIRING_S", "joint_speed_limits", "procedure_time_s"]
