"""Tests of lasersim.envs.gym_env: the registered gymnasium env LaserAblation-v0."""

from __future__ import annotations

import os
import pickle
import warnings

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium
import numpy as np
import pytest
from gymnasium.error import ResetNeeded
from gymnasium.utils.env_checker import check_env

import lasersim.envs  # noqa: F401  (registers the env)
from lasersim.envs.gym_env import ENV_ID, LaserAblationEnv
from lasersim.errors import ConfigError, NonFiniteError, ParameterError, ShapeError
from lasersim.policy import PulseCommand

SHORT = {"raster_size": [2.4e-3, 1.2e-3]}
"""A 6-pulse raster of the default configuration: whole episodes in well under a second."""


def _actions(env: LaserAblationEnv, n: int, seed: int = 7) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.uniform(env.action_space.low, env.action_space.high).astype(np.float32) for _ in range(n)]


@pytest.fixture(scope="module")
def env():
    env = LaserAblationEnv(SHORT, arm="kinematic")
    yield env
    env.close()


@pytest.mark.parametrize(("arm", "control_amplitude"), [("kinematic", False), ("kinematic", True), ("none", False)])
def test_registered_env_passes_check_env(arm, control_amplitude):
    """No warning is whitelisted: every one check_env emits fails the test.

    Two would be expected with a naive design and are avoided: "maximum and minimum values
    are equal" (theta_z, fixed at 0 by the planner's box, is not an action component) and
    "we recommend using a symmetric and normalized space" (the default box is +-0.7 rad, and
    the amplitude component is [0, 1]). The render-mode check builds both offscreen modes.
    """
    env = gymnasium.make(ENV_ID, config=SHORT, arm=arm, control_amplitude=control_amplitude)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    env.close()
    assert [str(w.message) for w in caught] == []


def test_spaces_are_float32_and_finite(env):
    assert env.action_space.dtype == np.float32
    assert env.action_space.shape == (2,)
    np.testing.assert_allclose(env.action_space.low, env.surgery.theta_lower[:2], rtol=1e-6)
    np.testing.assert_allclose(env.action_space.high, env.surgery.theta_upper[:2], rtol=1e-6)
    for space in env.observation_space.values():
        assert space.dtype == np.float32
        assert np.isfinite(space.low).all() and np.isfinite(space.high).all()


def test_same_seed_same_actions_give_identical_episodes(env):
    def episode(seed):
        observations, rewards, heights = [], [], []
        observation, _ = env.reset(seed=seed)
        observations.append(observation)
        terminated = False
        for action in _actions(env, 30):  # in-box actions; an unreachable one repeats its pulse
            observation, reward, terminated, truncated, _ = env.step(action)
            observations.append(observation)
            rewards.append(reward)
            heights.append(np.array(env.surgery.tissue.heights))
            if terminated:
                break
        assert terminated and not truncated
        return observations, rewards, heights

    first, second = episode(11), episode(11)
    for a, b in zip(first[0], second[0]):
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])
    assert first[1] == second[1]
    for a, b in zip(first[2], second[2]):
        np.testing.assert_array_equal(a, b)
    assert any(r > 0 for r in first[1])


def test_reset_restores_pristine_tissue(env):
    env.reset(seed=0)
    hfield = env.surgery.model.hfield_data.copy()
    observation, _ = env.reset(seed=0)
    for action in _actions(env, 3):
        env.step(action)
    assert not np.array_equal(env.surgery.tissue.heights, env.surgery.tissue.pristine)
    assert not np.array_equal(env.surgery.model.hfield_data, hfield)
    again, _ = env.reset(seed=0)
    np.testing.assert_array_equal(env.surgery.tissue.heights, env.surgery.tissue.pristine)
    np.testing.assert_array_equal(env.surgery.model.hfield_data, hfield)
    assert env.surgery.pulse_index == 0
    for key in observation:
        np.testing.assert_array_equal(again[key], observation[key])


def _reset_state(env: LaserAblationEnv) -> dict:
    """Everything a reset sets: the tissue's arrays and totals, MuJoCo's heightfield and arm, the pulse counter."""
    surgery = env.surgery
    tissue, data = surgery.tissue, surgery.data
    return {"heights": tissue.heights.copy(), "overcut": tissue.overcut_depth.copy(), "row_top": tissue._row_top.copy(),
            "extremes": tissue._extremes(), "totals": tissue.totals, "n_pulses": tissue.n_pulses,
            "hfield": np.array(surgery.model.hfield_data), "qpos": data.qpos.copy(), "qvel": data.qvel.copy(),
            "ctrl": data.ctrl.copy(), "time": data.time, "site_xmat": data.site_xmat.copy(),
            "raster": surgery.raster.copy(), "pulse_index": surgery.pulse_index, "axis": surgery.laser_axis()}


def _assert_same_step(mine: tuple, theirs: tuple) -> None:
    assert mine[0].keys() == theirs[0].keys()
    for key in mine[0]:
        np.testing.assert_array_equal(mine[0][key], theirs[0][key], err_msg=key)
    assert mine[1:] == theirs[1:]


@pytest.mark.parametrize("arm", ["none", "kinematic"])
@pytest.mark.parametrize("jitter", [0.0, 1e-4])
def test_a_reset_after_any_episode_is_a_fresh_envs_reset_bit_for_bit(arm, jitter):
    """Episodes on the batched path and on the own path (``batched = False``), tilted and perpendicular pulses, a
    rejected too-deep pulse on either path and a rejected NaN action, one run to its end and one cut short: each
    reset gives the state, observation and info of a freshly built env's reset with that seed, and the same
    episode after it."""
    config = {**SHORT, "raster_jitter": jitter}
    used = LaserAblationEnv(config, arm=arm)
    rng = np.random.default_rng(4)

    def pulses(n: int) -> None:
        for k in range(n):
            used.step(np.zeros(2, np.float32) if k % 3 == 0 else rng.uniform(-0.6, 0.6, 2).astype(np.float32))

    used.reset(seed=3)
    pulses(2)
    for batched in (True, False):  # the batched path's rejection, then the own path's
        used.batched = batched
        with pytest.raises(ConfigError, match="deeper than the heightfield"):
            used.step(PulseCommand(np.array([0.2, 0.0, 0.0]), 0.1))
    used.batched = True
    with pytest.raises(NonFiniteError):
        used.step(np.array([np.nan, 0.0], np.float32))
    pulses(used.n_pulses - 2)  # to the episode's end
    for seed, batched, steps in ((8, False, 4), (11, True, 0)):
        observation, info = used.reset(seed=seed)
        fresh = LaserAblationEnv(config, arm=arm)
        expected = fresh.reset(seed=seed)
        _assert_same_step((observation, info), expected)
        state, fresh_state = _reset_state(used), _reset_state(fresh)
        for key, value in state.items():
            np.testing.assert_array_equal(value, fresh_state[key], err_msg=key)
        for env in (used, fresh):
            env.batched = batched
        for action in _actions(used, used.n_pulses, seed=seed):
            _assert_same_step(used.step(action), fresh.step(action))
        for key, value in _reset_state(used).items():
            np.testing.assert_array_equal(value, _reset_state(fresh)[key], err_msg=key)
        fresh.close()
        used.reset(seed=seed)  # and the next episode, cut short after `steps` pulses, the own path's
        used.batched = batched
        pulses(steps)
    used.close()


def test_a_reset_observation_follows_the_nominal_amplitude_and_the_laser_axis():
    """The first observation of an episode, kept between resets, is made again when what it depends on changes: the
    nominal profile (its phi patch samples L_G below the surface) and the laser's axis (a moved home pose)."""
    env = LaserAblationEnv(SHORT, arm="kinematic")
    first, _ = env.reset(seed=0)
    surgery = env.surgery
    surgery.use_profiles(beam=surgery.beam.with_amplitude(2.0 * surgery.beam.amplitude))
    deeper, _ = env.reset(seed=0)
    assert not np.array_equal(deeper["phi_patch_mm"], first["phi_patch_mm"])
    surgery.scene.home_qpos = surgery.scene.home_qpos + 0.02
    tilted, _ = env.reset(seed=0)
    assert not np.array_equal(tilted["beam"], deeper["beam"])
    tilted["beam"][0] = 7.0  # a caller's change to the returned arrays is its own
    again, _ = env.reset(seed=0)
    expected = env.task.observation()
    for key in expected:
        np.testing.assert_array_equal(again[key], expected[key], err_msg=key)
    env.close()


def test_reward_is_target_minus_weighted_overcut_and_sums_to_tissue_totals(env):
    env.reset(seed=1)
    total_target = total_overcut = 0.0
    for action in _actions(env, env.surgery.n_pulses, seed=3):
        _, reward, _, _, info = env.step(action)
        assert reward == pytest.approx(info["reward_removed_target"] + info["reward_overcut"], abs=1e-12)
        assert reward == pytest.approx(info["removed_target_mm3"] - env.task.overcut_weight * info["overcut_mm3"])
        assert info["removed_mm3"] == pytest.approx(info["removed_target_mm3"] + info["overcut_mm3"])
        assert info["contour_cost_mm"] >= 0.0
        total_target += info["removed_target_mm3"]
        total_overcut += info["overcut_mm3"]
    totals = env.surgery.tissue.totals
    assert total_target == pytest.approx(totals.removed_target_mm3, rel=1e-12)
    assert total_overcut == pytest.approx(totals.overcut_mm3, rel=1e-12, abs=1e-15)


def test_fresh_arrays_every_step(env):
    first, _ = env.reset(seed=2)
    kept = {key: value.copy() for key, value in first.items()}
    second, *_ = env.step(np.zeros(2, np.float32))
    for key in first:
        assert first[key] is not second[key]
        np.testing.assert_array_equal(first[key], kept[key])


@pytest.mark.parametrize(
    ("action", "error"),
    [
        (np.array([np.nan, 0.0], np.float32), NonFiniteError),
        (np.array([0.0, np.inf], np.float32), NonFiniteError),
        (np.zeros(3, np.float32), ShapeError),
        (np.zeros((1, 2), np.float32), ShapeError),
        ("perpendicular", ShapeError),
        (np.array([0.1 + 0.2j, 0.0]), ParameterError),
        ([0.0, 1j], ParameterError),
        (PulseCommand(np.zeros(3), center=[0.5, 0.0]), ParameterError),  # off the tissue
    ],
)
def test_bad_actions_raise_and_leave_the_tissue_untouched(env, action, error):
    env.reset(seed=4)
    env.step(np.zeros(2, np.float32))
    before = _state(env)
    with pytest.raises(error):
        env.step(action)
    _assert_state(env, before)


def _state(env) -> dict:
    """Everything a step may change: tissue, heightfield, totals, damage, counters, arm."""
    surgery = env.unwrapped.surgery
    return {
        "heights": np.array(surgery.tissue.heights),
        "overcut_depth": np.array(surgery.tissue.overcut_depth),
        "hfield": surgery.model.hfield_data.copy(),
        "qpos": surgery.data.qpos.copy(),
        "qvel": surgery.data.qvel.copy(),
        "ctrl": surgery.data.ctrl.copy(),
        "site": surgery.data.site_xpos.copy(),
        "time": surgery.data.time,
        "totals": surgery.tissue.totals,
        "tissue_pulses": surgery.tissue.n_pulses,
        "pulse_index": surgery.pulse_index,
    }


def _assert_state(env, before: dict) -> None:
    after = _state(env)
    for key, value in before.items():
        if isinstance(value, np.ndarray):
            np.testing.assert_array_equal(after[key], value, err_msg=key)
        else:
            assert after[key] == value, key


@pytest.mark.parametrize("arm", ["none", "kinematic", "physics"])
def test_a_pulse_too_deep_for_the_heightfield_is_rejected_and_changes_nothing(arm):
    """Issue 9: 12 passes of the short raster outgrow the 8 mm heightfield at pulse 18; each retry must fail alike."""
    env = LaserAblationEnv({**SHORT, "raster_passes": 12}, arm=arm)
    env.reset(seed=0)
    for _ in range(18):
        env.step(np.zeros(2, np.float32))
    before = _state(env)
    for _ in range(3):
        with pytest.raises(ConfigError, match="deeper than the heightfield"):
            env.step(np.zeros(2, np.float32))
        _assert_state(env, before)
    env.close()


def test_out_of_box_actions_are_clipped(env):
    outside = np.array([10.0, -10.0])
    clipped = np.clip(outside, env.surgery.theta_lower[:2], env.surgery.theta_upper[:2])
    results = []
    for action in (outside, clipped):
        env.reset(seed=5)
        _, reward, *_ = env.step(action)
        results.append((reward, np.array(env.surgery.tissue.heights)))
    assert results[0][0] == results[1][0]
    np.testing.assert_array_equal(results[0][1], results[1][1])


def test_a_beam_that_misses_the_tissue_removes_nothing_and_repeats_the_pulse():
    """86 deg of tilt towards -y: the tool would lie in the tissue, the IK cannot reach it."""
    env = LaserAblationEnv({**SHORT, "theta_lower": [-1.5, -1.5, 0.0], "theta_upper": [1.5, 1.5, 0.0]}, arm="kinematic")
    env.reset(seed=0)
    _, _, _, _, hit = env.step(np.zeros(2, np.float32))
    heights = np.array(env.surgery.tissue.heights)
    observation, reward, terminated, truncated, info = env.step(np.array([0.0, -1.5], np.float32))
    assert info["beam_missed"] and not info["ik_converged"] and info["ik_position_error_mm"] > 1.0
    assert reward == 0.0 and not terminated and not truncated
    assert info.keys() == hit.keys() and env.last_record is None
    assert env.surgery.pulse_index == 1 and info["pulse_index"] == 1
    np.testing.assert_array_equal(env.surgery.tissue.heights, heights)
    assert env.observation_space.contains(observation)
    _, reward, *_ = env.step(np.zeros(2, np.float32))  # the same pulse, now reachable
    assert reward > 0.0 and env.surgery.pulse_index == 2
    env.close()


def test_step_after_the_raster_needs_reset(env):
    env.reset(seed=6)
    for _ in range(env.surgery.n_pulses):
        *_, terminated, _, _ = env.step(np.zeros(2, np.float32))
    assert terminated
    with pytest.raises(ResetNeeded):
        env.step(np.zeros(2, np.float32))


def test_truncation_through_max_episode_steps():
    env = gymnasium.make(ENV_ID, config=SHORT, arm="kinematic", max_episode_steps=2)
    env.reset(seed=0)
    _, _, terminated, truncated, _ = env.step(np.zeros(2, np.float32))
    assert not terminated and not truncated
    _, _, terminated, truncated, _ = env.step(np.zeros(2, np.float32))
    assert not terminated and truncated
    env.close()


def test_registration_default_episode_fits_the_time_limit():
    spec = gymnasium.spec(ENV_ID)
    env = LaserAblationEnv(arm="kinematic")
    assert spec.max_episode_steps >= env.surgery.n_pulses
    env.close()


def _arm_episodes(limit: float, arms=("physics", "kinematic")) -> dict[str, LaserAblationEnv]:
    """The arm modes through the same seeded episode of actions uniform in [-limit, limit]^2."""
    envs = {arm: LaserAblationEnv(SHORT, arm=arm) for arm in arms}
    actions = np.random.default_rng(9).uniform(-limit, limit, size=(envs[arms[0]].surgery.n_pulses, 2))
    for env in envs.values():
        env.reset(seed=8)
        env.records = []
        for action in actions.astype(np.float32):
            _, _, _, _, info = env.step(action)
            assert info["ik_converged"]
            env.records.append(env.last_record)
    return envs


def test_physics_and_kinematic_arms_carve_the_same_tissue():
    """Both arms fire from the IK solution; the physics one differs by its settle error only.

    Bound: a pulse's depth d(s) = L exp(-s^2 / 2 sigma^2) has slope at most
    L / sigma * exp(-1/2) (1.34 for the fitted beam), so a delivered centre shifted by dc
    moves the carved surface by at most 1.34 dc, and a direction off by dv by about L dv;
    to first order the differences add up over the pulses. The settle tolerance (1e-6 rad
    per joint, about 1 um at the nozzle) keeps the bound at a few micrometres, so < 1 um is
    not attainable. At moderate tilts (here up to 20 deg) the first-order sum bounds the
    difference; at steep ones a pulse on a crater wall can amplify an earlier difference
    (its image moves with the wall's slope), see the next test.
    """
    envs = _arm_episodes(0.35)
    physics, kinematic = envs["physics"], envs["kinematic"]
    beam = physics.surgery.beam
    slope = beam.amplitude / beam.sigma * np.exp(-0.5)
    bound = 0.0
    for p, k in zip(physics.records, kinematic.records):
        bound += slope * np.linalg.norm(p.delivered_center - k.delivered_center)
        bound += beam.amplitude * np.linalg.norm(p.delivered_direction - k.delivered_direction)
    difference = np.abs(physics.surgery.tissue.heights - kinematic.surgery.tissue.heights).max()
    assert 0.0 < bound < 1e-5
    assert difference <= bound
    assert np.abs(kinematic.surgery.tissue.heights - kinematic.surgery.tissue.pristine).max() > 1e-3
    for env in envs.values():
        env.close()


def test_no_arm_and_the_kinematic_arm_agree_over_the_whole_box():
    """Without an arm the planned beam is delivered; the kinematic arm differs by its IK error (1 um, 1e-5 rad)."""
    envs = _arm_episodes(0.7, ("none", "kinematic"))
    none, kinematic = envs["none"], envs["kinematic"]
    for n, k in zip(none.records, kinematic.records):
        assert np.linalg.norm(n.delivered_center - k.delivered_center) < 2e-6
        assert np.linalg.norm(n.delivered_direction - k.delivered_direction) < 2e-5
    assert np.abs(none.surgery.tissue.heights - kinematic.surgery.tissue.heights).max() < 1e-5
    assert none.surgery.tissue.totals.removed == pytest.approx(kinematic.surgery.tissue.totals.removed, rel=1e-3)
    observation = none.task.observation()
    np.testing.assert_allclose(observation["beam"], kinematic.task.observation()["beam"], atol=1e-4)
    for env in envs.values():
        env.close()


def test_physics_and_kinematic_arms_agree_over_the_whole_box():
    """Tilts up to 40 deg: heights within 10 um (0.7 % of one pulse's depth), volumes within 0.1 %."""
    envs = _arm_episodes(0.7)
    heights = {arm: env.surgery.tissue.heights for arm, env in envs.items()}
    assert np.abs(heights["physics"] - heights["kinematic"]).max() < 1e-5
    totals = {arm: env.surgery.tissue.totals for arm, env in envs.items()}
    assert totals["physics"].removed == pytest.approx(totals["kinematic"].removed, rel=1e-3)
    assert totals["physics"].removed_target == pytest.approx(totals["kinematic"].removed_target, rel=1e-3)
    # the over-cut is a small difference of volumes: compare it to the removed volume
    assert abs(totals["physics"].overcut - totals["kinematic"].overcut) < 1e-3 * totals["kinematic"].removed
    for env in envs.values():
        env.close()


def test_amplitude_component_scales_the_pulse():
    env = LaserAblationEnv(SHORT, arm="kinematic", control_amplitude=True)
    assert env.action_space.shape == (3,)
    removed = []
    for amplitude in (0.0, 1.0):
        env.reset(seed=0)
        _, _, _, _, info = env.step(np.array([0.0, 0.0, amplitude], np.float32))
        removed.append(info["removed_mm3"])
    assert 0.0 < removed[0] < removed[1]
    env.close()


def test_env_pickles_by_its_arguments(env):
    copy = pickle.loads(pickle.dumps(env))
    try:
        a, _ = env.reset(seed=12)
        b, _ = copy.reset(seed=12)
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])
        action = np.full(2, 0.1, np.float32)
        assert env.step(action)[1] == copy.step(action)[1]
    finally:
        copy.close()


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_vector_envs_run_an_episode(mode):
    envs = gymnasium.make_vec(ENV_ID, num_envs=2, vectorization_mode=mode, config=SHORT, arm="kinematic")
    try:
        envs.reset(seed=0)
        finished = np.zeros(2, bool)
        returns = np.zeros(2)
        for _ in range(20):
            _, rewards, terminated, truncated, _ = envs.step(np.zeros((2, 2), np.float32))
            returns += np.where(finished, 0.0, rewards)
            finished |= terminated | truncated
            if finished.all():
                break
        assert finished.all()
        assert (returns > 0).all()
    finally:
        envs.close()


def test_bad_constructor_arguments_are_config_errors():
    for kwargs, error in (
        ({"render_mode": "human"}, ConfigError),
        ({"render_mode": "depth_array", "camera": "side_by_side"}, ConfigError),
        ({"camera": "top"}, ConfigError),
        ({"arm": "teleport"}, ConfigError),
        ({"overcut_weight": -1.0}, ParameterError),
        ({"config": {"raster_rows": 2}}, ConfigError),
        ({"patch_sizes": 9}, ConfigError),
    ):
        with pytest.raises(error):
            LaserAblationEnv(**kwargs)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"control_amplitude": "no"},
        {"overcut_weight": None},
        {"overcut_weight": "5"},
        {"patch_size": float("nan")},
        {"patch_size": 9.0},
        {"patch_size": 10**5},
        {"patch_radius": float("inf")},
        {"amplitude_min_fraction": True},
    ],
)
def test_loose_types_are_parameter_errors_naming_the_option(kwargs):
    (name,) = kwargs
    with pytest.raises(ParameterError, match=name):
        LaserAblationEnv(**kwargs)
    with pytest.raises(ParameterError, match=name):
        gymnasium.make(ENV_ID, **kwargs)


def test_render_modes_give_images():
    for mode, shape, dtype in (("rgb_array", (64, 80, 3), np.uint8), ("depth_array", (64, 80), np.float32)):
        env = LaserAblationEnv(SHORT, arm="kinematic", render_mode=mode, width=80, height=64)
        env.reset(seed=0)
        frame = env.render()
        assert frame.shape == shape and frame.dtype == dtype
        assert np.isfinite(frame).all() and frame.std() > 0
        env.close()


def test_without_the_contour_cost_the_episode_is_the_same_and_info_leaves_it_out():
    """contour_cost=False: the same observations, rewards, infos (less contour_cost_mm) and tissue, bit for bit;
    a miss leaves it out too; a non-boolean value is a named error."""
    config = {**SHORT, "theta_lower": [-1.5, -1.5, 0.0], "theta_upper": [1.5, 1.5, 0.0]}
    envs = [LaserAblationEnv(config, arm="kinematic", contour_cost=flag) for flag in (True, False)]
    actions = [*_actions(envs[0], 5), np.array([0.0, -1.5], np.float32)]  # the last one misses
    steps = [[env.reset(seed=4)] + [env.step(action) for action in actions] for env in envs]
    for (with_cost, without) in zip(*steps):
        *outcome, info = with_cost
        *lean, lean_info = without
        for key in outcome[0]:
            np.testing.assert_array_equal(outcome[0][key], lean[0][key])
        assert outcome[1:] == lean[1:]
        assert lean_info == {key: value for key, value in info.items() if key != "contour_cost_mm"}
        assert "contour_cost_mm" in info or "n_pulses" in info
    assert steps[0][-1][-1]["beam_missed"] and "contour_cost_mm" not in steps[1][-1][-1]
    np.testing.assert_array_equal(envs[0].surgery.tissue.heights, envs[1].surgery.tissue.heights)
    for env in envs:
        env.close()
    with pytest.raises(ParameterError, match="contour_cost"):
        LaserAblationEnv(SHORT, arm="none", contour_cost="no")


@pytest.mark.parametrize("arm", ["none", "kinematic"])
def test_the_batched_step_is_the_tasks_own_path_bit_for_bit(arm):
    """``batched`` (the compiled Gaussian path, the default) against ``batched = False`` (the task's numpy-seam path):
    tilted pulses with the amplitude over several episodes, every observation, reward and info, the tissue and
    MuJoCo's heightfield."""
    kwargs = {"config": {**SHORT, "raster_jitter": 1e-4}, "arm": arm, "control_amplitude": True}
    fast, reference = (gymnasium.make(ENV_ID, **kwargs) for _ in range(2))
    reference.unwrapped.batched = False
    try:
        for seed in (0, 1):
            for a, b in zip(fast.reset(seed=seed), reference.reset(seed=seed)):
                assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
            rng = np.random.default_rng(seed)
            terminated = False
            while not terminated:
                action = rng.uniform(-0.8, 0.8, 3).astype(np.float32)
                observation, reward, terminated, _, info = fast.step(action)
                expected = reference.step(action)
                assert all(np.array_equal(observation[k], expected[0][k]) for k in observation)
                assert (reward, terminated, info) == expected[1:3] + (expected[4],)
            mine, theirs = fast.unwrapped.surgery, reference.unwrapped.surgery
            assert np.array_equal(mine.tissue.heights, theirs.tissue.heights)
            assert np.array_equal(mine.tissue.overcut_depth, theirs.tissue.overcut_depth)
            assert np.array_equal(mine.model.hfield_data, theirs.model.hfield_data)
            assert mine.tissue.totals == theirs.tissue.totals and mine.pulse_index == theirs.pulse_index
    finally:
        fast.close()
        reference.close()
