"""Tests of lasersim.envs.resection_observer: the observation at another map size is the env's, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from lasersim.envs.resection_env import LaserResectionEnv
from lasersim.envs.resection_observer import ResectionObserver
from lasersim.errors import ParameterError

OPTIONS = {"arm": "none", "split": "train", "budget_factor": 0.05}
"""Randomised (train split), a few pulses per episode."""


def _assert_same(observed: dict, expected: dict) -> None:
    assert observed.keys() == expected.keys()
    for key in expected:
        assert observed[key].dtype == expected[key].dtype == np.float32
        np.testing.assert_array_equal(observed[key], expected[key], err_msg=key)


def test_observation_at_another_map_size_equals_that_envs_bit_for_bit():
    small = LaserResectionEnv(map_size=16, **OPTIONS)  # what the model was trained on
    large = LaserResectionEnv(**OPTIONS)  # a task at the default map size (the benchmark's)
    try:
        assert large.task.config.map_size == 32
        observer = ResectionObserver(large.task, 16)
        rng = np.random.default_rng(5)
        for seed, lesion in ((3, "train_3"), (4, "train_5")):  # a second episode: the maps are rebuilt
            expected, _ = small.reset(seed=seed, options={"lesion": lesion})
            own, _ = large.reset(seed=seed, options={"lesion": lesion})
            assert np.any(large.task.draw.registration != 0.0)  # the scan as registered is shifted
            for _ in range(4):
                _assert_same(observer.observation(), expected)
                assert own["surface_depth_mm"].shape == (32 * 32,)  # the task keeps its own size
                np.testing.assert_array_equal(large.task.observation()["target_thickness_mm"],
                                              own["target_thickness_mm"])  # and its own maps
                action = rng.uniform(-1.0, 1.0, 5).astype(np.float32)
                expected, *_ = small.step(action)
                own, *_ = large.step(action)
            assert expected["surface_depth_mm"].any()  # the pulses cut: the state moved
        _assert_same(ResectionObserver(large.task, 32).observation(), own)  # the task's own size: its own
    finally:
        small.close()
        large.close()


def test_a_bad_map_size_is_a_parameter_error():
    env = LaserResectionEnv(map_size=8, **OPTIONS)
    try:
        with pytest.raises(ParameterError, match="map_size"):
            ResectionObserver(env.task, 2)
    finally:
        env.close()
