"""Tests of lasersim.envs.resection_pulse: the compiled resection pulse is the surgery's own, bit for bit."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

import lasersim.envs  # noqa: F401  (registers the envs)
from lasersim.beam import GaussianBeam
from lasersim.envs import resection_pulse
from lasersim.envs.resection_env import ENV_ID
from lasersim.envs.resection_task import _Aim
from lasersim.errors import ConfigError, NonFiniteError, ParameterError
from lasersim.lesion_splits import read_manifest
from lasersim.policy import PulseCommand
from lasersim.super_gaussian import SuperGaussianBeam

LESION = "train_3"


def _env(arm: str, compiled: bool, **options):
    options = {"lesion": LESION, **options}  # lesion None: drawn from the split by the reset seed
    env = gymnasium.make(ENV_ID, arm=arm, map_size=8, terminate_on_critical=False, **options)
    env.unwrapped.task.compiled = compiled
    return env


def _state(env) -> list:
    surgery = env.unwrapped.surgery
    tissue = surgery.tissue
    return [tissue.heights.copy(), tissue.overcut_depth.copy(), tissue._row_top.copy(), tissue.totals,
            tissue._lowest, tissue.n_pulses, surgery.pulse_index, np.array(surgery.model.hfield_data),
            surgery.data.qpos.copy(), surgery.laser_axis(), tissue.changed_window, surgery._model_changed.window]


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
                                          ("kinematic", {}), ("kinematic", {"randomize": False}),
                                          ("none", {"split": "test", "lesion": None}),
                                          ("kinematic", {"split": "test", "lesion": None})])
def test_the_compiled_pulse_is_the_surgerys_own_over_random_pulses(arm, options):
    """Tilted, weak and full pulses over the centre box (a deepening cavity, void pulses included; a reset mid-way;
    lesions of both splits): every record, observation, reward, info and the tissue's and MuJoCo's arrays equal the
    own path's after each step."""
    envs = [_env(arm, compiled, **options) for compiled in (True, False)]
    taken = []
    fire = envs[0].unwrapped.task._pulse.fire_values

    def spy(*args):
        record = fire(*args)
        taken.append(record is not None)
        return record

    envs[0].unwrapped.task._pulse.fire_values = spy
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
    if options.get("split") == "test":  # a lesion of the test split
        assert envs[0].unwrapped.task.target.name in {entry["name"] for entry in read_manifest()}
    for step in range(70):
        if step == 60:  # a reset mid-episode (another lesion when drawn)
            outputs = [env.reset(seed=6) for env in envs]
            assert all(np.array_equal(outputs[0][0][key], outputs[1][0][key]) for key in outputs[0][0])
            assert _same(_state(envs[0]), _state(envs[1]))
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
        if terminated or truncated:  # a small lesion's budget
            for env in envs:
                env.reset(seed=7 + step)
    assert sum(taken) > 30  # the compiled path fired
    assert None in records[0] or options.get("split") == "test"  # void pulses refused alike (the train lesion's cavity)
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


@pytest.mark.parametrize("arm", ["none", "kinematic"])
def test_pulses_off_the_common_case_are_left_to_the_own_path_unchanged(arm):
    """A centre off the grid, a non-finite angle, another dtype: None and nothing changed; the own path then raises
    its named error. A non-finite amplitude raises carving_beam's error, as the own path, nothing changed."""
    env = _env(arm, True)
    env.reset(seed=0)
    surgery = env.unwrapped.surgery
    pulse, before = resection_pulse.CompiledPulse(), _state(env)
    theta, center = np.zeros(3), np.array([surgery.tissue.x[0], surgery.tissue.y[0]]) + 1e-3  # on the grid
    for args in ((theta, 1e-4, np.array([surgery.tissue.x[0] - 1e-3, center[1]])),
                 (np.array([np.nan, 0.0, 0.0]), 1e-4, center), (theta, 1e-4, center.tolist()),
                 (theta.astype(np.float32), 1e-4, center)):
        assert pulse.fire(surgery, *args, True) is None
        assert _same(_state(env), before)
    with pytest.raises(ParameterError, match="off the tissue grid"):
        surgery.fire(theta, 1e-4, center=np.array([surgery.tissue.x[0] - 1e-3, center[1]]))
    for fire in (lambda: pulse.fire(surgery, theta, np.inf, center, True),
                 lambda: surgery.fire(theta, np.inf, center=center)):
        with pytest.raises(NonFiniteError, match="amplitude"):
            fire()
        assert _same(_state(env), before)
    env.close()


def _box_centre(task) -> np.ndarray:
    low, high = task.target.box
    return (low + high) / 2


@pytest.mark.parametrize("compiled", [True, False])
def test_a_rejected_pulse_changes_nothing_on_either_path(compiled):
    """A beam the carve refuses (it grazes the tissue, after the kinematic arm moved) and a boolean amplitude raise
    ParameterError through task.fire: the arm, heights, MuJoCo's heightfield and the counters stay as they were."""
    env = _env("kinematic", compiled, randomize=False)
    env.reset(seed=1)
    task = env.unwrapped.task
    before, steps = _state(env), task.steps
    with pytest.raises(ParameterError, match="direction must point into the tissue"):
        task.fire(PulseCommand(np.array([1.5707, 0.0, 0.0]), None, _box_centre(task)))
    assert _same(_state(env), before) and task.steps == steps
    with pytest.raises(ParameterError, match="amplitude must be a number"):  # not a 1 m pulse
        task.fire(_Aim(np.zeros(3), True, _box_centre(task)))
    assert _same(_state(env), before) and task.steps == steps
    env.close()


def test_a_float32_amplitude_is_the_own_paths():
    """A float32 amplitude (its noise keeps it float32) fires the own path's floats on the randomised split."""
    envs = [_env("none", compiled) for compiled in (True, False)]
    for env in envs:
        env.reset(seed=2)
    records = []
    for env in envs:
        task = env.unwrapped.task
        amplitude = np.float32(0.7 * task.nominal_beam.amplitude)
        records.append(task.fire(_Aim(np.array([0.05, -0.03, 0.0]), amplitude, _box_centre(task)))[0])
    assert records[0] is not None and _same(_record(records[0]), _record(records[1]))
    assert _same(_state(envs[0]), _state(envs[1]))
    for env in envs:
        env.close()


def test_the_arm_goes_back_when_the_compiled_path_leaves_a_pulse(monkeypatch):
    """Kinematic: a pulse too weak to carve (no window) and one whose heights the heightfield rejects return None
    after the arm moved, and put it back (the own path then fires them from the state before)."""
    env = _env("kinematic", True, randomize=False)
    env.reset(seed=1)
    surgery, task = env.unwrapped.surgery, env.unwrapped.task
    pulse, theta, centre = resection_pulse.CompiledPulse(), np.array([0.2, -0.1, 0.0]), _box_centre(task)
    before = _state(env)
    weak = 0.5 * surgery.tissue.cutoff * surgery.beam.amplitude / surgery.tissue_beam.amplitude
    assert pulse.fire(surgery, theta, weak, centre, True) is None
    assert _same(_state(env), before)
    writer = surgery._heightfield  # a floor 1 um below the surface: every cut lies outside the heightfield's range
    monkeypatch.setattr(writer, "_z_frame", surgery._top[2] - 1e-6)
    assert pulse.fire(surgery, theta, None, centre, True) is None
    assert _same(_state(env), before)
    monkeypatch.undo()
    assert pulse.fire(surgery, theta, None, centre, True) is not None  # the same pulse, fired
    assert not np.array_equal(surgery.data.qpos, before[8])
    env.close()


def test_supports_the_gaussian_none_and_kinematic_arms_only(monkeypatch):
    for arm in ("none", "kinematic"):
        env = _env(arm, True)
        surgery = env.unwrapped.surgery
        assert resection_pulse.supports(surgery) and type(surgery.beam) is GaussianBeam
        with monkeypatch.context() as patch:  # the numpy kernel's tissue
            patch.setattr(surgery.tissue, "_kernel", "numpy")
            assert not resection_pulse.supports(surgery)
        with monkeypatch.context() as patch:  # a renderer
            patch.setattr(surgery, "renderer", object())
            assert not resection_pulse.supports(surgery)
        assert resection_pulse.supports(surgery)
        surgery.use_profiles(tissue_beam=SuperGaussianBeam(surgery.beam.amplitude, surgery.beam.sigma, 2.0))
        assert not resection_pulse.supports(surgery)
        env.close()
    physics = _env("physics", True)
    assert not resection_pulse.supports(physics.unwrapped.surgery)
    physics.close()
