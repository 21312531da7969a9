"""Tests of lasersim.envs.training: a PPO smoke run that saves and reloads its model."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

pytest.importorskip("stable_baselines3", reason="PPO needs the optional extra lasersim[rl] (stable-baselines3)")

import torch  # noqa: E402 (after the importorskip: installed with stable-baselines3)

from lasersim.envs import training
from lasersim.envs.commands import train_command
from lasersim.envs.episode import run_episode
from lasersim.envs.gym_env import LaserAblationEnv
from lasersim.cli import main
from lasersim.envs.resection_env import ENV_ID as RESECTION_ENV_ID
from lasersim.envs.resection_env import LaserResectionEnv
from lasersim.envs.surgery import LaserSurgery
from lasersim.envs.policies import PPOPolicy, make_policy
from lasersim.errors import ConfigError, ParameterError

SHORT = {"raster_size": [2.4e-3, 1.2e-3]}


def test_ppo_smoke_run_saves_and_reloads(tmp_path, monkeypatch):
    monkeypatch.setitem(training.ENV_KWARGS, training.ENV_ID, {"arm": "kinematic", "config": SHORT})
    trained = {}
    original = training.train

    def keep_model(*args, **kwargs):
        model, summary = original(*args, **kwargs)
        trained["model"] = model
        return model, summary

    monkeypatch.setattr(training, "train", keep_model)
    out = tmp_path / "ppo"
    args = argparse.Namespace(algorithm="ppo", timesteps=256, out=str(out), seed=0)  # no --env: the ablation env
    assert train_command(args) == 0
    assert sorted(p.name for p in out.iterdir()) == ["model.zip", "summary.json"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary folder left
    summary = json.loads((out / "summary.json").read_text())
    assert summary["timesteps"] == 256 and summary["episodes_finished"] >= 1
    assert summary["env_kwargs"]["arm"] == "kinematic" and summary["env_id"] == "lasersim/LaserAblation-v0"

    policy = make_policy(f"ppo:{out / 'model.zip'}")
    assert isinstance(policy, PPOPolicy)
    env = LaserAblationEnv(SHORT, arm="kinematic")
    observation, _ = env.reset(seed=0)
    command = policy.act(env.view)  # acts on the env's observation of the view
    action = np.asarray(policy.model.predict(observation, deterministic=True)[0], dtype=np.float32)
    assert env.action_space.contains(action)
    np.testing.assert_array_equal(command.theta, env.task.decode_action(action).theta)
    # the reloaded network is the one that was trained: same weights, same deterministic action
    saved = trained["model"].policy.state_dict()
    loaded = policy.model.policy.state_dict()
    assert saved.keys() == loaded.keys()
    for key in saved:
        np.testing.assert_array_equal(saved[key].numpy(), loaded[key].numpy())
    expected, _ = trained["model"].predict(observation, deterministic=True)
    np.testing.assert_array_equal(action, expected)
    env.close()
    # the same policy runs under the episode loop (lasersim episode) on the view's default task
    surgery = LaserSurgery(SHORT, arm="kinematic")
    result = run_episode(surgery, f"ppo:{out}", seed=0)
    assert result.policy == "ppo" and len(result.records) == surgery.n_pulses
    np.testing.assert_array_equal(result.records[0].planned_theta, command.theta)
    surgery.close()


def test_bad_timesteps_write_nothing(tmp_path):
    out = tmp_path / "ppo"
    with pytest.raises(ParameterError):
        train_command(argparse.Namespace(algorithm="ppo", timesteps=0, out=str(out), seed=0))
    assert list(tmp_path.iterdir()) == []


def test_a_corrupt_model_file_is_a_config_error(tmp_path):
    (tmp_path / "model.zip").write_bytes(b"not a zip")
    with pytest.raises(ConfigError, match="cannot load"):
        PPOPolicy(tmp_path / "model.zip")


def test_training_is_deterministic_under_a_seed(monkeypatch):
    monkeypatch.setitem(training.HYPERPARAMETERS, "n_steps", 64)  # one short rollout and update
    weights = []
    for _ in range(2):
        model, summary = training.train(64, seed=3, config=SHORT)
        weights.append({key: value.numpy().copy() for key, value in model.policy.state_dict().items()})
        assert summary["timesteps"] == 64
    for key in weights[0]:
        np.testing.assert_array_equal(weights[0][key], weights[1][key])


def _tiny_resection_options(monkeypatch) -> None:
    """Rollouts of 128 pulses on one small lesion, 8 x 8 maps, episodes of a few dozen pulses."""
    monkeypatch.setitem(training.HYPERPARAMETERS, "n_steps", 128)
    options = {**training.ENV_KWARGS[RESECTION_ENV_ID], "lesion": "train_3", "map_size": 8, "budget_factor": 0.2}
    monkeypatch.setitem(training.ENV_KWARGS, RESECTION_ENV_ID, options)


def test_a_tiny_resection_run_writes_whole_outputs(tmp_path, monkeypatch):
    _tiny_resection_options(monkeypatch)
    out = tmp_path / "ppo"
    assert main(["train", "ppo", "--env", RESECTION_ENV_ID, "--timesteps", "256", "--seed", "4",
                 "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["model.zip", "summary.json"]
    assert [p.name for p in tmp_path.iterdir()] == ["ppo"]  # no temporary folder left
    summary = json.loads((out / "summary.json").read_text())
    assert summary["env_id"] == RESECTION_ENV_ID and summary["seed"] == 4 and summary["timesteps"] == 256
    assert summary["env_kwargs"]["arm"] == "none" and summary["env_kwargs"]["split"] == "train"
    assert summary["randomized"] is True and summary["task_config"]["map_size"] == 8
    assert summary["torch_threads"] == 1 and summary["wall_s"] > 0.0
    returns = summary["episode_return_last10_mean"]
    assert summary["episodes_finished"] >= 1 and np.isfinite(returns)
    assert PPOPolicy(out).shapes["surface_depth_mm"] == (64,)


def test_a_bad_env_is_one_line_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "ppo"
    assert main(["train", "ppo", "--env", "lasersim/Nope-v0", "--timesteps", "10", "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and "--env" in error and "lasersim/LaserResection-v0" in error
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(ConfigError, match="--env"):
        training.train(10, env_id="LaserResection-v0")  # the namespace is part of the id


def _tiny_resection_run(monkeypatch, timesteps: int = 128, seed: int = 4):
    _tiny_resection_options(monkeypatch)
    return training.train(timesteps, seed, RESECTION_ENV_ID)


def test_resection_training_is_deterministic_and_records_its_settings(monkeypatch):
    (first, summary), (second, _) = _tiny_resection_run(monkeypatch), _tiny_resection_run(monkeypatch)
    for key, value in first.policy.state_dict().items():
        np.testing.assert_array_equal(value.numpy(), second.policy.state_dict()[key].numpy(), err_msg=key)
    assert summary["settings"] == training.RESECTION_SETTINGS
    assert summary["hyperparameters"]["gamma"] == training.RESECTION_SETTINGS["hyperparameters"]["gamma"]
    assert first.use_sde and first.policy.squash_output and summary["episodes_finished"] >= 1
    curve = summary["return_curve"]
    assert curve[-1]["timesteps"] <= summary["timesteps"] and sum(p["episodes"] for p in curve) == summary[
        "episodes_finished"]


def test_the_amplitude_starts_shallow_and_has_no_dead_zone(monkeypatch):
    """The squashed mean amplitude starts at amplitude_init; far below the box it still moves with the bias."""
    env = LaserResectionEnv(arm="none", split="train", map_size=8)
    try:
        model = training.build_model(env, RESECTION_ENV_ID)  # the network training starts from
        observation, _ = env.reset(seed=0, options={"lesion": "train_3"})
        fractions = []
        for bias in (None, -4.0, -5.0):  # None: as initialised; -4, -5: pre-squash means far below -1
            if bias is not None:  # the pre-squash mean amplitude is the bias alone
                with torch.no_grad():
                    model.policy.action_net.weight[4] = 0.0
                    model.policy.action_net.bias[4] = bias
            action, _ = model.predict(observation, deterministic=True)
            command = env.task.decode_action(action)
            fractions.append(command.amplitude / env.task.nominal_beam.amplitude)
        init = training.RESECTION_SETTINGS["amplitude_init"]
        assert abs(fractions[0] - init) < 0.01 * init + 1e-3
        expected = [(1.0 + np.tanh(b)) / 2 for b in (-4.0, -5.0)]  # the closed form of the squash
        np.testing.assert_allclose(fractions[1:], expected, rtol=1e-3)
        assert fractions[1] > fractions[2] > 0.0  # no flat region: a lower mean fires a shallower pulse
    finally:
        env.close()


def test_return_curve_windows_consecutive_episodes():
    curve = training.return_curve([1.0, 2.0, 3.0, 4.0, 5.0], [10, 20, 30, 40, 50], points=2)
    assert curve == [{"timesteps": 60, "episodes": 3, "mean_return": 2.0},
                     {"timesteps": 150, "episodes": 2, "mean_return": 4.5}]
    assert training.return_curve([], []) == []
