r"""Gymnasium environment ``lasersim/LaserAblation-v0``: one laser pulse per step."""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import Env, logger, spaces
from gymnasium.error import ResetNeeded
from gymnasium.utils import EzPickle

from lasersim.envs.ablation_task import AblationTask
from lasersim.envs.pulse_batch import PendingRecord, PulseBatch
from lasersim.envs.surgery import EpisodeConfig, LaserSurgery
from lasersim.envs.surgery_view import LaserSurgeryView
from lasersim.envs.task_config import task_config
from lasersim.errors import ConfigError

ENV_ID = "lasersim/LaserAblation-v0"
"""The id under which :mod:`lasersim.envs` registers :class:`LaserAblationEnv`."""


class LaserAblationEnv(Env, EzPickle):
    r"""
    ## Description
    A UR5 arm carries a CO2 laser over a block of tissue. A target region below the
    surface, bounded by a healthy-tissue boundary (the signed field :math:`\phi`, > 0 in
    the target), is to be resected by a raster of pulses (the episode configuration of
    :class:`~lasersim.envs.surgery.EpisodeConfig`). Each pulse carves a Gaussian cavity
    (Ma, Ross and Codd, "Robotic Laser Orientation Planning with a 3D Data-driven
    Method") along the beam's incidence angle. The agent chooses that angle for each
    pulse; the environment solves the beam IK with mink, drives the arm through the
    MuJoCo physics until it settles (or, with ``arm="kinematic"``, sets the IK solution
    directly), casts a ray from the laser site to find where the delivered beam hits the
    tissue, carves the heightfield there and writes it back into the MuJoCo model. With
    ``arm="none"`` (the paper's point robot) there is no IK and no arm motion: the planned
    beam is delivered (the ray from the stand-off point along the planned direction).
    Tilting the beam away from a sloped boundary avoids healthy-tissue damage
    (over-cut) that a perpendicular pulse would do; the paper's planner is the reference.

    ## Action Space
    `Box(theta_lower[:2], theta_upper[:2], (2,), float32)`: the planner's box (radians;
    default [-0.7, 0.7]^2, i.e. +-40 deg), or with `control_amplitude=True` a `Box` of shape
    (3,) whose last component is in [0, 1].

    | Num | Action                                           | Min            | Max            | Unit     |
    |-----|--------------------------------------------------|----------------|----------------|----------|
    | 0   | incidence angle theta_x (rotation about world x) | theta_lower[0] | theta_upper[0] | rad      |
    | 1   | incidence angle theta_y (rotation about world y) | theta_lower[1] | theta_upper[1] | rad      |
    | 2   | amplitude a (only with `control_amplitude`)      | 0              | 1              | unitless |

    The beam direction is :math:`v = R_x(\theta_x) R_y(\theta_y) R_z(\theta_z)\,(0, 0, -1)`.
    :math:`\theta_z` rolls the beam about its own axis and changes nothing (the laser's roll is
    left free by the IK), so it is not an action: it is fired at the value of the box's
    third interval nearest 0 (the default box fixes it at 0). The amplitude scales the
    pulse depth amplitude to :math:`L = L_G (a_{min} + (1 - a_{min})\,a)`.

    Bad actions follow gymnasium's Box convention: a finite action of the right shape
    outside the box is **clipped** into it; an action with NaN or infinity raises
    :class:`~lasersim.errors.NonFiniteError`, one of the wrong shape or not numeric
    raises :class:`~lasersim.errors.ShapeError`, a complex one
    :class:`~lasersim.errors.ParameterError` (all `ValueError` subclasses). Any error is
    raised before anything changes: the tissue, heightfield, arm, totals and pulse counter
    are unchanged (a pulse is a transaction, :meth:`LaserSurgery.fire`).

    `step` also takes a policy's :class:`~lasersim.policy.PulseCommand` (angle, and
    optionally amplitude and centre): `policy.act(env.unwrapped.view)` is fired without
    a round trip through the float32 action.

    ## Observation Space
    A `Dict` of float32 `Box`es with finite bounds (values are clipped into them),
    sampled around the next ablation centre :math:`q_c` on the current surface, on an
    `n x n` lattice (`patch_size`) of horizontal offsets in `[-r, r]^2` (`patch_radius`):

    | Key               | Shape     | Min | Max | Meaning                                                     | Unit |
    |-------------------|-----------|-----|-----|-------------------------------------------------------------|------|
    | `height_patch_mm` | (n, n)    | -10 | 10  | surface height minus the height of q_c (row y, column x)    | mm   |
    | `phi_patch_mm`    | (2, n, n) | -10 | 10  | signed field at those surface points, and L_G below them    | mm   |
    | `beam`            | (3,)      | -1  | 1   | the laser's current axis (world frame)                      | -    |
    | `center_mm`       | (3,)      | -50 | 50  | q_c relative to the centroid of the raster                  | mm   |
    | `progress`        | (1,)      | 0   | 1   | pulses fired / pulses in the raster                         | -    |

    ## Rewards
    The reward of a pulse is ***reward*** *=* *reward_removed_target + reward_overcut*,
    in cubic millimetres:

    - *reward_removed_target*: the target volume (:math:`\phi > 0`) the pulse removed;
    - *reward_overcut*: :math:`-w` times the healthy volume (:math:`\phi < 0`) it removed,
      with :math:`w` = `overcut_weight`.

    `info` holds both terms, `removed_mm3`, `removed_target_mm3`, `overcut_mm3`, the
    paper's contour cost of the fired angle on the surface before the pulse
    (`contour_cost_mm`; `contour_cost=False` leaves it out, a third of an arm-less step), the IK outcome (`ik_converged`, `ik_position_error_mm`,
    `ik_angle_error_deg`), the delivered-versus-planned beam errors
    (`beam_angle_error_deg`, `center_error_mm`), `pulse_index` and `beam_missed`.

    An action the arm cannot reach is still fired from the pose the IK ended at (what a
    real robot would deliver); if that beam misses the tissue, the pulse removes nothing,
    the reward is 0, `beam_missed` is True, and the same raster pulse is next.

    ## Starting State
    Pristine tissue (the heightfield is restored in the physics and the renderer), the
    arm at its home configuration, at rest, and the first pulse of the raster next. The
    episode configuration may ask for a seeded jitter of the raster; its seed is drawn
    from `self.np_random`, so `reset(seed=s)` fixes the whole episode.

    ## Episode End
    ### Termination
    When every pulse of the raster has been fired.

    ### Truncation
    Through `max_episode_steps` at registration (1000, above any raster of the default
    configuration), or as passed to `gymnasium.make`.

    ## Arguments
    ```python
    import gymnasium as gym
    import lasersim.envs
    env = gym.make("lasersim/LaserAblation-v0", arm="kinematic", overcut_weight=5.0)
    ```

    | Parameter                | Type                    | Default      | Description                                  |
    |--------------------------|-------------------------|--------------|----------------------------------------------|
    | `config`                 | EpisodeConfig/dict/path | `None`       | episode configuration (None: the default)    |
    | `arm`                    | str                     | `"physics"`  | `"physics"`, `"kinematic"`, `"none"`         |
    | `overcut_weight`         | float                   | `5.0`        | weight w of the over-cut volume (reward)     |
    | `control_amplitude`      | bool                    | `False`      | add the amplitude component to the action    |
    | `amplitude_min_fraction` | float                   | `0.25`       | a_min: amplitude fraction at a = 0           |
    | `patch_size`             | int                     | `9`          | lattice nodes per side of the patches        |
    | `patch_radius`           | float                   | `0.002`      | half-width of the patches, metres            |
    | `contour_cost`           | bool                    | `True`       | `contour_cost_mm` in `info` (False: left out)|
    | `render_mode`            | str or None             | `None`       | `"rgb_array"`, `"depth_array"` (EGL)         |
    | `width`, `height`        | int                     | `480`, `480` | rendered image size, pixels                  |
    | `camera`                 | str                     | `"closeup"`  | `"wide"`, `"closeup"`, `"side_by_side"`      |

    `render()` returns the frame of the current state (after the last pulse), RGB
    (H, W, 3) uint8 or depth (H, W) float32 in metres; `render_fps` (10) is the playback
    rate of one frame per pulse.

    The task options (`overcut_weight` to `contour_cost`) are one
    :class:`~lasersim.envs.task_config.AblationTaskConfig`, checked by type and range: a
    bad one is a :class:`~lasersim.errors.ParameterError` naming it, an unknown one a
    :class:`~lasersim.errors.ConfigError`.

    The environment pickles by its constructor arguments (`gymnasium.utils.EzPickle`): an
    unpickled copy is a fresh environment that needs `reset`.

    `gymnasium.make_vec(ENV_ID, num_envs=N, vectorization_mode="vector_entry_point", ...)` (the
    default mode) gives the batched :class:`~lasersim.envs.vector_env.TaskVectorEnv` (no
    rendering; `"sync"` and `"async"` wrap single envs as usual).

    ## Version History
    * v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array", "depth_array"], "render_fps": 10}

    batched: bool
    """Whether a step takes the batched env's compiled Gaussian path (:mod:`lasersim.envs.pulse_batch`, default
    True) where it applies; False: the task's own path, timed stage by stage (the same floats bit for bit),
    also inside a :class:`~lasersim.envs.vector_env.TaskVectorEnv`."""

    def __init__(
        self,
        config: EpisodeConfig | Mapping[str, Any] | str | os.PathLike | None = None,
        *,
        arm: str = "physics",
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        camera: str = "closeup",
        **task_options: Any,
    ) -> None:
        EzPickle.__init__(
            self, config, arm=arm, render_mode=render_mode, width=width, height=height, camera=camera, **task_options
        )
        modes = self.metadata["render_modes"]
        if render_mode is not None and render_mode not in modes:
            raise ConfigError(f"render_mode must be None or one of {modes}, got {render_mode!r}")
        cameras = ("wide", "closeup") if render_mode == "depth_array" else ("wide", "closeup", "side_by_side")
        if camera not in cameras:
            raise ConfigError(f"camera must be one of {cameras} for render_mode {render_mode!r}, got {camera!r}")
        options = task_config(**task_options)  # checked before the scene is built
        self.render_mode = render_mode
        self.camera = camera
        self.surgery = LaserSurgery(config, arm=arm, render=(int(width), int(height)) if render_mode else False)
        self.task = AblationTask(self.surgery, options)
        self.action_space = spaces.Box(
            self.task.action_low.astype(np.float32), self.task.action_high.astype(np.float32), dtype=np.float32
        )
        self.observation_space = spaces.Dict(
            {
                key: spaces.Box(low, high, dtype=np.float32)
                for key, (low, high) in self.task.observation_bounds().items()
            }
        )
        self._spaces = list(self.observation_space.spaces.items())
        self._pulses = PulseBatch([self])
        self.batched = True
        self._record = None

    @property
    def last_record(self):
        """The :class:`~lasersim.envs.surgery.PulseRecord` of the last step (None after a reset or a miss).

        A batched step leaves a :class:`~lasersim.envs.pulse_batch.PendingRecord`, built here when first read.
        """
        if type(self._record) is PendingRecord:
            self._record = self._record.build()
        return self._record

    @last_record.setter
    def last_record(self, record) -> None:
        self._record = record

    @property
    def view(self) -> LaserSurgeryView:
        """The read-only view of the surgery that a :class:`~lasersim.policy.Policy` acts on."""
        return self.surgery.view(self.task)

    @property
    def n_pulses(self) -> int:
        """Pulses in the episode's raster (steps to termination when every pose is reachable)."""
        return self.surgery.n_pulses

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Restore the pristine tissue and the home pose; the episode's seed comes from ``self.np_random``."""
        super().reset(seed=seed)
        self.last_record = None
        self.surgery.reset(seed=int(self.np_random.integers(2**31 - 1)))
        return self.task.reset_observation(), self.task.reset_info()

    def step(self, action) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Fire one pulse: an action of the box, or a policy's :class:`~lasersim.policy.PulseCommand` (fired as is, its angle clipped into the box).

        Raises:
            ShapeError: the action has the wrong shape or is not numeric.
            NonFiniteError: the action holds NaN or infinity.
            ParameterError: the action is complex.
            gymnasium.error.ResetNeeded: the raster is finished.
        """
        command = self.task.command(action)
        if self.surgery.done:
            raise ResetNeeded("every pulse of the raster has been fired; call reset()")
        if self.batched and PulseBatch.supports(self):
            observation = {name: np.empty((1, *space.shape), space.dtype) for name, space in self._spaces}
            fired = self._pulses.fire([0], command.theta[None], None, observation, [command])
            observation = {name: value[0] for name, value in observation.items()}
            if fired.own:
                outcome, reward, terminated, info = fired.own[0]
                self.last_record = outcome.record
                return observation, reward, terminated, False, info
            (self.last_record,) = fired.records()
            return observation, float(fired.rewards[0]), bool(fired.terminated[0]), False, fired.info(0)
        outcome, reward, terminated, info = self.task.transition(command)
        self.last_record = outcome.record
        return self.task.observation(), reward, terminated, False, info

    def render(self) -> np.ndarray | None:
        """Return the current frame: RGB (H, W, 3) uint8, or depth (H, W) float32 in metres."""
        if self.render_mode is None:
            logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'depth_array'")
            return None
        return self.surgery.render(camera=self.camera, depth=self.render_mode == "depth_array")

    def close(self) -> None:
        """Release the renderer (safe to call twice)."""
        self.surgery.close()
