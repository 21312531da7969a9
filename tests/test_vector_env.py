"""Tests of lasersim.envs.vector_env: the batched vector env is N single envs, bit for bit, with next-step autoreset."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.error import ResetNeeded
from gymnasium.vector import AutoresetMode

import lasersim.envs  # noqa: F401  (registers the env)
from lasersim.envs.gym_env import ENV_ID
from lasersim.envs.vector_env import TaskVectorEnv
from lasersim.errors import ConfigError, NonFiniteError, ParameterError

SHORT = {"raster_size": [1.2e-3, 1.2e-3]}  # 2 x 2 pulses: episodes end within the test


def _assert_same_step(a, b) -> None:
    """Two vector steps (or resets) equal bit for bit: observations, rewards, flags, infos and their masks."""
    assert len(a) == len(b)
    for key in a[0]:
        np.testing.assert_array_equal(a[0][key], b[0][key], err_msg=key)
    for x, y in zip(a[1:-1], b[1:-1]):
        np.testing.assert_array_equal(x, y)
    assert sorted(a[-1]) == sorted(b[-1])
    for key in a[-1]:
        np.testing.assert_array_equal(a[-1][key], b[-1][key], err_msg=key)


@pytest.mark.parametrize(("arm", "limit"), [("none", 3), ("none", 5), ("kinematic", 3), ("kinematic", 5)])
def test_the_batched_env_is_the_sync_vector_env_bit_for_bit(arm, limit):
    """Seeded jitter, random actions, a time limit (3: truncation before the raster's 4 pulses; 5: termination)."""
    kwargs = {"config": {**SHORT, "raster_jitter": 1e-4}, "arm": arm, "max_episode_steps": limit}
    batched = gymnasium.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", **kwargs)
    sync = gymnasium.make_vec(ENV_ID, num_envs=3, vectorization_mode="sync", **kwargs)
    try:
        assert isinstance(batched, TaskVectorEnv) and batched.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
        assert batched.observation_space == sync.observation_space and batched.action_space == sync.action_space
        _assert_same_step(batched.reset(seed=5), sync.reset(seed=5))
        actions = np.random.default_rng(1).uniform(-0.7, 0.7, (12, 3, 2)).astype(np.float32)
        flags = []
        for action in actions:
            step = batched.step(action)
            _assert_same_step(step, sync.step(action))
            flags.append((step[2].copy(), step[3].copy()))
        terminated, truncated = np.array(flags).transpose(1, 0, 2)
        ended = truncated if limit < 4 else terminated  # the episode ends, and the resets after them, were compared
        assert ended.sum() == 3 * (12 // (min(limit, 4) + 1)) and not (truncated if limit > 4 else terminated).any()
        assert batched.observation_space.contains(step[0])
        for mine, theirs in zip(batched.envs, sync.envs):  # the tissues and the physics' heightfields too
            theirs = theirs.unwrapped.surgery
            np.testing.assert_array_equal(mine.surgery.tissue.heights, theirs.tissue.heights)
            np.testing.assert_array_equal(mine.surgery.tissue.overcut_depth, theirs.tissue.overcut_depth)
            np.testing.assert_array_equal(mine.surgery.model.hfield_data, theirs.model.hfield_data)
    finally:
        batched.close()
        sync.close()


def test_seeds_per_env_and_next_step_autoreset():
    env = TaskVectorEnv(2, config=SHORT, arm="none")
    single = gymnasium.make(ENV_ID, config=SHORT, arm="none")
    try:
        observation, info = env.reset(seed=[7, 7])
        np.testing.assert_array_equal(observation["height_patch_mm"][0], observation["height_patch_mm"][1])
        assert info["n_pulses"].tolist() == [4, 4] and info["_n_pulses"].all()
        action = np.zeros((2, 2), np.float32)
        for _ in range(4):
            _, rewards, terminated, _, info = env.step(action)
            assert (rewards > 0).all()
        assert terminated.all() and info["pulse_index"].tolist() == [3, 3]
        observation, rewards, terminated, truncated, info = env.step(np.full((2, 2), 0.5, np.float32))  # the reset step
        assert (rewards == 0).all() and not terminated.any() and not truncated.any()
        assert info["_n_pulses"].all() and "pulse_index" not in info
        first, _ = single.reset(seed=7)
        for key in first:
            np.testing.assert_array_equal(observation[key][0], single.reset(seed=7)[0][key])
        np.testing.assert_array_equal(observation["progress"], np.zeros((2, 1), np.float32))
        for surgery in (e.surgery for e in env.envs):
            assert surgery.pulse_index == 0 and np.array_equal(surgery.tissue.heights, surgery.tissue.pristine)
    finally:
        env.close()
        single.close()


def test_a_bad_action_anywhere_in_the_batch_fires_nothing():
    env = TaskVectorEnv(2, config=SHORT, arm="none")
    try:
        with pytest.raises(ResetNeeded):
            env.step(np.zeros((2, 2), np.float32))
        env.reset(seed=0)
        actions = np.array([[0.1, 0.2], [np.nan, 0.0]], np.float32)
        with pytest.raises(NonFiniteError):
            env.step(actions)
        with pytest.raises(ParameterError, match="2 rows"):
            env.step(np.zeros((3, 2), np.float32))
        for e in env.envs:
            assert e.surgery.pulse_index == 0 and np.array_equal(e.surgery.tissue.heights, e.surgery.tissue.pristine)
    finally:
        env.close()


def test_bad_arguments_are_named():
    with pytest.raises(ParameterError, match="num_envs"):
        TaskVectorEnv(0, config=SHORT, arm="none")
    with pytest.raises(ParameterError, match="max_episode_steps"):
        TaskVectorEnv(1, config=SHORT, arm="none", max_episode_steps=0)
    with pytest.raises(ConfigError, match="render"):
        TaskVectorEnv(1, config=SHORT, arm="none", render_mode="rgb_array")
    env = TaskVectorEnv(2, config=SHORT, arm="none")
    with pytest.raises(ParameterError, match="2 seeds"):
        env.reset(seed=[1, 2, 3])
    env.close()
    env.close()
