"""Tests of lasersim.envs.policies: the comparison policies under one interface."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from lasersim.envs.evaluation import compare
from lasersim.envs.gym_env import LaserAblationEnv
from lasersim.envs.policies import (
    PerpendicularPolicy,
    PlannerPolicy,
    Policy,
    PPOPolicy,
    RandomPolicy,
    make_policy,
    require_stable_baselines3,
)
from lasersim.errors import ConfigError

SHORT = {"raster_size": [2.4e-3, 1.2e-3]}


@pytest.fixture(scope="module")
def env():
    env = LaserAblationEnv(SHORT, arm="kinematic")
    yield env
    env.close()


def test_make_policy_names_and_interface():
    for spec, kind in (("random", RandomPolicy), ("perpendicular", PerpendicularPolicy), ("planner", PlannerPolicy)):
        policy = make_policy(spec)
        assert isinstance(policy, kind) and isinstance(policy, Policy) and policy.name == spec
    with pytest.raises(ConfigError, match="unknown policy"):
        make_policy("greedy")
    with pytest.raises(ConfigError, match="no PPO model"):
        make_policy("ppo:/nonexistent/model.zip")


def test_random_policy_is_seeded_and_inside_the_box(env):
    observation, _ = env.reset(seed=0)
    policy = RandomPolicy()
    draws = []
    for _ in range(2):
        policy.reset(seed=3)
        draws.append(np.array([policy.act(observation, env) for _ in range(50)]))
    np.testing.assert_array_equal(draws[0], draws[1])
    assert all(env.action_space.contains(a) for a in draws[0])
    policy.reset(seed=4)
    assert not np.array_equal(policy.act(observation, env), draws[0][0])


def test_perpendicular_and_planner_actions(env):
    observation, _ = env.reset(seed=0)
    np.testing.assert_array_equal(PerpendicularPolicy().act(observation, env), np.zeros(2, np.float32))
    action = PlannerPolicy().act(observation, env)
    assert env.action_space.contains(action)
    surgery = env.surgery
    # the planner's angle costs no more than the perpendicular one (the paper's objective)
    theta = env.task.decode_action(action)[0]
    assert surgery.contour_cost(theta) <= surgery.contour_cost(np.zeros(3)) + 1e-12


def test_planner_beats_random_and_perpendicular_over_five_seeded_episodes():
    """Default raster, kinematic arm for speed.

    The physics arm gives the same ranking (measured: over-cut 5.97 / 4.46 / 0.171 mm^3 for
    random / perpendicular / planner with physics, 6.00 / 4.46 / 0.162 kinematic; the arms
    differ by the settle error only, see test_gym_env).
    """
    results = compare(["random", "perpendicular", "planner"], episodes=5, seed=0, arm="kinematic")
    planner = results["planner"]
    for other in ("random", "perpendicular"):
        assert planner["overcut_mm3_mean"] < results[other]["overcut_mm3_mean"]
        assert planner["removed_target_mm3_mean"] >= results[other]["removed_target_mm3_mean"]
    assert results["perpendicular"]["overcut_mm3_mean"] > 0.0


def test_ppo_policy_needs_a_model_file(tmp_path):
    with pytest.raises(ConfigError, match="no PPO model"):
        PPOPolicy(tmp_path)


def test_missing_extra_is_a_clear_config_error(monkeypatch, tmp_path):
    (tmp_path / "model.zip").write_bytes(b"not a model")
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)  # what an absent package looks like to import
    with pytest.raises(ConfigError, match=r"lasersim\[rl\]"):
        require_stable_baselines3()
    with pytest.raises(ConfigError, match=r"lasersim\[rl\]"):
        make_policy(f"ppo:{tmp_path / 'model.zip'}")
