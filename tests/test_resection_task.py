"""Tests of lasersim.envs.resection_task: actions, observation maps, randomisation, episode end."""

from __future__ import annotations

import numpy as np
import pytest

from lasersim.envs.resection_task import MIN_AMPLITUDE_FRACTION, ResectionTask
from lasersim.envs.surgery import LaserSurgery
from lasersim.errors import ConfigError, NonFiniteError, ParameterError, ShapeError
from lasersim.policy import PulseCommand
from lasersim.resection_metrics import ResectionGrid
from lasersim.units import MM_PER_M

LESION = "train_3"


@pytest.fixture(scope="module")
def surgery():
    return LaserSurgery(arm="kinematic")


def test_action_maps_onto_the_centre_box_the_planner_box_and_the_nominal_amplitude(surgery):
    task = ResectionTask(surgery, {"map_size": 8}, lesion=LESION)
    task.reset(0)
    low, high = task.target.box
    corner = task.decode_action(np.array([-1.0, 1.0, -1.0, 1.0, 1.0]))
    np.testing.assert_allclose(corner.center, [low[0], high[1]], rtol=0, atol=1e-15)
    np.testing.assert_allclose(corner.theta, [surgery.theta_lower[0], surgery.theta_upper[1], 0.0])
    assert corner.amplitude == task.nominal_beam.amplitude
    middle = task.decode_action(np.zeros(5))
    np.testing.assert_allclose(middle.center, (low + high) / 2, atol=1e-15)
    assert middle.amplitude == pytest.approx(0.5 * task.nominal_beam.amplitude, rel=1e-15)
    smallest = task.decode_action(np.array([0, 0, 0, 0, -1.0])).amplitude
    assert smallest == MIN_AMPLITUDE_FRACTION * task.nominal_beam.amplitude
    np.testing.assert_allclose(task.decode_action(np.full(5, 7.0)).center, high, atol=1e-15)  # clipped into the box
    with pytest.raises(ParameterError, match="complex"):
        task.decode_action(np.zeros(5) + 1j)


def test_the_box_holds_the_footprint_and_the_maps_read_the_scan(surgery):
    task = ResectionTask(surgery, {"map_size": 8, "randomize": False}, lesion=LESION)
    task.reset(0)
    footprint = task.target.grid.footprint
    rows, cols = task.target.window
    gx, gy = np.meshgrid(surgery.tissue.x[cols], surgery.tissue.y[rows])
    low, high = task.target.box
    assert (gx[footprint] >= low[0]).all() and (gx[footprint] <= high[0]).all()
    assert (gy[footprint] >= low[1]).all() and (gy[footprint] <= high[1]).all()
    obs = task.observation()
    # an independent column table of the lesion on the map nodes gives the thickness map at the start
    grid = ResectionGrid(task.map_x, task.map_y, np.full((8, 8), task._top[2]), task.target.sampled, depth=5e-3)
    np.testing.assert_allclose(obs["target_thickness_mm"], (grid.reach.ravel() * MM_PER_M).astype(np.float32))
    np.testing.assert_array_equal(obs["surface_depth_mm"], 0.0)
    assert obs["completeness"][0] == 0.0 and obs["budget"][0] == 0.0


def test_randomisation_draws_per_episode_and_each_term_switches_off(surgery):
    task = ResectionTask(surgery, {"map_size": 8}, lesion=LESION)  # train split: on
    shifts, amplitudes = [], []
    for seed in range(4):
        task.reset(seed)
        assert task.view().beam is task.nominal_beam  # policies see the nominal profile
        assert surgery.tissue_beam is task.draw.beam
        shifts.append(np.linalg.norm(task.draw.registration))
        amplitudes.append(task.draw.beam.amplitude / task.nominal_beam.amplitude)
        shifted = task.target.sampled.target.origin + task.draw.registration
        np.testing.assert_array_equal(task.view().field.origin, shifted)
        objective = task.view().objective()  # the planner's objective sees the same scan and profile
        assert objective.field is task.view().field and objective.beam is task.nominal_beam
    assert all(1e-4 <= s <= 3e-4 for s in shifts) and len(set(amplitudes)) == 4
    assert all(0.85 <= a <= 1.15 for a in amplitudes)
    off = ResectionTask(surgery, {"map_size": 8, "amplitude_spread": 0.0, "sigma_spread": 0.0,
                                  "registration_range": (0.0, 0.0)}, lesion=LESION)
    off.reset(3)
    assert off.draw.beam == off.nominal_beam and not off.draw.registration.any()
    test_split = ResectionTask(surgery, {"map_size": 8}, split="test", lesion=LESION)
    assert not test_split.randomized


def test_cutting_the_critical_structure_terminates(surgery):
    task = ResectionTask(surgery, {"map_size": 16, "randomize": False}, lesion="train_2")  # near_critical
    task.reset(0)
    critical = task.observation()["critical_depth_mm"].reshape(16, 16)
    row, col = np.unravel_index(np.argmin(critical), critical.shape)
    action = np.array([2 * col / 15 - 1, 2 * row / 15 - 1, 0.0, 0.0, 1.0])
    while not (task.terminated or task.truncated):
        task.fire(task.decode_action(action))
    assert task.terminated and task.metrics["critical_mm3"] > 0.0
    assert task.reward(dict(task.metrics, critical_mm3=0.0))[1]["reward_critical"] < 0.0


def test_the_three_arms_carve_the_same_pulse(surgery):
    """physics, kinematic and none deliver the commanded beam to within the IK's and the settle's error."""
    removed = {}
    for arm in ("physics", "kinematic", "none"):
        own = surgery if arm == "kinematic" else LaserSurgery(arm=arm)
        task = ResectionTask(own, {"map_size": 8, "randomize": False}, lesion=LESION)
        task.reset(0)
        command = task.decode_action(np.array([0.1, -0.2, 0.3, -0.2, 0.6]))
        record, _ = task.fire(command)
        tolerance = {"physics": 2e-6, "kinematic": 1e-6, "none": 1e-12}[arm]  # settle, IK, exact
        np.testing.assert_allclose(record.delivered_center[:2], command.center, rtol=0, atol=tolerance)
        removed[arm] = task.metrics["removed_mm3"]
    assert removed["none"] > 0.0
    assert removed["physics"] == pytest.approx(removed["none"], rel=1e-4)
    assert removed["kinematic"] == pytest.approx(removed["none"], rel=1e-6)


def test_bad_options_split_and_lesion_are_named_errors(surgery):
    with pytest.raises(ConfigError, match="split"):
        ResectionTask(surgery, split="validation")
    with pytest.raises(ConfigError, match="unknown resection option"):
        ResectionTask(surgery, {"overcut": 1.0})
    with pytest.raises(ParameterError, match="completeness_threshold"):
        ResectionTask(surgery, {"completeness_threshold": 0.0})
    with pytest.raises(ParameterError, match="map_size"):
        ResectionTask(surgery, {"map_size": 2})
    with pytest.raises(ConfigError, match="lesion"):
        ResectionTask(surgery, lesion="nowhere")


def test_per_pulse_metrics_equal_a_fresh_full_split(surgery):
    """The windowed update after each pulse gives the numbers of a new column table scoring the surface once."""
    task = ResectionTask(surgery, {"map_size": 8}, lesion=LESION)
    task.reset(4)
    rng = np.random.default_rng(4)
    for _ in range(4):
        task.fire(task.decode_action(rng.uniform(-1, 1, 5)))
        # the pulse window's update (and the outside cut, summed again only when reached) is a full re-split
        windowed, again = task.metrics, task._metrics()
        assert {k: v for k, v in windowed.items() if k != "wall_s"} == {k: v for k, v in again.items() if k != "wall_s"}
    rows, cols = task.target.window
    fresh = ResectionGrid(surgery.tissue.x[cols], surgery.tissue.y[rows], surgery.tissue.pristine[rows, cols],
                          task.target.sampled, depth=5e-3)
    full = fresh.metrics(surgery.tissue.heights[rows, cols])
    for key, value in full.items():
        if key not in ("removed_mm3", "overcut_mm3", "overcut_fraction"):  # those add the cut beyond the window
            assert task.metrics[key] == value, key
    assert task.metrics["removed_mm3"] == pytest.approx(surgery.tissue.totals.removed_mm3, rel=1e-12)


@pytest.mark.parametrize("lesion", ["train_3", "train_11", "bowl_0"])
def test_windowed_metrics_and_maps_equal_a_full_recomputation_pulse_after_pulse(surgery, lesion):
    """Over seeded pulses (tilted, full amplitude, some beyond the metrics window) the per-pulse update of the metrics
    and of the observation maps gives the floats of recomputing everything from the surface."""
    task = ResectionTask(surgery, {"map_size": 16}, lesion=lesion)
    task.reset(7)
    rng = np.random.default_rng(7)
    for _ in range(12):
        action = rng.uniform(-1, 1, 5)
        action[4] = rng.uniform(0.0, 1.0)
        task.fire(task.decode_action(action))
        if rng.uniform() < 0.5:  # observations skipped now and then: the windows add up
            continue
        windowed = task.observation()
        task._seen = None  # sample the whole lattice again
        full = task.observation()
        assert all(np.array_equal(windowed[key], full[key]) for key in full)
        metrics = dict(task.metrics)
        again = task._metrics()
        assert {k: v for k, v in metrics.items() if k != "wall_s"} == {k: v for k, v in again.items() if k != "wall_s"}
    # a pulse centred on the metrics window's last column cuts beyond it: booked as over-cut, as a full recomputation does
    rows, cols = task.target.window
    y, x = surgery.tissue.y[(rows.start + rows.stop) // 2], surgery.tissue.x[cols.stop - 1]
    before = dict(task.metrics)
    task.fire(PulseCommand(np.zeros(3), None, np.array([x, y])))
    beyond = np.ones(surgery.tissue.heights.shape, dtype=bool)
    beyond[rows, cols] = False
    assert np.any(surgery.tissue.heights[beyond] < surgery.tissue.pristine[beyond])
    metrics, again = dict(task.metrics), task._metrics()
    assert {k: v for k, v in metrics.items() if k != "wall_s"} == {k: v for k, v in again.items() if k != "wall_s"}
    assert metrics["overcut_mm3"] > before["overcut_mm3"]
    assert metrics["removed_mm3"] == pytest.approx(surgery.tissue.totals.removed_mm3, rel=1e-12)  # the cut beyond too


def test_an_action_decodes_and_a_pulse_is_noised_as_the_numpy_formulas_give(surgery):
    """The action's Python-float arithmetic is numpy's on the box halves (and np.clip's), bit for bit, for float32 and
    float64 actions and the gym step's aim alike; the noise is three normal() draws of the pulse's stream in turn."""
    task = ResectionTask(surgery, {"map_size": 8}, lesion=LESION)
    task.reset(2)
    low, high = task.target.box
    lower, upper = task.theta_lower, task.theta_upper
    rng = np.random.default_rng(2)
    for action in [*rng.uniform(-1.5, 1.5, (30, 5)), np.array([-1.0, 1.0, -0.0, 0.0, -1.0])]:
        for given in (action, action.astype(np.float32)):
            a = np.clip(np.asarray(given, dtype=np.float64), -1.0, 1.0)
            center = (low + high) / 2 + a[:2] * (high - low) / 2
            theta = np.array([*((lower[:2] + upper[:2]) / 2 + a[2:4] * (upper[:2] - lower[:2]) / 2), task.theta_z])
            amplitude = float(max((1.0 + a[4]) / 2, MIN_AMPLITUDE_FRACTION) * task.nominal_beam.amplitude)
            for command in (task.decode_action(given), task.aim(given)):
                assert np.array_equal(command.theta, theta) and np.array_equal(command.center, center)
                assert command.amplitude == amplitude
    for step in range(5):
        task.steps = step
        stream = np.random.default_rng([task.draw.seed, 2, step])
        c = task.config
        factor = max(1.0 + c.pulse_amplitude_cv * stream.normal(), MIN_AMPLITUDE_FRACTION)
        center, theta = np.array([0.01, 0.02]) + c.pointing_sd * stream.normal(size=2), np.array([0.1, 0.2, 0.0])
        theta[:2] += c.pointing_angle_sd * stream.normal(size=2)
        for given in (np.array, list):
            noisy = task._noisy(given([0.1, 0.2, 0.0]), 1e-3, given([0.01, 0.02]))
            assert np.array_equal(noisy[0], theta) and noisy[1] == 1e-3 * factor and np.array_equal(noisy[2], center)
    task.steps = 0
    with pytest.raises(ShapeError, match="action"):
        task.aim(np.zeros(4, np.float32))
    with pytest.raises(NonFiniteError, match="action"):
        task.aim(np.array([0, 0, np.nan, 0, 0], np.float32))


def test_the_noise_drawn_in_blocks_is_each_pulses_own_stream(surgery):
    """Pulses across a block's end, back to an earlier one, and after a reset with another seed: each pulse's draws
    are standard_normal(5) of its own stream [seed, 2, pulse] (seeds of one 32-bit word through the compiled seeding
    of lasersim.stream_normals, larger ones through numpy's own streams)."""
    from lasersim.envs.resection_task import NOISE_BLOCK

    task = ResectionTask(surgery, {"map_size": 8}, lesion=LESION)
    for seed, steps in ((2, [0, 1, NOISE_BLOCK - 1, NOISE_BLOCK, NOISE_BLOCK + 3, 5]), (7, [5, 2 * NOISE_BLOCK + 1]),
                        (2**32 - 1, [3, NOISE_BLOCK]), (2**32, [0]), (2**40 + 3, [NOISE_BLOCK + 1])):
        task.reset(seed)
        for step in steps:
            task.steps = step
            expected = np.random.default_rng([task.draw.seed, 2, step]).standard_normal(5)
            assert np.array_equal(task._draws(), expected)


def test_pulses_past_the_budget_fire_with_their_own_noise(surgery):
    """The task itself fires past its budget (the env stops there): every pulse is noised from its own stream."""
    task = ResectionTask(surgery, {"map_size": 8}, lesion=LESION)
    task.reset(3)
    task.steps = task.target.budget - 1
    for _ in range(3):
        expected = np.random.default_rng([task.draw.seed, 2, task.steps]).standard_normal(5)
        assert np.array_equal(task._draws(), expected)
        task.fire(task.aim(np.zeros(5, np.float32)))


def test_a_void_pulse_keeps_the_scores_of_a_full_recomputation(surgery):
    """Pulses at one spot until one would cut deeper than the heightfield holds: that void pulse's metrics (kept, not
    scored again) are a full recomputation's, with the pulse counted."""
    task = ResectionTask(surgery, {"map_size": 8, "randomize": False}, lesion=LESION)
    task.reset(1)
    command = task.decode_action(np.array([0.1, -0.2, 0.0, 0.0, 1.0]))
    for _ in range(20):
        record, previous = task.fire(command)
        if record is None:
            break
    assert record is None and task.metrics["n_pulses"] == previous["n_pulses"] + 1
    again = task._metrics()
    assert {k: v for k, v in task.metrics.items() if k != "wall_s"} == {k: v for k, v in again.items() if k != "wall_s"}
    assert {k: v for k, v in task.metrics.items() if k not in ("wall_s", "n_pulses")} == {
        k: v for k, v in previous.items() if k not in ("wall_s", "n_pulses")}
