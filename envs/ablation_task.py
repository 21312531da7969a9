r"""The one-pulse-per-step ablation task shared by the gymnasium and the dm_env environments.

:class:`AblationTask` wraps a :class:`~lasersim.envs.surgery.LaserSurgery` and defines,
independently of any RL API, what a step is (one pulse), what a policy sees, what an
action means and what it earns. :class:`~lasersim.envs.gym_env.LaserAblationEnv` and
:mod:`lasersim.envs.dm_env_task` only translate these into their own conventions.

Action: the incidence angles :math:`(\theta_x, \theta_y)` in radians inside the
planner's box ``[theta_lower[:2], theta_upper[:2]]``, optionally followed by an amplitude
component :math:`a \in [0, 1]` that scales the pulse depth amplitude to
:math:`L = L_G\,(a_{min} + (1 - a_{min})\,a)`. The third angle is not an action: with
:math:`v_0 = (0, 0, -1)`, :math:`\theta_z` rolls the beam about its own axis and changes
nothing (DESIGN.md), so :meth:`AblationTask.decode_action` fires
:math:`\theta_z` = the point of the box's ``[theta_lower[2], theta_upper[2]]`` nearest 0
(the default box fixes it at 0, which as an action would be a zero-width dimension).

Observation (float32, every value clipped into finite bounds), around the next
ablation centre :math:`q_c` on the current surface, on an ``n x n`` lattice of
horizontal offsets :math:`\delta \in [-r, r]^2`:

- ``height_patch_mm`` (n, n): :math:`h(q_{c,xy} + \delta) - q_{c,z}`, mm, row = y, column = x;
- ``phi_patch_mm`` (2, n, n): the signed field :math:`\phi` (> 0 target, < 0 healthy) at
  those surface points and one nominal depth :math:`L_G` below them, mm;
- ``beam`` (3,): the laser's current axis (unit vector, world frame);
- ``center_mm`` (3,): :math:`q_c` relative to the centroid of the raster, mm;
- ``progress`` (1,): pulses fired / pulses in the raster.

After the last pulse the patch is taken around the last raster centre.

Reward of a pulse (mm^3): :math:`r = V_{target} - w\,V_{overcut}`, the removed target
volume minus ``overcut_weight`` times the removed healthy volume. A pulse whose delivered
beam misses the tissue (an unreachable pose) removes nothing and earns 0; the same raster
pulse is next.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from lasersim.budget import check_budget
from lasersim.envs.firing import BeamMissError, beam_axis
from lasersim.errors import ParameterError
from lasersim.rotation import angle_between, incident_vector
from lasersim.units import MM3_PER_M3, MM_PER_M
from lasersim.validation import as_array, as_positive


HEIGHT_LIMIT_MM = 10.0
"""Bound of ``height_patch_mm`` (the tissue block is a few mm deep; larger values are clipped)."""
PHI_LIMIT_MM = 10.0
"""Bound of ``phi_patch_mm``; the field only matters within a few beam widths of the boundary."""
CENTER_LIMIT_MM = 50.0
"""Bound of ``center_mm`` (the tissue block is a few cm across)."""


@dataclass(frozen=True)
class PulseOutcome:
    """What a step did: the surgery's :class:`~lasersim.envs.surgery.PulseRecord`, or None for a miss.

    Attributes:
        index: The raster pulse the step fired (or tried to).
        record: The pulse's record; None when the delivered beam missed the tissue.
        miss: For a miss, the IK errors at the reached pose and the angle's contour cost.
    """

    index: int
    record: Any
    miss: dict[str, float] | None = None


class AblationTask:
    """Observation, action decoding and reward of one pulse per step on a shared surgery.

    Args:
        surgery: the :class:`~lasersim.envs.surgery.LaserSurgery` stepped by the task.
        overcut_weight: weight :math:`w \\ge 0` of the over-cut volume in the reward.
        control_amplitude: whether the action has a third, amplitude component in [0, 1].
        amplitude_min_fraction: :math:`a_{min} \\in (0, 1]`, the amplitude fraction at a = 0.
        patch_size: lattice nodes per side of the observation patches, >= 2.
        patch_radius: half-width r of the patches, metres.

    Raises:
        ParameterError: a negative weight, a non-positive radius or fraction, a patch below 2 x 2.
    """

    def __init__(
        self,
        surgery,
        *,
        overcut_weight: float = 5.0,
        control_amplitude: bool = False,
        amplitude_min_fraction: float = 0.25,
        patch_size: int = 9,
        patch_radius: float = 2e-3,
    ) -> None:
        weight = float(overcut_weight)
        if not np.isfinite(weight) or weight < 0.0:
            raise ParameterError(f"overcut_weight must be finite and >= 0, got {overcut_weight}")
        fraction = as_positive(amplitude_min_fraction, "amplitude_min_fraction")
        if fraction > 1.0:
            raise ParameterError(f"amplitude_min_fraction must be <= 1, got {fraction}")
        if int(patch_size) < 2:
            raise ParameterError(f"patch_size must be >= 2, got {patch_size}")
        check_budget("patch_size", patch_size, (2, int(patch_size), int(patch_size)), item_bytes=24)
        self.surgery = surgery
        self.overcut_weight = weight
        self.control_amplitude = bool(control_amplitude)
        self.amplitude_min_fraction = fraction
        self.patch_size = int(patch_size)
        self.patch_radius = as_positive(patch_radius, "patch_radius")
        offsets = np.linspace(-self.patch_radius, self.patch_radius, self.patch_size)
        ox, oy = np.meshgrid(offsets, offsets)
        self._offsets = np.column_stack((ox.ravel(), oy.ravel()))
        self._raster_centroid = np.asarray(surgery.raster, dtype=np.float64).mean(axis=0)
        theta_lower = np.asarray(surgery.theta_lower, dtype=np.float64)
        theta_upper = np.asarray(surgery.theta_upper, dtype=np.float64)
        self.theta_z = float(np.clip(0.0, theta_lower[2], theta_upper[2]))
        extra = ([0.0], [1.0]) if self.control_amplitude else ([], [])
        self.action_low = np.concatenate((theta_lower[:2], extra[0]))
        self.action_high = np.concatenate((theta_upper[:2], extra[1]))
        self._bounds = self.observation_bounds()

    # -- action ------------------------------------------------------------------------------
    @property
    def action_dim(self) -> int:
        """Length of an action: 2, or 3 with the amplitude component."""
        return self.action_low.size

    def decode_action(self, action) -> tuple[np.ndarray, float | None]:
        """Return ``(theta (3,) rad, amplitude m or None)`` for an action.

        The action is validated first (so a bad one never reaches the tissue), then
        clipped into the box.

        Raises:
            ShapeError: not numeric or not of shape (action_dim,).
            NonFiniteError: NaN or infinity in the action.
        """
        clipped = np.clip(as_array(action, "action", (self.action_dim,)), self.action_low, self.action_high)
        theta = np.array([clipped[0], clipped[1], self.theta_z])
        if not self.control_amplitude:
            return theta, None
        scale = self.amplitude_min_fraction + (1.0 - self.amplitude_min_fraction) * clipped[2]
        return theta, float(scale * self.surgery.beam.amplitude)

    def encode_theta(self, theta) -> np.ndarray:
        """Return the action (float32) that fires ``theta`` (3,) at full amplitude (theta_z is dropped)."""
        theta = as_array(theta, "theta", (3,))
        full = (1.0,) if self.control_amplitude else ()
        return np.concatenate((theta[:2], full)).astype(np.float32)

    # -- observation ---------------------------------------------------------------------------
    def observation_bounds(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Return ``name -> (low, high)`` float32 arrays of the observation's shapes."""
        n = self.patch_size

        def box(shape: tuple[int, ...], limit: float, low: float | None = None):
            low = -limit if low is None else low
            return np.full(shape, low, np.float32), np.full(shape, limit, np.float32)

        return {
            "height_patch_mm": box((n, n), HEIGHT_LIMIT_MM),
            "phi_patch_mm": box((2, n, n), PHI_LIMIT_MM),
            "beam": box((3,), 1.0),
            "center_mm": box((3,), CENTER_LIMIT_MM),
            "progress": box((1,), 1.0, low=0.0),
        }

    def aim_point(self) -> np.ndarray:
        """Return the next ablation centre on the current surface, or the last one's after the raster."""
        surgery = self.surgery
        if not surgery.done:
            return np.asarray(surgery.next_center(), dtype=np.float64)
        xy = np.asarray(surgery.raster, dtype=np.float64)[-1, :2]
        return np.array([xy[0], xy[1], surgery.tissue.height_at(xy)])

    def observation(self) -> dict[str, np.ndarray]:
        """Return a fresh observation dict (float32 arrays, clipped into :meth:`observation_bounds`)."""
        surgery = self.surgery
        n = self.patch_size
        center = self.aim_point()
        xy = center[:2] + self._offsets
        z = surgery.tissue.height_at(xy)
        surface = np.column_stack((xy, z))
        below = surface - np.array([0.0, 0.0, surgery.beam.amplitude])
        phi = surgery.tissue.field.value(np.concatenate((surface, below)))
        raw = {
            "height_patch_mm": (z - center[2]).reshape(n, n) * MM_PER_M,
            "phi_patch_mm": np.asarray(phi).reshape(2, n, n) * MM_PER_M,
            "beam": beam_axis(surgery.data, surgery.scene.laser_site_id),
            "center_mm": (center - self._raster_centroid) * MM_PER_M,
            "progress": np.array([surgery.pulse_index / surgery.n_pulses]),
        }
        return {key: np.clip(value.astype(np.float32), *self._bounds[key]) for key, value in raw.items()}

    # -- firing and reward -----------------------------------------------------------------------
    def fire(self, theta: np.ndarray, amplitude: float | None) -> PulseOutcome:
        """Fire the next pulse at a decoded action (see :meth:`decode_action`).

        A delivered beam that misses the tissue (the IK did not reach the pose and the arm
        points off the block) removes nothing: the outcome has no record, the raster pulse
        stays next, and the arm stays where the IK left it.
        """
        index = self.surgery.pulse_index
        try:
            return PulseOutcome(index, self.surgery.fire(theta, amplitude))
        except BeamMissError:
            return PulseOutcome(index, None, self._miss_info(theta))

    def _miss_info(self, theta: np.ndarray) -> dict[str, float]:
        """IK errors of the pose the arm reached, from the site itself, and the angle's contour cost."""
        surgery = self.surgery
        goal, direction = surgery.ik.target(surgery.next_center(), incident_vector(theta))
        site = surgery.scene.laser_site_id
        angle = angle_between(beam_axis(surgery.data, site), direction)
        return {
            "contour_cost_mm": surgery.contour_cost(theta) * MM_PER_M,
            "ik_position_error_mm": float(np.linalg.norm(surgery.data.site_xpos[site] - goal)) * MM_PER_M,
            "ik_angle_error_deg": float(np.degrees(angle)),
        }

    def reward(self, outcome: PulseOutcome) -> float:
        """Return :math:`V_{target} - w V_{overcut}` of a pulse, mm^3 (0 for a miss)."""
        record = outcome.record
        if record is None:
            return 0.0
        return float(record.removed_target_m3 * MM3_PER_M3 - self.overcut_weight * record.overcut_m3 * MM3_PER_M3)

    def info(self, outcome: PulseOutcome) -> dict[str, Any]:
        """Return the reward components, the paper's contour cost and the IK outcome of a pulse.

        The keys are the same for every pulse (vector envs stack them); a miss has zero
        volumes, ``beam_missed`` True, ``ik_converged`` False and NaN-free errors measured
        at the reached pose.
        """
        record = outcome.record
        if record is None:
            miss = outcome.miss
            return {
                "pulse_index": outcome.index,
                "beam_missed": True,
                "reward_removed_target": 0.0,
                "reward_overcut": 0.0,
                "removed_mm3": 0.0,
                "removed_target_mm3": 0.0,
                "overcut_mm3": 0.0,
                "contour_cost_mm": miss["contour_cost_mm"],
                "ik_converged": False,
                "ik_position_error_mm": miss["ik_position_error_mm"],
                "ik_angle_error_deg": miss["ik_angle_error_deg"],
                "beam_angle_error_deg": miss["ik_angle_error_deg"],
                "center_error_mm": 0.0,
            }
        ik = record.ik
        return {
            "pulse_index": outcome.index,
            "beam_missed": False,
            "reward_removed_target": float(record.removed_target_m3 * MM3_PER_M3),
            "reward_overcut": float(-self.overcut_weight * record.overcut_m3 * MM3_PER_M3),
            "removed_mm3": float(record.removed_m3 * MM3_PER_M3),
            "removed_target_mm3": float(record.removed_target_m3 * MM3_PER_M3),
            "overcut_mm3": float(record.overcut_m3 * MM3_PER_M3),
            "contour_cost_mm": float(record.contour_cost_m * MM_PER_M),
            "ik_converged": bool(ik.converged),
            "ik_position_error_mm": float(ik.position_error_m * MM_PER_M),
            "ik_angle_error_deg": float(np.degrees(ik.angle_error_rad)),
            "beam_angle_error_deg": float(np.degrees(record.beam_angle_error_rad)),
            "center_error_mm": float(record.center_error_m * MM_PER_M),
        }

    def reset_info(self) -> dict[str, Any]:
        """Return the info dict of a reset."""
        return {"n_pulses": int(self.surgery.n_pulses)}
