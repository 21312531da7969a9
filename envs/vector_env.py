r"""A batched ``gymnasium.vector.VectorEnv`` of ``lasersim/LaserAblation-v0``: N tissues in one call.

:class:`TaskVectorEnv` steps N single environments of one task class (the ablation env here,
any env whose task has the ablation task's ``transition`` / ``observation_parts`` shape, by
passing its class; not the resection env, whose task fires through ``aim`` / ``fire``) in one :meth:`~TaskVectorEnv.step` call, in this process, without gymnasium's per-env
wrapper stack (``PassiveEnvChecker``, ``OrderEnforcing``, ``TimeLimit``) and without
``SyncVectorEnv``'s per-step ``concatenate`` and ``deepcopy`` of the observations:

- all N actions are decoded and checked before any pulse is fired, in one call for an array
  of numbers (:meth:`~lasersim.envs.ablation_task.AblationTask.decode_action_arrays`: angles and
  amplitudes as arrays): a bad action in the batch rejects the whole call and changes nothing; a
  resetting env's action is not read;
- the envs whose pulses the batched Gaussian path takes (:class:`~lasersim.envs.pulse_batch.PulseBatch`:
  ``arm="none"`` or ``"kinematic"``, Gaussian profiles) fire together, in three compiled calls for all of
  them (the planned beams; the windows and exponents; the carving, commits, write-backs and observation
  rows) around one numpy ``exp``, with per env in Python only MuJoCo's ray (or the IK) and the counters;
  their rewards and info values come back as arrays. A pulse too deep for its heightfield, or a bad pulse
  in any of them, rejects the step in every such env, arms put back; an env on its own path below fires
  after them, so its own rejection does not undo theirs. Their :class:`~lasersim.envs.pulse_record.PulseRecord`
  is built when ``env.last_record`` is read (:class:`~lasersim.envs.pulse_batch.PendingRecord`);
- any other env fires its pulse on its own tissue (``task.transition``), and its observation's
  float64 parts (:meth:`~lasersim.envs.ablation_task.AblationTask.observation_parts`) are stacked
  and cast and clipped in one call per key into the batched arrays;
- rewards, terminations and truncations are (N,) arrays; ``info`` follows gymnasium's vector
  convention (every key an (N,) array with its ``_key`` mask), the arrays ``SyncVectorEnv``'s
  ``VectorEnv._add_info`` builds: taken as they are from the batch when every env fired batched (the masks
  rows of one array), else made once per key from the N envs' dicts.

Semantics are gymnasium 1.x's default, ``AutoresetMode.NEXT_STEP``: the step after an env
terminates or truncates resets it (its action is ignored, its reward is 0, both flags False,
its ``info`` the reset's). ``reset(seed=s)`` seeds env i with ``s + i`` (a list gives one seed
per env); truncation is ``TimeLimit``'s (``max_episode_steps``, from the registration through
``gymnasium.make_vec``). Per env the results are bit for bit those of
``gymnasium.make_vec(..., vectorization_mode="sync")`` with the same seeds and actions.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from lasersim.envs.ablation_task import AblationTask
from lasersim.envs.gym_env import LaserAblationEnv
from lasersim.envs.pulse_batch import PulseBatch
from lasersim.errors import ConfigError, ParameterError
from lasersim.policy import PulseCommand


class TaskVectorEnv(VectorEnv):
    """N single task envs stepped in one call (module docstring).

    Args:
        num_envs: Number of environments N >= 1.
        env_class: The single environment class (its instances have ``task`` and ``surgery``).
        max_episode_steps: Truncation after this many steps of an episode (None: never).
        **kwargs: Passed to every ``env_class(**kwargs)`` (``config``, ``arm``, task options);
            ``render_mode`` must be None.

    Raises:
        ParameterError: a bad ``num_envs`` or ``max_episode_steps``.
        ConfigError: a ``render_mode`` (not supported by the batched env).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self, num_envs: int, env_class=LaserAblationEnv, *, max_episode_steps: int | None = None, **kwargs: Any
    ) -> None:
        for name, value, low in (("num_envs", num_envs, 1), ("max_episode_steps", max_episode_steps, 1)):
            if name == "max_episode_steps" and value is None:
                continue
            if isinstance(value, bool) or int(value) != value or value < low:
                raise ParameterError(f"{name} must be an integer >= {low}, got {value!r}")
        if kwargs.get("render_mode") is not None:
            raise ConfigError("the batched vector env does not render; use vectorization_mode='sync' to render")
        self.num_envs = int(num_envs)
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.envs = [env_class(**kwargs) for _ in range(self.num_envs)]
        first = self.envs[0]
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._pulses = PulseBatch(self.envs)
        tasks = [env.task for env in self.envs]  # one decoding for the batch: one task class, one action box
        self._one_box = all(type(task) is AblationTask and task.control_amplitude == tasks[0].control_amplitude
                            and task.amplitude_min_fraction == tasks[0].amplitude_min_fraction
                            and np.array_equal(task.action_low, tasks[0].action_low)
                            and np.array_equal(task.action_high, tasks[0].action_high) and task.theta_z == tasks[0].theta_z
                            for task in tasks)
        self._layout = [(name, (self.num_envs, *space.shape), space.dtype)
                        for name, space in self.single_observation_space.spaces.items()]
        self._elapsed = np.zeros(self.num_envs, dtype=np.int64)
        self._autoreset = np.zeros(self.num_envs, dtype=np.bool_)
        self._needs_reset = True

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Reset every env: seed ``s + i`` for an int ``s``, one seed per env for a list, None: fresh entropy.

        Raises:
            ParameterError: a seed list of the wrong length.
            ConfigError: ``options["reset_mask"]`` (gymnasium's partial reset: not supported here, every env is
                reset; ``vectorization_mode="sync"`` offers it).
        """
        if options is not None and "reset_mask" in options:
            raise ConfigError("the batched vector env resets every env: options['reset_mask'] is not supported; "
                              "use vectorization_mode='sync' for partial resets")
        if seed is None or isinstance(seed, (int, np.integer)):
            seeds = [None if seed is None else int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ParameterError(f"seed must be an int, None or a list of {self.num_envs} seeds, got {len(seeds)}")
        observations, infos = zip(*(env.reset(seed=env_seed, options=options)
                                    for env, env_seed in zip(self.envs, seeds)))
        self._elapsed[:] = 0
        self._autoreset[:] = False
        self._needs_reset = False
        return self._stack(observations), self._batch_infos(infos)

    def step(self, actions) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Fire one pulse in every env (reset those that ended at the last step; module docstring).

        Raises:
            gymnasium.error.ResetNeeded: before the first :meth:`reset`.
            ShapeError, NonFiniteError, ParameterError: a bad action (nothing fired).
        """
        if self._needs_reset:
            raise ResetNeeded("call reset() before step()")
        actions = np.asarray(actions)
        if actions.shape[:1] != (self.num_envs,):
            raise ParameterError(f"actions must have {self.num_envs} rows, got shape {actions.shape}")
        thetas, amplitudes, commands = self._commands(actions)
        n = self.num_envs
        batched = []
        for i, (env, resets) in enumerate(zip(self.envs, self._autoreset.tolist())):
            if resets:
                continue
            if env.surgery.done:
                raise ResetNeeded(f"env {i}: every pulse of the raster has been fired; call reset()")
            if getattr(env, "batched", True) and PulseBatch.supports(env):  # through the PulseBatch
                batched.append(i)
        observations = {name: np.empty(shape, dtype) for name, shape, dtype in self._layout}
        whole = len(batched) == n  # every env on the batched path (their rows in order)
        fired = self._pulses.fire(batched, thetas if whole else thetas[batched],
                                  amplitudes if whole or amplitudes is None else amplitudes[batched], observations,
                                  None if commands is None else [commands[i] for i in batched])
        rows = fired.rows
        if rows.size == n:  # the usual step: every env fired there (none on its own path, none resetting)
            rewards, terminations = fired.rewards, fired.terminated  # fresh (N,) arrays
            self._elapsed += 1
        else:
            rewards, terminations = np.zeros(n), np.zeros(n, dtype=np.bool_)
            rewards[rows], terminations[rows] = fired.rewards, fired.terminated
            self._elapsed[rows] += 1  # each env's clock counts the pulses it fired (a later rejection aside)
            if fired.own:
                self._elapsed[list(fired.own)] += 1
        for i, record in zip(rows.tolist(), fired.records()):
            self.envs[i].last_record = record
        batched_infos = fired.infos if rows.size == n else None
        if batched_infos is not None:  # the batch's arrays, one block of masks for all keys
            info = {}
            for (key, values), mask in zip(batched_infos.items(), np.ones((len(batched_infos), n), np.bool_)):
                info[key], info[f"_{key}"] = values, mask
        else:
            info = self._batch_infos(self._infos(fired, thetas, amplitudes, commands, observations, rewards,
                                                 terminations))
        if self.max_episode_steps is None:
            truncations = np.zeros(n, dtype=np.bool_)
        else:
            truncations = ~self._autoreset & (self._elapsed >= self.max_episode_steps)
        self._elapsed[self._autoreset] = 0
        self._autoreset = terminations | truncations
        return observations, rewards, terminations, truncations, info

    def _infos(self, fired, thetas, amplitudes, commands, observations, rewards, terminations) -> list[dict]:
        """Each env's info of a step not wholly batched, firing the others (their own path, resets)."""
        infos: list = [None] * self.num_envs
        for k, i in enumerate(fired.rows.tolist()):
            infos[i] = fired.info(k)
        for i, (outcome, rewards[i], terminations[i], infos[i]) in fired.own.items():
            self.envs[i].last_record = outcome.record
        parts: dict[int, dict[str, np.ndarray]] = {}
        for i, env in enumerate(self.envs):  # the envs off the batched path fire first: a rejection resets no env
            if not self._autoreset[i] and infos[i] is None:
                command = commands[i] if commands is not None else PulseCommand(
                    thetas[i].copy(), None if amplitudes is None else float(amplitudes[i]))
                outcome, rewards[i], terminations[i], infos[i] = env.task.transition(command)
                self._elapsed[i] += 1
                env.last_record = outcome.record
                parts[i] = env.task.observation_parts()
        for i in np.flatnonzero(self._autoreset).tolist():
            observation, infos[i] = self.envs[i].reset()
            for name, value in observation.items():
                observations[name][i] = value
        if parts:
            rows = list(parts)
            stacked = {name: np.stack([parts[i][name] for i in rows]) for name in observations}
            for name, value in self.envs[rows[0]].task.clip_observation(stacked).items():
                observations[name][rows] = value
        return infos

    def _commands(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray | None, list | None]:
        """Each env's angle (N, 3), amplitude (N,) or None, and commands (a list, when the actions were not numbers).

        Every action is checked before any pulse fires; a resetting env's is not read. An array of numbers for
        envs of one ablation task and action box is decoded in one call
        (:meth:`~lasersim.envs.ablation_task.AblationTask.decode_action_arrays`); anything else env by env.
        """
        task = self.envs[0].task
        amplitude = task.surgery.beam.amplitude  # the amplitude component scales each env's nominal peak
        resetting = self._autoreset.any()
        rows = np.flatnonzero(~self._autoreset) if resetting else None
        if actions.dtype != object and self._one_box and (not task.control_amplitude or all(
                env.surgery.beam.amplitude == amplitude for env in self.envs)):
            decoded, amplitudes = task.decode_action_arrays(actions[rows] if resetting else actions)
            if not resetting:  # every row decoded, in order (fresh arrays)
                return decoded, amplitudes, None
            thetas = np.zeros((self.num_envs, 3))
            thetas[rows] = decoded
            if amplitudes is None:
                return thetas, None, None
            full = np.ones(self.num_envs)
            full[rows] = amplitudes
            return thetas, full, None
        thetas = np.zeros((self.num_envs, 3))
        commands: list = [None] * self.num_envs
        for i in (range(self.num_envs) if rows is None else rows.tolist()):
            commands[i] = self.envs[i].task.command(actions[i])
            thetas[i] = commands[i].theta
        return thetas, None, commands

    def _batch_infos(self, infos) -> dict[str, Any]:
        """The N envs' infos in gymnasium's vector convention, as ``VectorEnv._add_info`` env by env builds them.

        The usual step (every env has the same keys, every value a number) takes one array per key, of
        the first env's value's type, all masked True, without the env-by-env loop; any other goes
        through ``_add_info``.
        """
        keys = list(infos[0])
        if all(list(info) == keys and all(_scalar(value) for value in info.values()) for info in infos):
            mask = np.ones(self.num_envs, dtype=np.bool_)
            batched: dict[str, Any] = {}
            for key in keys:
                batched[key] = np.array([info[key] for info in infos], dtype=type(infos[0][key]))
                batched[f"_{key}"] = mask.copy()
            return batched
        batched = {}
        for i, info in enumerate(infos):
            batched = self._add_info(batched, info, i)
        return batched

    def _stack(self, observations: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
        return {name: np.stack([o[name] for o in observations]) for name in observations[0]}

    def close_extras(self, **kwargs: Any) -> None:
        """Close every env (safe to call twice)."""
        for env in self.envs:
            env.close()


def _scalar(value) -> bool:
    """Whether an info value is a Python or NumPy number (an (N,) array of its type holds the N envs' values)."""
    kind = type(value)
    return kind in (int, float, bool) or issubclass(kind, np.number)


def make_ablation_vector_env(num_envs: int = 1, **kwargs: Any) -> TaskVectorEnv:
    """The ``vector_entry_point`` of ``lasersim/LaserAblation-v0``: a :class:`TaskVectorEnv` of :class:`LaserAblationEnv`."""
    return TaskVectorEnv(num_envs, LaserAblationEnv, **kwargs)
