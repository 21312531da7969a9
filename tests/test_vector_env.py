"""Tests of lasersim.envs.vector_env: the batched vector env is N single envs, bit for bit, with next-step autoreset."""

from __future__ import annotations

import copy

import gymnasium
import numpy as np
import pytest
from gymnasium.error import ResetNeeded
from gymnasium.vector import AutoresetMode

import lasersim.envs  # noqa: F401  (registers the env)
from lasersim.envs.gym_env import ENV_ID, LaserAblationEnv
from lasersim.envs.vector_env import TaskVectorEnv
from lasersim.errors import ConfigError, NonFiniteError, ParameterError
from lasersim.policy import PulseCommand
from lasersim.tissue import TissueState

SHORT = {"raster_size": [1.2e-3, 1.2e-3]}  # 2 x 2 pulses: episodes end within the test


def _same_bits(x, y, what: str = "") -> None:
    """Two arrays equal bit for bit: dtype, shape and bytes (signed zeros and NaN payloads included)."""
    x, y = np.asarray(x), np.asarray(y)
    assert x.dtype == y.dtype and x.shape == y.shape, (what, x.dtype, y.dtype, x.shape, y.shape)
    if x.dtype == object:
        np.testing.assert_array_equal(x, y, err_msg=what)
    else:
        assert x.tobytes() == y.tobytes(), what


def _assert_same_step(a, b) -> None:
    """Two vector steps (or resets) equal bit for bit: observations, rewards, flags, infos and their masks."""
    assert len(a) == len(b)
    assert sorted(a[0]) == sorted(b[0])
    for key in a[0]:
        _same_bits(a[0][key], b[0][key], key)
    for x, y in zip(a[1:-1], b[1:-1]):
        _same_bits(x, y)
    assert sorted(a[-1]) == sorted(b[-1])
    for key in a[-1]:
        _same_bits(a[-1][key], b[-1][key], key)


@pytest.mark.parametrize(("arm", "limit"), [("none", 3), ("none", 5), ("kinematic", 3), ("kinematic", 5)])
def test_the_batched_env_is_the_sync_vector_env_bit_for_bit(arm, limit):
    """Seeded jitter, random actions, a time limit (3: truncation before the raster's 4 pulses; 5: termination)."""
    kwargs = {"config": {**SHORT, "raster_jitter": 1e-4}, "arm": arm, "max_episode_steps": limit}
    batched = gymnasium.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", **kwargs)
    sync = gymnasium.make_vec(ENV_ID, num_envs=3, vectorization_mode="sync", **kwargs)
    try:
        assert isinstance(batched, TaskVectorEnv) and batched.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
        assert batched.observation_space == sync.observation_space and batched.action_space == sync.action_space
        _assert_same_step(batched.reset(seed=5), sync.reset(seed=5))
        actions = np.random.default_rng(1).uniform(-0.7, 0.7, (12, 3, 2)).astype(np.float32)
        flags = []
        for action in actions:
            step = batched.step(action)
            _assert_same_step(step, sync.step(action))
            flags.append((step[2].copy(), step[3].copy()))
        terminated, truncated = np.array(flags).transpose(1, 0, 2)
        ended = truncated if limit < 4 else terminated  # the episode ends, and the resets after them, were compared
        assert ended.sum() == 3 * (12 // (min(limit, 4) + 1)) and not (truncated if limit > 4 else terminated).any()
        assert batched.observation_space.contains(step[0])
        for mine, theirs in zip(batched.envs, sync.envs):  # the tissues and the physics' heightfields too
            theirs = theirs.unwrapped.surgery
            np.testing.assert_array_equal(mine.surgery.tissue.heights, theirs.tissue.heights)
            np.testing.assert_array_equal(mine.surgery.tissue.overcut_depth, theirs.tissue.overcut_depth)
            np.testing.assert_array_equal(mine.surgery.model.hfield_data, theirs.model.hfield_data)
    finally:
        batched.close()
        sync.close()


def test_seeds_per_env_and_next_step_autoreset():
    env = TaskVectorEnv(2, config=SHORT, arm="none")
    single = gymnasium.make(ENV_ID, config=SHORT, arm="none")
    try:
        observation, info = env.reset(seed=[7, 7])
        np.testing.assert_array_equal(observation["height_patch_mm"][0], observation["height_patch_mm"][1])
        assert info["n_pulses"].tolist() == [4, 4] and info["_n_pulses"].all()
        action = np.zeros((2, 2), np.float32)
        for _ in range(4):
            _, rewards, terminated, _, info = env.step(action)
            assert (rewards > 0).all()
        assert terminated.all() and info["pulse_index"].tolist() == [3, 3]
        observation, rewards, terminated, truncated, info = env.step(np.full((2, 2), 0.5, np.float32))  # the reset step
        assert (rewards == 0).all() and not terminated.any() and not truncated.any()
        assert info["_n_pulses"].all() and "pulse_index" not in info
        first, _ = single.reset(seed=7)
        for key in first:
            np.testing.assert_array_equal(observation[key][0], single.reset(seed=7)[0][key])
        np.testing.assert_array_equal(observation["progress"], np.zeros((2, 1), np.float32))
        for surgery in (e.surgery for e in env.envs):
            assert surgery.pulse_index == 0 and np.array_equal(surgery.tissue.heights, surgery.tissue.pristine)
    finally:
        env.close()
        single.close()


def test_a_bad_action_anywhere_in_the_batch_fires_nothing():
    env = TaskVectorEnv(2, config=SHORT, arm="none")
    try:
        with pytest.raises(ResetNeeded):
            env.step(np.zeros((2, 2), np.float32))
        env.reset(seed=0)
        actions = np.array([[0.1, 0.2], [np.nan, 0.0]], np.float32)
        with pytest.raises(NonFiniteError):
            env.step(actions)
        with pytest.raises(ParameterError, match="2 rows"):
            env.step(np.zeros((3, 2), np.float32))
        for e in env.envs:
            assert e.surgery.pulse_index == 0 and np.array_equal(e.surgery.tissue.heights, e.surgery.tissue.pristine)
    finally:
        env.close()


def test_bad_arguments_are_named():
    with pytest.raises(ParameterError, match="num_envs"):
        TaskVectorEnv(0, config=SHORT, arm="none")
    with pytest.raises(ParameterError, match="max_episode_steps"):
        TaskVectorEnv(1, config=SHORT, arm="none", max_episode_steps=0)
    with pytest.raises(ConfigError, match="render"):
        TaskVectorEnv(1, config=SHORT, arm="none", render_mode="rgb_array")
    env = TaskVectorEnv(2, config=SHORT, arm="none")
    with pytest.raises(ParameterError, match="2 seeds"):
        env.reset(seed=[1, 2, 3])
    env.reset(seed=0)
    env.step(np.zeros(env.action_space.shape, np.float32))
    index = [inner.surgery.pulse_index for inner in env.envs]
    with pytest.raises(ConfigError, match="reset_mask"):  # gymnasium's partial reset: refused, not ignored
        env.reset(seed=1, options={"reset_mask": np.array([True, False])})
    assert [inner.surgery.pulse_index for inner in env.envs] == index == [1, 1]
    env.close()
    env.close()


FLAT_TOPPED = {"kind": "super_gaussian", "amplitude_mm": 0.4, "sigma_mm": 0.3, "shape_exponent": 2.0}


@pytest.mark.parametrize(("arm", "extra"), [("none", {}), ("kinematic", {}), ("none", {"tissue_profile": FLAT_TOPPED}),
                                            ("none", {"contour_cost": False})])
def test_many_tilted_steps_with_the_amplitude_are_the_sync_env_bit_for_bit(arm, extra):
    """39 steps of 3 envs (8 episodes each): tilted beams, the amplitude action, autoresets; the Gaussian's batched
    path and (a super-Gaussian tissue) the envs' own path; with and without the contour cost."""
    config = {**SHORT, "raster_jitter": 1e-4, **{k: v for k, v in extra.items() if k == "tissue_profile"}}
    options = {k: v for k, v in extra.items() if k != "tissue_profile"}
    kwargs = {"config": config, "arm": arm, "control_amplitude": True, **options}
    batched = gymnasium.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", **kwargs)
    sync = gymnasium.make_vec(ENV_ID, num_envs=3, vectorization_mode="sync", **kwargs)
    try:
        from lasersim.envs.pulse_batch import PulseBatch

        assert all(PulseBatch.supports(env) for env in batched.envs) == ("tissue_profile" not in extra)
        _assert_same_step(batched.reset(seed=11), sync.reset(seed=11))
        space = batched.single_action_space
        actions = np.random.default_rng(4).uniform(space.low - 0.1, space.high + 0.1, (39, 3, 3)).astype(np.float32)
        for action in actions:  # a little outside the box too: clipped
            step = batched.step(action)
            _assert_same_step(step, sync.step(action))
        assert ("contour_cost_mm" in step[-1]) == options.get("contour_cost", True)
        for mine, theirs in zip(batched.envs, sync.envs):
            assert mine.last_record.volumes == theirs.unwrapped.last_record.volumes
            assert np.array_equal(mine.last_record.contour_cost_m, theirs.unwrapped.last_record.contour_cost_m,
                                  equal_nan=True)  # NaN: not computed
            theirs = theirs.unwrapped.surgery
            np.testing.assert_array_equal(mine.surgery.tissue.heights, theirs.tissue.heights)
            np.testing.assert_array_equal(mine.surgery.model.hfield_data, theirs.model.hfield_data)
            np.testing.assert_array_equal(mine.surgery.data.qpos, theirs.data.qpos)
            assert mine.surgery.tissue.totals == theirs.tissue.totals
    finally:
        batched.close()
        sync.close()


@pytest.mark.parametrize("arm", ["none", "kinematic"])
@pytest.mark.parametrize("weak_first", [False, True])
def test_a_pulse_too_deep_for_the_heightfield_rejects_the_step_in_every_env(arm, weak_first):
    """Both envs fire at one spot until a pulse goes too deep: nothing of that step is committed in any env. With
    ``weak_first`` env 0 fires the weakest pulses and env 1 full ones, so env 1 alone goes too deep and env 0's carve
    of the same step (checked first, fine) must not be committed either."""
    env = TaskVectorEnv(2, config={"raster_size": [0.0, 0.0], "raster_passes": 8}, arm=arm,
                        control_amplitude=weak_first)
    try:
        env.reset(seed=0)
        action = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]] if weak_first else [[0.0, 0.0]] * 2, np.float32)
        with pytest.raises(ConfigError, match="deeper than the heightfield"):
            for _ in range(8):
                state = [(e.surgery.pulse_index, e.surgery.tissue.heights.copy(), e.surgery.model.hfield_data.copy(),
                          e.surgery.tissue.overcut_depth.copy(), e.surgery.data.qpos.copy(), e.surgery.tissue.totals)
                         for e in env.envs]
                env.step(action)
        for e, (index, heights, hfield, overcut, qpos, totals) in zip(env.envs, state):
            surgery = e.surgery
            assert surgery.pulse_index == index > 0 and surgery.tissue.totals == totals
            for now, before in ((surgery.tissue.heights, heights), (surgery.model.hfield_data, hfield),
                                (surgery.tissue.overcut_depth, overcut), (surgery.data.qpos, qpos)):
                np.testing.assert_array_equal(now, before)
        if weak_first:
            assert env.envs[0].surgery.tissue.heights.min() > env.envs[1].surgery.tissue.heights.min()
    finally:
        env.close()


def test_an_env_with_batched_false_takes_its_own_path_inside_the_vector_env():
    envs = [TaskVectorEnv(2, config=SHORT, arm="none") for _ in range(2)]
    envs[1].envs[1].batched = False
    fired = []
    fire = envs[1]._pulses.fire
    envs[1]._pulses.fire = lambda rows, *rest: fired.append(list(rows)) or fire(rows, *rest)
    try:
        steps = [env.reset(seed=3) for env in envs]
        _assert_same_step(*steps)
        for action in np.random.default_rng(0).uniform(-0.5, 0.5, (6, 2, 2)).astype(np.float32):
            _assert_same_step(*(env.step(action) for env in envs))  # the same floats on either path
        assert fired and all(rows in ([0], []) for rows in fired)  # env 1 never took the batched path
    finally:
        for env in envs:
            env.close()


def test_a_bad_pulse_in_a_later_env_puts_back_the_arms_already_moved():
    env = TaskVectorEnv(2, config={"raster_size": [1.2e-3, 1.2e-3]}, arm="kinematic")
    try:
        env.reset(seed=0)
        env.step(np.zeros((2, 2), np.float32))
        state = [(e.surgery.pulse_index, e.surgery.tissue.heights.copy(), e.surgery.data.qpos.copy()) for e in env.envs]
        actions = np.empty(2, dtype=object)
        actions[0] = PulseCommand(np.array([0.3, 0.2, 0.0]))  # env 0 is prepared (its arm moved) before env 1 fails
        actions[1] = PulseCommand(np.zeros(3), 1e308)
        with pytest.raises(ParameterError, match="finite window"):  # 1e308 m: a window beyond the float range
            env.step(actions)
        for e, (index, heights, qpos) in zip(env.envs, state):
            assert e.surgery.pulse_index == index
            np.testing.assert_array_equal(e.surgery.tissue.heights, heights)
            np.testing.assert_array_equal(e.surgery.data.qpos, qpos)
    finally:
        env.close()


def test_the_action_of_an_env_that_resets_is_not_read():
    env = TaskVectorEnv(2, config=SHORT, arm="none")
    try:
        env.reset(seed=0)
        for _ in range(4):
            env.step(np.zeros((2, 2), np.float32))
        observation, rewards, *_ = env.step(np.full((2, 2), np.nan, np.float32))  # both reset: nothing decoded
        assert (rewards == 0).all() and (observation["progress"] == 0).all()
        with pytest.raises(NonFiniteError):
            env.step(np.array([[0.0, 0.0], [np.nan, 0.0]], np.float32))
    finally:
        env.close()


def test_a_profile_changed_between_episodes_leaves_the_batched_path():
    """use_profiles to a super-Gaussian tissue in one env: from then on that env fires on its own path, the others
    batched; all still the sync env's."""
    from lasersim.envs.pulse_batch import PulseBatch
    from lasersim.super_gaussian import SuperGaussianBeam

    kwargs = {"config": SHORT, "arm": "none"}
    batched = gymnasium.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", **kwargs)
    sync = gymnasium.make_vec(ENV_ID, num_envs=2, vectorization_mode="sync", **kwargs)
    try:
        flat = SuperGaussianBeam(4e-4, 3e-4, 2.0)
        for surgery in (batched.envs[1].surgery, sync.envs[1].unwrapped.surgery):
            surgery.use_profiles(tissue_beam=flat)
        assert [PulseBatch.supports(env) for env in batched.envs] == [True, False]
        _assert_same_step(batched.reset(seed=2), sync.reset(seed=2))
        for action in np.random.default_rng(5).uniform(-0.7, 0.7, (6, 2, 2)).astype(np.float32):
            _assert_same_step(batched.step(action), sync.step(action))
    finally:
        batched.close()
        sync.close()


def _state(env) -> list:
    """What a rejected step must leave as it was, per env."""
    return [(e.surgery.pulse_index, e.surgery.tissue.heights.copy(), e.surgery.tissue.overcut_depth.copy(),
             e.surgery.model.hfield_data.copy(), e.surgery.data.qpos.copy(), e.surgery.tissue.totals,
             e.surgery.tissue.n_pulses, e.surgery.laser_axis(), e.last_record) for e in env.envs]


def _assert_unchanged(env, state) -> None:
    for e, (index, heights, overcut, hfield, qpos, totals, count, axis, record) in zip(env.envs, state):
        surgery = e.surgery
        assert (surgery.pulse_index, surgery.tissue.totals, surgery.tissue.n_pulses) == (index, totals, count)
        assert e.last_record is record
        for now, before in ((surgery.tissue.heights, heights), (surgery.tissue.overcut_depth, overcut),
                            (surgery.model.hfield_data, hfield), (surgery.data.qpos, qpos),
                            (surgery.laser_axis(), axis)):
            np.testing.assert_array_equal(now, before)


@pytest.mark.parametrize(("arm", "theta", "amplitude", "error"), [
    ("none", [0.0, 0.0, 0.0], 0.1, ConfigError),  # vertical: the compiled window, a cut too deep
    ("none", [0.0, 0.0, 0.0], 1e308, ParameterError),  # the compiled window beyond the float range
    ("none", [0.3, -0.2, 0.0], 1e308, ParameterError),  # tilted: carve_nodes' window
    ("kinematic", [0.0, 0.0, 0.0], 0.1, ConfigError)])
def test_a_bad_pulse_in_one_env_changes_no_env(arm, theta, amplitude, error):
    env = TaskVectorEnv(3, config=SHORT, arm=arm)
    try:
        env.reset(seed=0)
        env.step(np.full((3, 2), 0.2, np.float32))
        state = _state(env)
        actions = np.empty(3, dtype=object)
        actions[0] = actions[2] = PulseCommand(np.array([0.1, -0.3, 0.0]))
        actions[1] = PulseCommand(np.array(theta), amplitude)
        with pytest.raises(error):
            env.step(actions)
        _assert_unchanged(env, state)
        env.step(np.zeros((3, 2), np.float32))  # and the batch goes on
    finally:
        env.close()


@pytest.mark.parametrize("arm", ["none", "kinematic"])
def test_envs_that_reset_while_the_others_fire_are_the_sync_env_bit_for_bit(arm):
    """Env 1 on a 3-pulse raster of its own (a new tissue state), env 0 and 2 on 4: their episodes end at other
    steps, so resets happen while the other envs fire; the batch's table follows the new tissue and rasters."""
    kwargs = {"config": {**SHORT, "raster_jitter": 1e-4}, "arm": arm}
    batched = gymnasium.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", **kwargs)
    sync = gymnasium.make_vec(ENV_ID, num_envs=3, vectorization_mode="sync", **kwargs)
    try:
        for surgery in (batched.envs[1].surgery, sync.envs[1].unwrapped.surgery):
            surgery.set_target(surgery.lesion, surgery.field, surgery._base_raster[:3])
        _assert_same_step(batched.reset(seed=8), sync.reset(seed=8))
        resets = []
        for action in np.random.default_rng(7).uniform(-0.6, 0.6, (14, 3, 2)).astype(np.float32):
            step = batched.step(action)
            _assert_same_step(step, sync.step(action))
            resets.append("pulse_index" not in step[-1] or not step[-1]["_pulse_index"].all())
        assert sum(resets) >= 3  # steps in which some envs reset and others fired
        for mine, theirs in zip(batched.envs, sync.envs):
            np.testing.assert_array_equal(mine.surgery.tissue.heights, theirs.unwrapped.surgery.tissue.heights)
            np.testing.assert_array_equal(mine.surgery.model.hfield_data, theirs.unwrapped.surgery.model.hfield_data)
    finally:
        batched.close()
        sync.close()


def test_an_own_path_rejection_leaves_each_clock_counting_its_own_pulses():
    """A too-deep pulse on an env's own path (after the batched envs fired) raises; each env's episode clock
    counts the pulses it fired."""
    env = TaskVectorEnv(3, config=SHORT, arm="none", max_episode_steps=2)
    env.reset(seed=0)
    env.envs[0].batched = False
    actions = np.empty(3, object)
    actions[0] = PulseCommand(np.zeros(3), 0.1)  # 0.1 m deep: beyond the heightfield
    actions[1] = actions[2] = PulseCommand(np.zeros(3))
    with pytest.raises(ConfigError, match="deeper than the heightfield"):
        env.step(actions)
    # the batched envs fired before it (documented): their clocks count their pulses, env 0's nothing
    assert [e.surgery.pulse_index for e in env.envs] == [0, 1, 1] and env._elapsed.tolist() == [0, 1, 1]


def test_envs_of_different_observation_spaces_are_refused():
    from lasersim.envs.pulse_batch import PulseBatch

    envs = [LaserAblationEnv(SHORT, arm="none", patch_size=size) for size in (5, 9)]
    with pytest.raises(ConfigError, match="env 1's observation space differs"):
        PulseBatch(envs)
    batch = PulseBatch(envs[:1])
    envs[0].reset(seed=0)
    space = envs[0].observation_space
    observations = {key: np.zeros((1, *space[key].shape), np.float32) for key in space}
    observations["height_patch_mm"] = np.zeros((1, 3, 3), np.float32)  # too small for the 5 x 5 patch
    with pytest.raises(ConfigError, match=r"observations\['height_patch_mm'\] must be a writeable float32 array of "
                                          r"shape \(1, 5, 5\)"):
        batch.fire([0], np.zeros((1, 3)), None, observations)
    observations["height_patch_mm"] = np.zeros((1, 5, 5), np.float32)
    observations["beam"].flags.writeable = False
    with pytest.raises(ConfigError, match=r"observations\['beam'\] must be a writeable"):
        batch.fire([0], np.zeros((1, 3)), None, observations)
    assert envs[0].surgery.pulse_index == 0


def test_a_weight_changed_mid_episode_is_read_at_the_next_step():
    """The batch reads the public over-cut weight at each step, as the task's own path does."""
    envs = [LaserAblationEnv({"raster_size": [3.6e-3, 3.6e-3], "raster_passes": 3}, arm="none") for _ in range(2)]
    envs[1].batched = False
    for env in envs:
        env.reset(seed=0)
        env.step(np.array([0.4, 0.4], np.float32))
        env.task.overcut_weight = 50.0
    overcut = False
    for _ in range(12):
        mine, theirs = (env.step(np.array([0.7, -0.7], np.float32)) for env in envs)
        assert mine[1] == theirs[1] and mine[4] == theirs[4]
        overcut |= theirs[4]["overcut_mm3"] > 0.0
    assert overcut  # the weight took part


def test_a_read_only_heightfield_is_refused_by_name():
    env = LaserAblationEnv(SHORT, arm="none")
    env.reset(seed=0)
    env.surgery.tissue._heights.flags.writeable = False
    with pytest.raises(ConfigError, match="writes heights in place: it must be writeable"):
        env.step(np.zeros(2, np.float32))


def test_a_steps_outputs_are_not_overwritten_by_the_next_step():
    """The batch's reward, flag and info arrays are taken as they are: each step's must be its own arrays."""
    env = TaskVectorEnv(3, config=SHORT, arm="none")
    env.reset(seed=0)
    rng = np.random.default_rng(1)
    held = []
    for _ in range(12):  # three 4-pulse episodes: steps that fire and steps that reset
        outputs = env.step(rng.uniform(env.action_space.low, env.action_space.high).astype(np.float32))
        held.append((outputs, copy.deepcopy(outputs)))
    for (obs, *arrays, info), (obs_copy, *arrays_copy, info_copy) in held:
        assert all(np.array_equal(obs[key], obs_copy[key]) for key in obs)
        assert all(np.array_equal(a, b) and a.dtype == b.dtype for a, b in zip(arrays, arrays_copy, strict=True))
        assert info.keys() == info_copy.keys()
        assert all(np.array_equal(info[key], info_copy[key]) for key in info)
    env.close()


def test_an_assigned_tissue_above_the_heightfields_range_is_refused_as_on_the_own_path():
    """A tissue assigned with heights above the heightfield's top (never written to MuJoCo before its pulse): the
    batched step raises the own path's ParameterError and changes no env (the other env's tissue and counters too),
    in the vector env and in the single env; the single env's own path raises the same error."""
    def raise_tissue(surgery):
        scene = surgery.scene
        surgery.tissue = TissueState(scene.grid_x, scene.grid_y, scene.pristine_heights + 1e-6, surgery.field)

    vector = TaskVectorEnv(2, arm="none")
    vector.reset(seed=0)
    raise_tissue(vector.envs[1].surgery)
    before = [(env.surgery.tissue.heights.copy(), env.surgery.tissue.n_pulses, env.surgery.pulse_index,
               np.array(env.surgery.model.hfield_data)) for env in vector.envs]
    with pytest.raises(ParameterError, match="heightfield's range"):
        vector.step(np.zeros((2, 2), np.float32))
    for env, (heights, n_pulses, index, hfield) in zip(vector.envs, before):
        assert np.array_equal(env.surgery.tissue.heights, heights) and env.surgery.tissue.n_pulses == n_pulses
        assert env.surgery.pulse_index == index and np.array_equal(env.surgery.model.hfield_data, hfield)
    for batched in (True, False):  # the single env's batched path, and its own path
        single = gymnasium.make(ENV_ID, arm="none").unwrapped
        single.reset(seed=0)
        single.batched = batched
        raise_tissue(single.surgery)
        heights, hfield = single.surgery.tissue.heights.copy(), np.array(single.surgery.model.hfield_data)
        with pytest.raises(ParameterError, match="heightfield's range"):
            single.step(np.zeros(2, np.float32))  # either path: the refused step changes nothing
        assert np.array_equal(single.surgery.tissue.heights, heights) and single.surgery.pulse_index == 0
        assert single.surgery.tissue.n_pulses == 0 and np.array_equal(single.surgery.model.hfield_data, hfield)
