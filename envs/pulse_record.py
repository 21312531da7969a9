"""What one fired pulse did: :class:`PulseRecord`, planned versus delivered beam, volumes, IK, timings."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lasersim.planners.beam_ik import IKResult
from lasersim.rotation import angle_between
from lasersim.tissue import PulseVolumes


@dataclass(frozen=True)
class PulseRecord:
    """What one :meth:`LaserSurgery.fire` did (SI units; world frame).

    ``volumes`` are the pulse's removed, target and over-cut volumes (m^3, with ``*_mm3``
    properties). ``timings`` holds ``plan_s`` (the policy's time to choose the pulse, as
    passed to :meth:`LaserSurgery.fire`; 0 without one),
    ``contour_s`` (the paper's contour cost of the fired angle), ``ik_s``, ``settle_s`` (physics
    drive, or the kinematic set) and ``ablate_s`` (ray cast, carving, heightfield write-back and
    upload; split into ``ray_s``, ``carve_s`` (:meth:`~lasersim.tissue.TissueState.predict_pulse`:
    the new heights and the volumes) and ``write_s`` (commit, write-back, upload)), seconds. A pulse
    fired on the batched path (:class:`~lasersim.envs.pulse_batch.PulseBatch`: by default the
    ablation and vector envs' Gaussian pulses with ``arm="none"`` or ``"kinematic"``) carries no
    per-stage timings: every entry is 0.0, its step being timed only as a whole (``lasersim bench
    env``). A pulse of the resection task's compiled path (:mod:`~lasersim.envs.resection_pulse`: by
    default its Gaussian pulses with ``arm="none"`` or ``"kinematic"``) has ``contour_s`` 0.0: its
    contour cost is computed inside the compiled carve, so its time lies in ``carve_s`` and
    ``ablate_s`` (which :mod:`~lasersim.envs.metrics` and ``pulses.csv`` report). ``settle_steps``
    physics steps were taken and ``settled`` tells whether the arm met
    :func:`~lasersim.envs.arm.drive_to`'s settle criterion within ``EpisodeConfig.settle_steps``
    (always True for the kinematic arm). ``window`` (row slice, column slice of the tissue grid)
    holds every node the pulse changed (:attr:`~lasersim.tissue.PulseResult.window`).
    """

    index: int
    planned_theta: np.ndarray
    planned_direction: np.ndarray
    delivered_direction: np.ndarray
    planned_center: np.ndarray
    delivered_center: np.ndarray
    ik: IKResult
    volumes: PulseVolumes
    contour_cost_m: float
    settle_steps: int
    settled: bool
    timings: dict[str, float]
    window: tuple[slice, slice] = (slice(0, 0), slice(0, 0))

    @property
    def beam_angle_error_rad(self) -> float:
        """Angle between the delivered and the planned beam, rad."""
        return angle_between(self.delivered_direction, self.planned_direction)

    @property
    def tilt_rad(self) -> float:
        """Angle of the planned beam from straight down, :math:`\\arccos(-v_z)`, rad."""
        return float(np.arccos(np.clip(-self.planned_direction[2], -1.0, 1.0)))

    @property
    def center_error_m(self) -> float:
        """Distance of the delivered from the planned ablation centre, m."""
        return float(np.linalg.norm(self.delivered_center - self.planned_center))
