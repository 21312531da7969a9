"""Tests of the built-in policies under one protocol (lasersim.envs.policies re-exports them) on the gym env's view."""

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
    env.reset(seed=0)
    view = env.view
    policy = RandomPolicy()
    draws = []
    for _ in range(2):
        policy.reset(seed=3)
        draws.append(np.array([policy.act(view).theta for _ in range(50)]))
    np.testing.assert_array_equal(draws[0], draws[1])
    assert (draws[0] >= view.theta_lower).all() and (draws[0] <= view.theta_upper).all()
    assert np.unique(draws[0][:, 0]).size == 50 and (draws[0][:, 2] == 0.0).all()
    # the same draws as a uniform sample of the env's float32 action box under the same seed
    expected = np.random.default_rng(3).uniform(env.action_space.low, env.action_space.high).astype(np.float32)
    np.testing.assert_array_equal(draws[0][0, :2], expected)
    policy.reset(seed=4)
    assert not np.array_equal(policy.act(view).theta, draws[0][0])


def test_perpendicular_and_planner_commands(env):
    env.reset(seed=0)
    view = env.view
    command = PerpendicularPolicy().act(view)
    np.testing.assert_array_equal(command.theta, np.zeros(3))
    assert command.amplitude is None and command.center is None
    theta = PlannerPolicy().act(view).theta
    assert (theta >= view.theta_lower).all() and (theta <= view.theta_upper).all()
    surgery = env.surgery
    # the planner's angle costs no more than the perpendicular one (the paper's objective)
    assert surgery.contour_cost(theta) <= surgery.contour_cost(np.zeros(3)) + 1e-12
    # and is the planner's own answer on the episode's options, fired as is (no float32 round trip)
    np.testing.assert_array_equal(theta, surgery.plan("planner"))
    env.step(PlannerPolicy().act(view))
    np.testing.assert_array_equal(env.unwrapped.last_record.planned_theta, theta)


def test_the_view_is_read_only_and_current(env):
    env.reset(seed=0)
    view = env.view
    for name in ("heights", "next_center", "theta_lower", "theta_upper", "grid_x", "grid_y"):
        with pytest.raises(ValueError):
            getattr(view, name)[...] = 0.0
    with pytest.raises(TypeError):
        view.planner_options["step"] = 1.0
    first = view.next_center
    env.step(np.zeros(2))
    assert view.pulse_index == 1 and not np.array_equal(view.next_center, first)
    np.testing.assert_array_equal(view.heights, env.surgery.tissue.heights)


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


def test_ppo_on_a_resection_task_acts_on_the_observation_at_its_map_size(tmp_path, env):
    from stable_baselines3 import PPO

    from lasersim.envs.resect_command import run_resection
    from lasersim.envs.resection_env import LaserResectionEnv

    options = {"arm": "none", "split": "train", "lesion": "train_3", "budget_factor": 0.05}
    small, large = LaserResectionEnv(map_size=8, **options), LaserResectionEnv(**options)
    try:
        PPO("MultiInputPolicy", small, seed=0, device="cpu").save(tmp_path / "model.zip")  # untrained weights
        policy = make_policy(f"ppo:{tmp_path / 'model.zip'}")
        expected_observation, _ = small.reset(seed=1)
        large.reset(seed=1)
        action, _ = policy.model.predict(expected_observation, deterministic=True)
        command = policy.act(large.view)  # the map-32 task, seen at the model's 8 x 8
        np.testing.assert_array_equal(command.center, large.task.decode_action(action).center)
        np.testing.assert_array_equal(command.theta, policy.act(large.view).theta)  # deterministic
        summary, _ = run_resection(large.task, policy, 1, "train_3")  # the loop of lasersim resect / benchmark
        assert summary["policy"] == "ppo" and summary["n_pulses"] == large.task.target.budget
        with pytest.raises(ConfigError, match="trained on observations"):
            policy.act(env.unwrapped.view)  # the ablation env's view
    finally:
        small.close()
        large.close()
