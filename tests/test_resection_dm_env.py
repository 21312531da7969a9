"""Tests of lasersim.envs.resection_dm_env: the resection task as a dm_control environment."""

from __future__ import annotations

import unittest

import dm_env
import numpy as np
from dm_env import test_utils

from lasersim.envs.resection_dm_env import (
    LaserResectionEnvironment,
    LaserResectionTask,
    ResectionPhysics,
    make_resection_dm_env,
)
from lasersim.envs.resection_env import LaserResectionEnv
from lasersim.envs.resection_task import ResectionTask
from lasersim.envs.surgery import LaserSurgery

OPTIONS = {"budget_factor": 0.05, "map_size": 8}
LESION = "train_3"
_TASK: list[ResectionTask] = []


def _shared_task() -> ResectionTask:
    """One task (scene, IK, the placed lesion) behind every fresh environment of the mixin."""
    if not _TASK:
        _TASK.append(ResectionTask(LaserSurgery(arm="kinematic"), OPTIONS, lesion=LESION))
    return _TASK[0]


class LaserResectionEnvironmentTest(test_utils.EnvironmentTestMixin, unittest.TestCase):
    def make_object_under_test(self):
        task = _shared_task()
        return LaserResectionEnvironment(ResectionPhysics.from_task(task), LaserResectionTask(task, random=0))

    def make_action_sequence(self):
        rng = np.random.default_rng(0)
        for _ in range(12):
            yield rng.uniform(-1.0, 1.0, size=5)

    def test_truncation_at_the_budget_has_discount_one(self):
        timestep = self.environment.reset()
        steps = 0
        while not timestep.last():
            timestep = self.environment.step(np.array([1.0, 1.0, 0.0, 0.0, -1.0]))  # tiny pulses: never complete
            steps += 1
        self.assertEqual(steps, _shared_task().target.budget)
        self.assertEqual(timestep.discount, 1.0)


def test_dm_env_and_gym_env_give_the_same_episode():
    """Same episode seed, same actions: equal rewards and tissue."""
    actions = np.random.default_rng(1).uniform(-1, 1, size=(3, 5)).astype(np.float32)
    gym_env = LaserResectionEnv(arm="kinematic", lesion=LESION, **OPTIONS)
    dm = make_resection_dm_env(arm="kinematic", lesion=LESION, random=np.random.RandomState(5), **OPTIONS)
    seed = np.random.RandomState(5).randint(2**31 - 1)
    dm.reset()
    gym_env.reset(seed=0)
    gym_env.task.reset(seed)  # the episode seed dm's task draws first
    for action in actions:
        _, reward, *_ = gym_env.step(action)
        timestep = dm.step(action.astype(np.float64))
        assert timestep.reward == reward
    assert timestep.step_type in (dm_env.StepType.MID, dm_env.StepType.LAST)
    np.testing.assert_array_equal(gym_env.surgery.tissue.heights, dm.physics.surgery.tissue.heights)
    gym_env.close()
    dm.close()


def test_physics_render_shows_the_carved_and_coloured_tissue_when_first_called_after_pulses():
    """The first ``physics.render`` (its GL context made then) shows the pulses fired before it, coloured."""
    dm = make_resection_dm_env(arm="kinematic", lesion=LESION, random=0, **OPTIONS)
    dm.reset()
    pristine = dm.physics.render(240, 320, camera_id="closeup")
    dm.close()
    dm = make_resection_dm_env(arm="kinematic", lesion=LESION, random=0, **OPTIONS)
    dm.reset()
    for _ in range(3):
        dm.step(np.array([0.0, 0.0, 0.0, 0.0, 1.0]))  # full pulses at the map's centre
    carved = dm.physics.render(240, 320, camera_id="closeup").astype(int)
    dm.close()
    changed = np.abs(carved - pristine.astype(int)).sum(axis=2) > 30
    assert changed.sum() > 50
    red, green, blue = carved[..., 0], carved[..., 1], carved[..., 2]
    assert ((np.maximum(green, blue) > red + 20) | (green < 0.3 * red))[changed].mean() > 0.3  # viridis or crimson
