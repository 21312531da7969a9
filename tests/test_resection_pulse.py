"""Tests of lasersim.envs.resection_pulse: the compiled resection pulse is the surgery's own, bit for bit."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

import lasersim.envs  # noqa: F401  (registers the envs)
from lasersim.beam import GaussianBeam
from lasersim.envs import resection_pulse
from lasersim.envs.resection_env import ENV_ID
from lasersim.errors import ConfigError, ParameterError
from lasersim.super_gaussian import SuperGaussianBeam

LESION = "train_3"


def _env(arm: str, compiled: bool, **options):
    env = gymnasium.make(ENV_ID, arm=arm, lesion=LESION, map_size=8, terminate_on_critical=False, **options)
    env.unwrapped.task.compiled = compiled
    return env


def _state(env) -> list:
    surgery = env.unwrapped.surgery
    tissue = surgery.tissue
    return [tissue.heights.copy(), tissue.overcut_depth.copy(), tissue._row_top.copy(), tissue.totals,
            tissue._lowest, tissue.n_pulses, surgery.pulse_index, np.array(surgery.model.hfield_data),
            surgery.data.qpos.copy(), surgery.laser_axis()]


def _same(a, b) -> bool:
    return all(np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y for x, y in zip(a, b, strict=True))


def _record(record) -> list:
    """A record's fields but its timings (wall times)."""
    if record is None:
        return [None]
    return [record.index, record.planned_theta, record.planned_direction, record.delivered_direction,
            record.planned_center, record.delivered_center, record.ik.q, record.ik.converged, record.volumes,
            np.float64(record.contour_cost_m).tobytes(), record.settle_steps, record.settled, record.window]


@pytest.mark.parametrize("arm, options", [("none", {}), ("none", {"randomize": False, "contour_cost": False}),
                                          ("kinematic", {}), ("kinematic", {"randomize": False})])
def test_the_compiled_pulse_is_the_surgerys_own_over_random_pulses(arm, options):
    """Tilted, weak and full pulses over the centre box (a deepening cavity, void pulses included): every record,
    observation, reward, info and the tissue's and MuJoCo's arrays equal the own path's after each step."""
    envs = [_env(arm, compiled, **options) for compiled in (True, False)]
    taken = []
    fire = envs[0].unwrapped.task._pulse.fire

    def spy(*args):
        record = fire(*args)
        taken.append(record is not None)
        return record

    envs[0].unwrapped.task._pulse.fire = spy
    records = [[], []]
    for k, env in enumerate(envs):
        task_fire = env.unwrapped.task.fire

        def logged(command, task_fire=task_fire, k=k):
            outcome = task_fire(command)
            records[k].append(outcome[0])
            return outcome

        env.unwrapped.task.fire = logged
    rng = np.random.default_rng(4)
    outputs = [env.reset(seed=5) for env in envs]
    assert _same(_state(envs[0]), _state(envs[1]))
    for step in range(60):
        action = rng.uniform(-1.0, 1.0, 5).astype(np.float32)
        action[4] = 1.0 if step % 3 else action[4]
        if step % 2:  # half the pulses at one spot: a cavity deep enough for void pulses
            action[:2] = 0.1, -0.2
        outputs = [env.step(action) for env in envs]
        (obs, reward, terminated, truncated, info), (ref_obs, ref_reward, *ends, ref_info) = outputs
        assert all(np.array_equal(obs[key], ref_obs[key]) for key in obs)
        assert reward == ref_reward and [terminated, truncated] == ends
        assert {k: v for k, v in info.items() if k != "wall_s"} == {k: v for k, v in ref_info.items() if k != "wall_s"}
        assert _same(_record(records[0][-1]), _record(records[1][-1]))
        assert _same(_state(envs[0]), _state(envs[1]))
    assert sum(taken) > 30 and None in records[0]  # the compiled path fired, and void pulses were refused alike
    for env in envs:
        env.close()


def test_a_too_deep_pulse_raises_the_surgerys_error_and_changes_nothing():
    env = _env("kinematic", True, randomize=False)
    env.reset(seed=1)
    surgery, task = env.unwrapped.surgery, env.unwrapped.task
    command = task.decode_action(np.array([0.1, -0.2, 0.0, 0.0, 1.0]))
    pulse = resection_pulse.CompiledPulse()
    for _ in range(40):
        before = _state(env)
        try:
            record = pulse.fire(surgery, command.theta, command.amplitude, command.center, True)
        except ConfigError as error:
            assert "deeper than the heightfield holds" in str(error)
            assert _same(_state(env), before)  # heights, record, hfield, arm and counters as they were
            with pytest.raises(ConfigError, match="deeper than the heightfield holds"):  # the own path agrees
                surgery.fire(command.theta, command.amplitude, center=command.center)
            assert _same(_state(env), before)
            break
        assert record is not None
    else:
        pytest.fail("no pulse cut too deep")
    env.close()


def test_pulses_off_the_common_case_are_left_to_the_own_path_unchanged():
    """A centre off the grid, a non-finite angle or amplitude, another dtype: None and nothing changed; the own
    path then raises its named error."""
    env = _env("none", True)
    env.reset(seed=0)
    surgery = env.unwrapped.surgery
    pulse, before = resection_pulse.CompiledPulse(), _state(env)
    theta, center = np.zeros(3), surgery.tissue.x[[0, 0]] + 1e-3
    for args in ((theta, 1e-4, np.array([surgery.tissue.x[0] - 1e-3, center[1]])),
                 (np.array([np.nan, 0.0, 0.0]), 1e-4, center), (theta, np.inf, center), (theta, 1e-4, center.tolist()),
                 (theta.astype(np.float32), 1e-4, center)):
        assert pulse.fire(surgery, *args, True) is None
        assert _same(_state(env), before)
    with pytest.raises(ParameterError, match="off the tissue grid"):
        surgery.fire(theta, 1e-4, center=np.array([surgery.tissue.x[0] - 1e-3, center[1]]))
    env.close()


def test_supports_the_gaussian_none_and_kinematic_arms_only():
    env = _env("none", True)
    surgery = env.unwrapped.surgery
    assert resection_pulse.supports(surgery) and type(surgery.beam) is GaussianBeam
    surgery.use_profiles(tissue_beam=SuperGaussianBeam(surgery.beam.amplitude, surgery.beam.sigma, 2.0))
    assert not resection_pulse.supports(surgery)
    env.close()
    physics = _env("physics", True)
    assert not resection_pulse.supports(physics.unwrapped.surgery)
    physics.close()
