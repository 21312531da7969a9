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

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from lasersim.envs.firing import BeamMissError, beam_axis
from lasersim.envs.task_config import AblationTaskConfig, task_config
from lasersim.errors import ParameterError
from lasersim.policy import PulseCommand
from lasersim.rotation import angle_between, incident_vector
from lasersim.tissue import PulseVolumes
from lasersim.units import MM3_PER_M3, MM_PER_M
from lasersim.validation import as_array

_NO_VOLUMES = PulseVolumes(0.0, 0.0, 0.0)


HEIGHT_LIMIT_MM = 10.0
"""Bound of ``height_patch_mm`` (the tissue block is a few mm deep; larger values are clipped)."""
PHI_LIMIT_MM = 10.0
"""Bound of ``phi_patch_mm``; the field only matters within a few beam widths of the boundary."""
CENTER_LIMIT_MM = 50.0
"""Bound of ``center_mm`` (the tissue block is a few cm across)."""


@dataclass(frozen=True)
class PulseOutcome:
    """What a step did: the command fired and the surgery's :class:`~lasersim.envs.surgery.PulseRecord`, or None for a miss.

    Attributes:
        index: The raster pulse the step fired (or tried to).
        command: The :class:`~lasersim.policy.PulseCommand` fired.
        record: The pulse's record; None when the delivered beam missed the tissue.
        miss: For a miss, the IK errors at the reached pose and the angle's contour cost.
    """

    index: int
    command: PulseCommand
    record: Any
    miss: dict[str, float] | None = None


class AblationTask:
    """Observation, action decoding and reward of one pulse per step on a shared surgery.

    Args:
        surgery: the :class:`~lasersim.envs.surgery.LaserSurgery` stepped by the task.
        config: the task's options, as :func:`~lasersim.envs.task_config.task_config` takes
            them (an :class:`~lasersim.envs.task_config.AblationTaskConfig`, a mapping, or
            None for the defaults).

    Raises:
        ConfigError: an unknown option.
        ParameterError: a bad option value (named in the message).
    """

    def __init__(self, surgery, config: AblationTaskConfig | Mapping[str, Any] | None = None) -> None:
        self.config = task_config(config)
        self.surgery = surgery
        self.overcut_weight = self.config.overcut_weight
        self.control_amplitude = self.config.control_amplitude
        self.amplitude_min_fraction = self.config.amplitude_min_fraction
        self.patch_size = self.config.patch_size
        self.patch_radius = self.config.patch_radius
        offsets = np.linspace(-self.patch_radius, self.patch_radius, self.patch_size)
        ox, oy = np.meshgrid(offsets, offsets)
        self._offsets = np.column_stack((ox.ravel(), oy.ravel()))
        self._raster_centroid = np.asarray(surgery.raster, dtype=np.float64).mean(axis=0)
        self.theta_lower = np.asarray(surgery.theta_lower, dtype=np.float64)
        self.theta_upper = np.asarray(surgery.theta_upper, dtype=np.float64)
        self.theta_z = float(np.clip(0.0, self.theta_lower[2], self.theta_upper[2]))
        extra = ([0.0], [1.0]) if self.control_amplitude else ([], [])
        self.action_low = np.concatenate((self.theta_lower[:2], extra[0]))
        self.action_high = np.concatenate((self.theta_upper[:2], extra[1]))
        self._bounds = self.observation_bounds()
        self._reset_observation: tuple | None = None  # (tissue, raster, numbers, the observation): reset_observation

    # -- action ------------------------------------------------------------------------------
    @property
    def action_dim(self) -> int:
        """Length of an action: 2, or 3 with the amplitude component."""
        return self.action_low.size

    def decode_action(self, action) -> PulseCommand:
        """Return the :class:`~lasersim.policy.PulseCommand` an action stands for.

        The action is validated first (so a bad one never reaches the tissue), then
        clipped into the box.

        Raises:
            ShapeError: not numeric or not of shape (action_dim,).
            NonFiniteError: NaN or infinity in the action.
            ParameterError: a complex action.
        """
        return self._decode(action, (self.action_dim,))[0]

    def decode_actions(self, actions) -> list[PulseCommand]:
        """Return :meth:`decode_action` of each row of ``actions`` (N, action_dim), checked and clipped in one call.

        Raises:
            ShapeError, NonFiniteError, ParameterError: as :meth:`decode_action`, for any row.
        """
        return self._decode(actions, (None, self.action_dim))

    def decode_action_arrays(self, actions) -> tuple[np.ndarray, np.ndarray | None]:
        """The angles (N, 3) and amplitudes (N,) (None without the amplitude component) of ``actions`` (N, action_dim).

        The numbers of :meth:`decode_actions`' commands, without a command object per row (the batched envs).

        Raises:
            ShapeError, NonFiniteError, ParameterError: as :meth:`decode_action`, for any row.
        """
        return self._arrays(actions, (None, self.action_dim))

    def _arrays(self, actions, shape: tuple) -> tuple[np.ndarray, np.ndarray | None]:
        """The checked, clipped angles and amplitudes of ``actions`` of ``shape`` (one action, or rows of them)."""
        if np.iscomplexobj(actions):
            raise ParameterError("action must be real, got a complex array")
        if type(actions) is np.ndarray and actions.dtype == np.float32 and actions.ndim == 1:
            actions = actions.astype(np.float64)  # exact; as_array's fast path takes a float64 vector (a gym action)
        # np.minimum(np.maximum()): np.clip's values for a finite action, without its wrapper's cost
        clipped = np.minimum(np.maximum(as_array(actions, "action", shape), self.action_low), self.action_high)
        rows = clipped.reshape(-1, self.action_dim)
        thetas = np.empty((len(rows), 3))
        thetas[:, :2], thetas[:, 2] = rows[:, :2], self.theta_z
        if not self.control_amplitude:
            return thetas, None
        low = self.amplitude_min_fraction
        return thetas, (low + (1.0 - low) * rows[:, 2]) * self.surgery.beam.amplitude

    def _decode(self, actions, shape: tuple) -> list[PulseCommand]:
        """The commands of ``actions`` of ``shape`` (one action, or rows of them), checked first."""
        thetas, amplitudes = self._arrays(actions, shape)
        if amplitudes is None:
            return [PulseCommand(theta) for theta in thetas]
        return [PulseCommand(theta, amplitude) for theta, amplitude in zip(thetas, amplitudes.tolist())]

    def command(self, action) -> PulseCommand:
        """The command of a step: a policy's :class:`~lasersim.policy.PulseCommand` (its angle clipped into the box), or an action.

        Raises:
            ShapeError, NonFiniteError, ParameterError: a bad action (see :meth:`decode_action`).
        """
        if isinstance(action, PulseCommand):
            theta = np.clip(action.theta, self.theta_lower, self.theta_upper)
            return PulseCommand(theta, action.amplitude, action.center)
        return self.decode_action(action)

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
        return self.clip_observation(self.observation_parts())

    def reset_observation(self) -> dict[str, np.ndarray]:
        """Return :meth:`observation` after a reset (fresh arrays): at the pristine tissue's first pulse it is made
        once per tissue, raster, nominal amplitude and laser axis (the values it is a function of there) and copied.
        """
        surgery = self.surgery
        tissue = surgery.tissue
        if surgery.pulse_index or tissue.n_pulses or tissue.changed_window is not None:  # not a pristine start
            return self.observation()
        numbers = (surgery.beam.amplitude, *surgery.laser_axis().tolist())
        cached = self._reset_observation
        if cached is None or cached[0] is not tissue or cached[1] is not surgery.raster or cached[2] != numbers:
            cached = self._reset_observation = (tissue, surgery.raster, numbers, self.observation())
        return {name: value.copy() for name, value in cached[3].items()}

    def clip_observation(self, parts: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Return :meth:`observation_parts` (or a stack of them along a leading axis) as float32, clipped into the bounds."""
        bounds = self._bounds  # np.minimum(np.maximum()): np.clip's values, without its wrapper's cost
        return {key: np.minimum(np.maximum(value.astype(np.float32), bounds[key][0]), bounds[key][1])
                for key, value in parts.items()}

    def observation_parts(self) -> dict[str, np.ndarray]:
        """Return the observation's values before the float32 cast and the clipping (float64, fresh arrays)."""
        surgery = self.surgery
        n = self.patch_size
        center = self.aim_point()
        z, phi = surgery.tissue.surface_patch(center[:2], self._offsets, surgery.beam.amplitude)
        return {
            "height_patch_mm": (z - center[2]).reshape(n, n) * MM_PER_M,
            "phi_patch_mm": np.asarray(phi).reshape(2, n, n) * MM_PER_M,
            "beam": surgery.laser_axis(),
            "center_mm": (center - self._raster_centroid) * MM_PER_M,
            "progress": np.array([surgery.pulse_index / surgery.n_pulses]),
        }

    # -- firing and reward -----------------------------------------------------------------------
    def fire(self, command: PulseCommand) -> PulseOutcome:
        """Fire the next pulse as commanded (see :meth:`command`).

        A delivered beam that misses the tissue (the IK did not reach the pose and the arm
        points off the block) removes nothing: the outcome has no record, the raster pulse
        stays next, and the arm stays where the IK left it.
        """
        index = self.surgery.pulse_index
        try:
            record = self.surgery.fire_command(command, contour_cost=self.config.contour_cost)
            return PulseOutcome(index, command, record)
        except BeamMissError:
            return PulseOutcome(index, command, None, self._miss_info(command))

    def transition(self, command: PulseCommand) -> tuple[PulseOutcome, float, bool, dict[str, Any]]:
        """Fire ``command`` (:meth:`fire`); return the outcome, its reward, whether the raster is done, and the info."""
        outcome = self.fire(command)
        reward, reward_info = self.reward(outcome)
        return outcome, reward, bool(self.surgery.done), self.info(outcome, reward_info)

    def _miss_info(self, command: PulseCommand) -> dict[str, float]:
        """IK errors of the pose the arm reached, from the site itself (0 without an arm), and the angle's contour cost."""
        surgery = self.surgery
        cost = {"contour_cost_mm": surgery.contour_cost(command.theta, command.center) * MM_PER_M
                } if self.config.contour_cost else {}
        if surgery.arm == "none":
            return {**cost, "ik_position_error_mm": 0.0, "ik_angle_error_deg": 0.0}
        goal, direction = surgery.ik.target(surgery.pulse_center(command.center), incident_vector(command.theta))
        site = surgery.scene.laser_site_id
        angle = angle_between(beam_axis(surgery.data, site), direction)
        return {
            **cost,
            "ik_position_error_mm": float(np.linalg.norm(surgery.data.site_xpos[site] - goal)) * MM_PER_M,
            "ik_angle_error_deg": float(np.degrees(angle)),
        }

    def reward(self, outcome: PulseOutcome) -> tuple[float, dict[str, float]]:
        """Return the reward :math:`V_{target} - w V_{overcut}` of a pulse (mm^3; 0 for a miss) and its components.

        The components (``reward_removed_target``, ``reward_overcut``) sum to the reward, as
        gymnasium's MuJoCo v5 envs' ``_get_rew`` returns them.
        """
        volumes = _NO_VOLUMES if outcome.record is None else outcome.record.volumes
        components = {
            "reward_removed_target": float(volumes.removed_target_mm3),
            "reward_overcut": float(-self.overcut_weight * volumes.overcut * MM3_PER_M3),
        }
        return components["reward_removed_target"] + components["reward_overcut"], components

    def info(self, outcome: PulseOutcome, reward_info: dict[str, float]) -> dict[str, Any]:
        """Return the reward components, the volumes, the paper's contour cost and the IK outcome of a pulse.

        The keys are the same for every pulse (vector envs stack them; ``contour_cost_mm`` only
        with the ``contour_cost`` option, the default); a miss has zero
        volumes, ``beam_missed`` True, ``ik_converged`` False and NaN-free errors measured
        at the reached pose.
        """
        record = outcome.record
        if record is None:
            miss = outcome.miss
            return {
                "pulse_index": outcome.index,
                "beam_missed": True,
                **reward_info,
                "removed_mm3": 0.0,
                "removed_target_mm3": 0.0,
                "overcut_mm3": 0.0,
                **({"contour_cost_mm": miss["contour_cost_mm"]} if "contour_cost_mm" in miss else {}),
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
            **reward_info,
            "removed_mm3": float(record.volumes.removed_mm3),
            "removed_target_mm3": float(record.volumes.removed_target_mm3),
            "overcut_mm3": float(record.volumes.overcut_mm3),
            **({"contour_cost_mm": float(record.contour_cost_m * MM_PER_M)} if self.config.contour_cost else {}),
            "ik_converged": bool(ik.converged),
            "ik_position_error_mm": float(ik.position_error_m * MM_PER_M),
            "ik_angle_error_deg": float(np.degrees(ik.angle_error_rad)),
            # a delivered beam that is the planned one (arm "none") is 0 apart: atan2(|v x v| = 0, v . v > 0)
            "beam_angle_error_deg": 0.0 if (record.delivered_direction == record.planned_direction).all()
            else float(np.degrees(record.beam_angle_error_rad)),
            "center_error_mm": float(record.center_error_m * MM_PER_M),
        }

    def reset_info(self) -> dict[str, Any]:
        """Return the info dict of a reset."""
        return {"n_pulses": int(self.surgery.n_pulses)}
