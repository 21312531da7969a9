"""The laser ablation task as a dm_control environment (``dm_control.rl.control.Environment``).

The same task as :class:`~lasersim.envs.gym_env.LaserAblationEnv`, built from the same
:class:`~lasersim.envs.surgery.LaserSurgery` and :class:`~lasersim.envs.ablation_task.AblationTask`:

- :class:`SurgeryPhysics` is a ``dm_control.mujoco.Physics`` that wraps the surgery's own
  ``MjData`` (no copy of the model or the state: ``wrapper.MjData(surgery.data)``). Its
  control is the pulse's action: ``set_control(action)`` aims, ``step()`` fires one
  pulse (IK, arm drive or kinematic set, ray cast, carving) through the shared task.
- :class:`LaserAblationTask` is a ``control.Task``: it validates and clips actions,
  starts episodes from its ``numpy.random.RandomState``, and reports the observation
  (a dict of float32 arrays, bounded specs), the reward (mm^3) and the end of the raster
  (discount 0).

Example::

    env = make_dm_env(arm="kinematic", random=0)
    timestep = env.reset()
    while not timestep.last():
        timestep = env.step(np.zeros(2))
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from numbers import Integral
from typing import Any

import numpy as np
from dm_control import mujoco
from dm_control.mujoco import wrapper
from dm_control.rl import control
from dm_env import specs

from lasersim.envs.ablation_task import AblationTask, PulseOutcome
from lasersim.envs.surgery import EpisodeConfig, LaserSurgery
from lasersim.envs.task_config import task_config
from lasersim.errors import ParameterError
from lasersim.policy import PulseCommand


class SurgeryPhysics(mujoco.Physics):
    """A dm_control ``Physics`` over a :class:`LaserSurgery`'s MjData whose step is one pulse.

    Build it with :meth:`from_task`. ``set_control`` stores the decoded action; ``step``
    fires it through :meth:`AblationTask.fire`. ``reset`` restores the surgery (tissue,
    arm, pulse counter).
    """

    task: AblationTask
    outcome: PulseOutcome | None = None

    @classmethod
    def from_task(cls, task: AblationTask) -> SurgeryPhysics:
        """Return a physics sharing ``task.surgery.model`` and ``.data`` (no copies)."""
        physics = cls(wrapper.MjData(task.surgery.data))
        physics.task = task
        physics._aim = PulseCommand(np.zeros(3))
        return physics

    @property
    def surgery(self) -> LaserSurgery:
        """The shared surgery."""
        return self.task.surgery

    def set_control(self, control: PulseCommand) -> None:
        """Aim the next pulse: a :class:`~lasersim.policy.PulseCommand`, already validated."""
        self._aim = control

    def step(self, nstep: int = 1) -> None:
        """Fire ``nstep`` pulses at the current aim."""
        for _ in range(nstep):
            self.outcome = self.task.fire(self._aim)
        self._upload_tissue()

    def _paint_tissue(self) -> list[tuple[int, slice, slice]]:
        """Write the tissue's colours (cut depth, over-cut: :func:`~lasersim.envs.tissue_colours.tissue_colours`)
        into the model's textures; return them (:func:`~lasersim.envs.rendering.painted_textures`)."""
        from lasersim.envs.rendering import paint_texels, painted_textures
        from lasersim.envs.tissue_colours import tissue_colours

        surgery, tissue = self.surgery, self.surgery.tissue
        textures = painted_textures(surgery.model)
        paint_texels(surgery.model, textures, tissue_colours(tissue.pristine - tissue.heights, tissue.damage_mask))
        return textures

    def _upload_tissue(self) -> None:
        """Send the carved heightfield and its colours to :meth:`render`'s GL context, once it exists."""
        if self._contexts is not None:
            import mujoco as mj

            from lasersim.envs.heightfield import upload_heightfield

            surgery, context = self.surgery, self.contexts.mujoco.ptr
            textures = self._paint_tissue()
            with self.contexts.gl.make_current() as gl:
                gl.call(upload_heightfield, surgery.model, context, surgery.scene.hfield_id)
                for texture_id, _, _ in textures:
                    gl.call(mj.mjr_uploadTexture, surgery.model, context, texture_id)

    def render(self, *args, **kwargs) -> np.ndarray:
        """dm_control's ``Physics.render``; the first call paints the tissue before its GL context
        uploads the model (later pulses repaint it, :meth:`_upload_tissue`)."""
        if self._contexts is None:
            self._paint_tissue()
        return super().render(*args, **kwargs)

    def reset(self, keyframe_id: int | None = None, seed: int | None = None) -> None:
        """Restore the pristine tissue and the home pose (``keyframe_id`` is not supported)."""
        self.surgery.reset(seed=seed)
        self.outcome = None
        self._upload_tissue()

    def after_reset(self) -> None:
        """Nothing to recompute: :meth:`LaserSurgery.reset` leaves the data forward-computed."""


def random_state(random) -> np.random.RandomState:
    """``random`` as a ``RandomState``: one as is, a seed (an integer in [0, 2**32)) or None.

    Raises:
        ParameterError: anything else (named ``random``).
    """
    if random is None or isinstance(random, np.random.RandomState):
        return random if random is not None else np.random.RandomState()
    if isinstance(random, (bool, np.bool_)) or not isinstance(random, Integral) or not 0 <= random < 2**32:
        raise ParameterError(f"random must be a RandomState, an integer seed in [0, 2**32) or None, got {random!r}")
    return np.random.RandomState(int(random))


class LaserAblationTask(control.Task):
    """One pulse per step on a :class:`SurgeryPhysics` (see :class:`AblationTask` for the maths).

    Args:
        task: the shared observation / action / reward definition.
        random: a ``numpy.random.RandomState``, a seed, or None; episode seeds come from it.
    """

    def __init__(self, task: AblationTask, random: np.random.RandomState | int | None = None) -> None:
        self.task = task
        self.random = random_state(random)

    def initialize_episode(self, physics: SurgeryPhysics) -> None:
        physics.reset(seed=int(self.random.randint(2**31 - 1)))

    def before_step(self, action, physics: SurgeryPhysics) -> None:
        physics.set_control(self.task.command(action))

    def action_spec(self, physics: SurgeryPhysics) -> specs.BoundedArray:
        return specs.BoundedArray(
            (self.task.action_dim,), np.float64, self.task.action_low, self.task.action_high, name="action"
        )

    def observation_spec(self, physics: SurgeryPhysics) -> dict[str, specs.BoundedArray]:
        return {
            key: specs.BoundedArray(low.shape, np.float32, low, high, name=key)
            for key, (low, high) in self.task.observation_bounds().items()
        }

    def get_observation(self, physics: SurgeryPhysics) -> dict[str, np.ndarray]:
        return self.task.observation()

    def get_reward(self, physics: SurgeryPhysics) -> float:
        return self.task.reward(physics.outcome)[0]

    def get_termination(self, physics: SurgeryPhysics) -> float | None:
        return 0.0 if physics.surgery.done else None


class LaserAblationEnvironment(control.Environment):
    """``control.Environment`` over :class:`LaserAblationTask` whose ``close`` releases the surgery."""

    def close(self) -> None:
        self.physics.surgery.close()


def make_dm_env(
    config: EpisodeConfig | Mapping[str, Any] | str | os.PathLike | None = None,
    *,
    arm: str = "physics",
    random: np.random.RandomState | int | None = None,
    **task_kwargs: Any,
) -> LaserAblationEnvironment:
    """Return the dm_control environment of the ablation task.

    Args:
        config: episode configuration (as for :class:`~lasersim.envs.gym_env.LaserAblationEnv`).
        arm: ``"physics"``, ``"kinematic"`` or ``"none"`` (:class:`~lasersim.envs.surgery.LaserSurgery`).
        random: seed or ``RandomState`` of the task.
        **task_kwargs: :class:`~lasersim.envs.task_config.AblationTaskConfig` options
            (``overcut_weight``, ``control_amplitude``, ...).

    Raises:
        ConfigError: a bad episode config or an unknown task option.
        ParameterError: a bad task option or ``random``.
    """
    options, random = task_config(**task_kwargs), random_state(random)  # checked before the scene is built
    task = AblationTask(LaserSurgery(config, arm=arm), options)
    return LaserAblationEnvironment(SurgeryPhysics.from_task(task), LaserAblationTask(task, random=random))
