r"""Gymnasium environment ``lasersim/LaserResection-v0``: resect a whole lesion, one pulse per step."""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import Env, spaces
from gymnasium.error import ResetNeeded
from gymnasium.utils import EzPickle

from lasersim.envs.resection_config import resection_config
from lasersim.envs.resection_task import ResectionTask, ResectionView
from lasersim.envs.surgery import EpisodeConfig, LaserSurgery
from lasersim.errors import ConfigError

ENV_ID = "lasersim/LaserResection-v0"
"""The id under which :mod:`lasersim.envs` registers :class:`LaserResectionEnv`."""


class LaserResectionEnv(Env, EzPickle):
    r"""
    ## Description
    The arm and laser of ``lasersim/LaserAblation-v0`` over a lesion of the train or test split
    (:mod:`lasersim.lesion_splits`) or a scan NPZ: each step fires one pulse where, at the angle
    and as deep as the action says; the episode ends when the lesion is resected to the
    completeness threshold, a critical structure is cut, or the pulse budget is spent. The
    maths of the action, observation, reward and randomisation is in
    :mod:`lasersim.envs.resection_task`.

    ## Action Space
    `Box(-1, 1, (5,), float32)`: centre x, y over the lesion's bounding box plus a margin,
    theta_x, theta_y over the planner's box, amplitude fraction (1 + a) / 2 of the nominal
    peak depth. Finite actions outside the box are clipped; NaN/inf, a wrong shape or a
    complex action raise before anything changes (the step is a transaction). `step` also
    takes a policy's :class:`~lasersim.policy.PulseCommand`.

    ## Observation Space
    A `Dict` of float32 `Box`es, the maps flattened row-major from (n, n) (`map_size`):

    | Key                   | Shape  | Min | Max | Meaning                                                  | Unit |
    |-----------------------|--------|-----|-----|----------------------------------------------------------|------|
    | `surface_depth_mm`    | (n^2,) | -10 | 10  | cut so far (pristine minus current height)               | mm   |
    | `target_thickness_mm` | (n^2,) | 0   | 10  | reachable target left under each column (scan)           | mm   |
    | `critical_depth_mm`   | (n^2,) | -10 | 10  | first critical tissue under the surface (scan; 10: none) | mm   |
    | `budget`              | (1,)   | 0   | 1   | pulses used / budget                                     | -    |
    | `completeness`        | (1,)   | 0   | 1   | 1 - scan target left / scan target (on the maps)         | -    |

    ## Rewards
    *reward_removed_target + reward_overcut + reward_critical + reward_pulse* (mm^3), each in
    `info` with the resection metrics (`target_mm3` ... `iou`, `n_pulses`, `wall_s`),
    `pulse_void` (a miss or a cut too deep: nothing carved) and `budget`.

    ## Starting State
    Pristine tissue, the arm at home, a lesion: `reset(options={"lesion": NAME_OR_NPZ})`, else
    the env's `lesion`, else drawn from `split` by the reset seed (which also seeds the
    randomisation).

    ## Episode End
    Terminated at `completeness_threshold` (0.98) or a critical cut (`terminate_on_critical`);
    truncated at the budget (twice the volume-based minimum plus twice the lattice sites).

    ## Arguments
    `config` (episode config: scene, laser, arm's box), `split` ("train"), `lesion` (None),
    `arm` ("physics", "kinematic", or "none": the planned beam is delivered, no IK), and the
    :class:`~lasersim.envs.resection_config.ResectionConfig`
    options (`overcut_weight`, `critical_weight`, `pulse_cost`, `randomize`, ...).

    ## Version History
    * v0: initial version.
    """

    metadata = {"render_modes": [], "render_fps": 10}

    def __init__(
        self,
        config: EpisodeConfig | Mapping[str, Any] | str | os.PathLike | None = None,
        *,
        split: str = "train",
        lesion=None,
        arm: str = "physics",
        **task_options: Any,
    ) -> None:
        EzPickle.__init__(self, config, split=split, lesion=lesion, arm=arm, **task_options)
        options = resection_config(**task_options)  # checked before the scene is built
        self.surgery = LaserSurgery(config, arm=arm)
        self.task = ResectionTask(self.surgery, options, split=split, lesion=lesion)
        self.action_space = spaces.Box(-1.0, 1.0, (ResectionTask.action_dim,), dtype=np.float32)
        self.observation_space = spaces.Dict(
            {key: spaces.Box(low, high, dtype=np.float32)
             for key, (low, high) in self.task.observation_bounds().items()}
        )
        self._needs_reset = True

    @property
    def view(self) -> ResectionView:
        """The read-only view a :class:`~lasersim.policy.Policy` acts on."""
        return self.task.view()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode (``options={"lesion": spec}`` names its lesion); the seed fixes it bit for bit."""
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = sorted(set(options) - {"lesion"})
        if unknown:
            raise ConfigError(f"unknown reset option(s) {unknown}; known: ['lesion']")
        info = self.task.reset(int(self.np_random.integers(2**31 - 1)), options.get("lesion"))
        self._needs_reset = False
        return self.task.observation(), info

    def step(self, action):
        """Fire one pulse (an action of the box, or a :class:`~lasersim.policy.PulseCommand`).

        Raises:
            ShapeError, NonFiniteError, ParameterError: a bad action (nothing changes).
            gymnasium.error.ResetNeeded: the episode has ended.
        """
        if self._needs_reset:
            raise ResetNeeded("the episode has ended (or never started); call reset()")
        record, previous = self.task.fire(self.task.aim(action))
        reward, reward_info = self.task.reward(previous)
        terminated, truncated = self.task.terminated, self.task.truncated
        self._needs_reset = terminated or truncated
        return self.task.observation(), reward, terminated, truncated, self.task.info(record, reward_info)
