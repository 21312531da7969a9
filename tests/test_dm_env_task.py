"""Tests of lasersim.envs.dm_env_task: the dm_control environment of the ablation task."""

from __future__ import annotations

import unittest

import dm_env
import numpy as np
from dm_env import test_utils

from lasersim.envs.ablation_task import AblationTask
from lasersim.envs.dm_env_task import LaserAblationEnvironment, LaserAblationTask, SurgeryPhysics, make_dm_env
from lasersim.envs.gym_env import LaserAblationEnv
from lasersim.envs.surgery import EpisodeConfig, LaserSurgery

SHORT = {"raster_size": [2.4e-3, 1.2e-3]}
"""A 6-pulse raster: the action sequence below reaches the end of an episode twice."""

_SURGERY: list[LaserSurgery] = []


def _shared_surgery() -> LaserSurgery:
    """One LaserSurgery (the heavy part: scene, IK) behind every fresh environment of the mixin."""
    if not _SURGERY:
        _SURGERY.append(LaserSurgery(EpisodeConfig.from_dict(SHORT), arm="kinematic"))
    return _SURGERY[0]


class LaserAblationEnvironmentTest(test_utils.EnvironmentTestMixin, unittest.TestCase):
    def make_object_under_test(self):
        task = AblationTask(_shared_surgery())
        return LaserAblationEnvironment(SurgeryPhysics.from_task(task), LaserAblationTask(task, random=0))

    def make_action_sequence(self):
        """Two whole episodes and a step into a third (moderate tilts: every pose is reachable)."""
        rng = np.random.default_rng(0)
        for _ in range(2 * _shared_surgery().n_pulses + 2):
            yield rng.uniform(-0.35, 0.35, size=2)

    def test_episode_ends_with_discount_zero_after_the_raster(self):
        timestep = self.environment.reset()
        steps = 0
        while not timestep.last():
            timestep = self.environment.step(np.zeros(2))
            steps += 1
        self.assertEqual(steps, _shared_surgery().n_pulses)
        self.assertEqual(timestep.discount, 0.0)

    def test_physics_wraps_the_surgery_data_without_copying(self):
        physics = self.environment.physics
        self.assertIs(physics.data.ptr, physics.surgery.data)
        self.assertIs(physics.model.ptr, physics.surgery.model)


def test_dm_env_and_gym_env_give_the_same_episode():
    """Same seed, same actions: the dm_env rewards and tissue equal the gymnasium env's."""
    actions = np.random.default_rng(1).uniform(-0.3, 0.3, size=(6, 2)).astype(np.float32)
    gym_env = LaserAblationEnv(SHORT, arm="kinematic")
    dm = make_dm_env(SHORT, arm="kinematic", random=np.random.RandomState(5))
    seed = np.random.RandomState(5).randint(2**31 - 1)
    gym_env.reset(seed=0)
    gym_env.surgery.reset(seed=seed)  # the episode seed dm's task draws first
    dm.reset()
    for action in actions:
        _, reward, *_ = gym_env.step(action)
        timestep = dm.step(action.astype(np.float64))
        assert timestep.reward == reward
    assert timestep.step_type is dm_env.StepType.LAST
    np.testing.assert_array_equal(gym_env.surgery.tissue.heights, dm.physics.surgery.tissue.heights)
    gym_env.close()
    dm.close()


def test_a_bad_random_or_task_option_is_a_named_error_before_the_scene_is_built():
    import pytest

    from lasersim.errors import ConfigError, ParameterError

    for random in ("abc", -1, 2**32, 1.5, True):
        with pytest.raises(ParameterError, match="random"):
            make_dm_env(SHORT, arm="kinematic", random=random)
    with pytest.raises(ParameterError, match="control_amplitude"):
        make_dm_env(SHORT, arm="kinematic", control_amplitude="no")
    with pytest.raises(ConfigError, match="unknown task option"):
        make_dm_env(SHORT, arm="kinematic", overcut=1.0)


def test_physics_render_draws_the_work_cell_and_the_carved_tissue():
    """dm_control's ``physics.render`` gives a real frame, and after a pulse it shows the crater."""
    env = make_dm_env(SHORT, arm="kinematic", random=0)
    env.reset()
    physics = env.physics
    before = physics.render(240, 320, camera_id="closeup")
    assert before.shape == (240, 320, 3) and before.dtype == np.uint8 and before.std() > 10
    wide = physics.render(240, 320, camera_id="wide")
    assert np.abs(wide.astype(int) - before.astype(int)).mean() > 10  # another view, not a blank
    env.step(np.zeros(2))
    after = physics.render(240, 320, camera_id="closeup")
    changed = np.abs(after.astype(int) - before.astype(int)).sum(axis=2) > 30
    assert 50 < changed.sum() < 0.5 * changed.size  # a crater's worth of pixels, not the whole frame
    # coloured by cut depth: the crater's pixels take viridis hues (blue-green), the tissue is pink
    red, green, blue = (after[..., k].astype(int) for k in range(3))
    viridis = changed & (np.maximum(green, blue) > red + 20)
    assert viridis.sum() > 0.3 * changed.sum() and not (np.maximum(green, blue) > red + 20)[~changed].any()
    env.reset()
    np.testing.assert_array_equal(physics.render(240, 320, camera_id="closeup"), before)
    env.close()
