"""Tests of lasersim/LaserResection-v0: checkers, determinism, vector envs, transactions, metrics in info."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import lasersim.envs  # noqa: F401  (registers the env)
from lasersim.envs.resection_env import ENV_ID, LaserResectionEnv
from lasersim.errors import ConfigError, NonFiniteError, ParameterError, ShapeError
from lasersim.resection_metrics import METRIC_KEYS

LESION = "train_3"
"""A train lesion (fast to place); no test-split lesion is tuned on here."""
SHORT = {"budget_factor": 0.05, "map_size": 8}
"""A few-pulse budget and small maps: the suite stays fast."""


@pytest.fixture(scope="module")
def env():
    environment = LaserResectionEnv(arm="kinematic", lesion=LESION, **SHORT)
    yield environment
    environment.close()


def test_gymnasium_and_sb3_checkers_pass_without_warnings(env):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym_check_env(env, skip_render_check=True)
        sb3_check_env(env, warn=True)


def _episode(env, seed: int, steps: int = 3):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    out = [obs]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 5).astype(np.float32))
        out.append((obs, reward, info))
        if terminated or truncated:
            break
    return out, env.unwrapped.surgery.tissue.heights.copy()


def test_same_seed_same_episode_bit_for_bit_with_randomisation_on(env):
    assert env.task.randomized  # train split: on by default
    first, heights = _episode(env, 11)
    second, heights_again = _episode(env, 11)
    np.testing.assert_array_equal(heights, heights_again)
    for a, b in zip(first[1:], second[1:]):
        assert a[1] == b[1]
        for key in a[0]:
            np.testing.assert_array_equal(a[0][key], b[0][key])
    _, other = _episode(env, 12)
    assert not np.array_equal(heights, other)  # the randomisation moved something


def _recorded_episode(contour_cost: bool):
    """A seeded 4-step episode of the kinematic env and the pulse records its task fired."""
    environment = LaserResectionEnv(arm="kinematic", lesion=LESION, contour_cost=contour_cost, **SHORT)
    records, fire = [], environment.task.fire

    def recorded(command):
        outcome = fire(command)
        records.append(outcome[0])
        return outcome

    environment.task.fire = recorded
    try:
        return _episode(environment, 5, steps=4), records
    finally:
        environment.close()


def test_contour_cost_option_changes_only_the_records_cost():
    (full, full_heights), full_records = _recorded_episode(True)
    (lean, lean_heights), lean_records = _recorded_episode(False)
    np.testing.assert_array_equal(full_heights, lean_heights)
    for a, b in zip(full[1:], lean[1:]):
        assert a[1] == b[1] and a[2].keys() == b[2].keys()
        for key in a[0]:
            np.testing.assert_array_equal(a[0][key], b[0][key])
    fired = [(a, b) for a, b in zip(full_records, lean_records) if a is not None]
    assert fired and all(np.isfinite(a.contour_cost_m) and np.isnan(b.contour_cost_m) for a, b in fired)
    with pytest.raises(ParameterError, match="contour_cost"):
        LaserResectionEnv(arm="none", lesion=LESION, contour_cost="no", **SHORT)


def test_metrics_keys_and_reward_components_in_info(env):
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.array([0, 0, 0, 0, 1], np.float32))
    for key in (*METRIC_KEYS, "n_pulses"):
        assert key in info
    components = [info[k] for k in ("reward_removed_target", "reward_overcut", "reward_critical", "reward_pulse")]
    assert reward == pytest.approx(sum(components), abs=1e-12)
    assert info["removed_mm3"] == pytest.approx(
        info["removed_target_mm3"] + info["overcut_mm3"] + info["critical_mm3"], abs=1e-9)
    # the metrics' removed volume is the tissue's own carved volume
    assert info["removed_mm3"] == pytest.approx(env.surgery.tissue.totals.removed_mm3, rel=1e-9)


def test_rejected_action_changes_nothing(env):
    env.reset(seed=0)
    env.step(np.zeros(5, np.float32))
    heights, steps, metrics = env.surgery.tissue.heights.copy(), env.task.steps, dict(env.task.metrics)
    for bad, error in ((np.full(5, np.nan), NonFiniteError), (np.zeros(4), ShapeError), ("abc", ShapeError)):
        with pytest.raises(error):
            env.step(bad)
    np.testing.assert_array_equal(env.surgery.tissue.heights, heights)
    assert env.task.steps == steps and env.task.metrics == metrics


def test_truncated_at_the_budget_and_budget_formula(env):
    env.reset(seed=0)
    target = env.task.target
    pulses = np.ceil(target.grid.target_mm3 / (env.task.nominal_beam.plane_integral() * 1e9))
    assert target.budget == max(1, int(np.ceil(SHORT["budget_factor"] * (pulses + len(target.lattice)))))
    truncated, steps = False, 0
    while not truncated:
        *_, terminated, truncated, _ = env.step(np.array([1, 1, 0, 0, -1], np.float32))  # corner, tiny pulses
        steps += 1
        assert not terminated
    assert steps == target.budget


def test_reset_options_name_the_lesion_and_unknown_ones_are_refused(env):
    _, info = env.reset(seed=0, options={"lesion": "train_5"})
    assert info["lesion"] == "train_5"
    with pytest.raises(ConfigError, match="reset option"):
        env.reset(seed=0, options={"lesoin": "x"})
    with pytest.raises(ConfigError, match="lesion"):
        env.reset(seed=0, options={"lesion": "no_such_lesion"})


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_make_vec_sync_and_async_step(mode):
    envs = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode=mode, arm="kinematic", lesion=LESION, **SHORT)
    try:
        obs, _ = envs.reset(seed=[1, 2])
        assert obs["surface_depth_mm"].shape == (2, SHORT["map_size"] ** 2)
        obs, reward, *_ = envs.step(np.zeros((2, 5), np.float32))
        assert reward.shape == (2,) and np.isfinite(reward).all()
    finally:
        envs.close()
