"""Tests of the resection policies (lasersim.planners.resect_policy, resection_planner, raster_planner)."""

import json

import numpy as np
import pytest

from lasersim.cli import main
from lasersim.envs.resection_task import ResectionTask
from lasersim.envs.surgery import LaserSurgery
from lasersim.errors import ConfigError, ParameterError
from lasersim.planners.line_of_sight import line_of_sight_clear
from lasersim.planners.raster_planner import RasterPlannerPolicy
from lasersim.planners.resect_policy import ResectOpenPolicy, ResectPolicy, carve_pulse
from lasersim.planners.tilt_pass import Pulse, tilted_direction
from lasersim.policy import PulseCommand
from lasersim.planners.resection_planner import ResectionPlanner, ResectSettings
from lasersim.policy_registry import make_policy
from lasersim.rotation import angles_from_direction, incident_vector

LESION = "train_5"  # a small terraced train lesion (12 mm3)


@pytest.fixture(scope="module")
def task():
    surgery = LaserSurgery(arm="none")
    yield ResectionTask(surgery, {"randomize": False}, split="train")
    surgery.close()


def _commands(task, policy, n):
    task.reset(0, LESION)
    policy.reset(seed=0)
    out = []
    for _ in range(n):
        command = task.command(policy.act(task.view()))
        out.append(command)
        task.fire(command)
    return out


def test_policies_are_registered():
    assert isinstance(make_policy("resect"), ResectPolicy)
    assert isinstance(make_policy("resect_open"), ResectOpenPolicy)
    assert isinstance(make_policy("raster_planner"), RasterPlannerPolicy)


def test_a_perpendicular_pulse_carves_what_the_plan_predicts(task):
    """The superposition the deconvolution inverts: the env's cut equals the profile's d(s) column by column."""
    task.reset(0, LESION)
    policy = ResectPolicy()
    command = policy.act(task.view())
    window = policy.planner.window
    predicted = np.array(task.view().heights[window])
    carve_pulse(predicted, policy.planner.x, policy.planner.y, task.view().beam,
                Pulse(command.center, command.amplitude, np.array([0.0, 0.0, -1.0])))
    task.fire(task.command(command))
    np.testing.assert_allclose(task.view().heights[window], predicted, atol=1e-9)


def test_a_tilted_pulse_carves_what_the_open_loop_simulation_predicts(task):
    """carve_pulse (the crater model on the planner's window) against the env's carve of the same tilted pulse."""
    task.reset(0, LESION)
    policy = ResectPolicy()
    policy.act(task.view())  # sets the window up
    planner, view = policy.planner, task.view()
    center = np.array([planner.x[len(planner.x) // 2], planner.y[len(planner.y) // 2]])
    pulse = Pulse(center, 3e-4, tilted_direction(np.array([0.6, 0.8]), 0.5))
    predicted = np.array(view.heights[planner.window])
    carve_pulse(predicted, planner.x, planner.y, view.beam, pulse)
    task.fire(task.command(PulseCommand(angles_from_direction(pulse.direction), pulse.amplitude, center)))
    np.testing.assert_allclose(task.view().heights[planner.window], predicted, atol=1e-9)
    assert predicted.min() < view.heights[planner.window].max() - 2e-4


def test_the_model_is_read_from_the_craters(task):
    """Nominal: gain and width 1, no pointing error; randomised: the drawn gain and width, the pointing error seen."""
    _commands(task, ResectPolicy(), 1)
    policy = ResectPolicy()
    _commands(task, policy, 6)
    assert policy.planner.model.gain == pytest.approx(1.0, abs=1e-3) and policy.planner.pointing_error() < 1e-6
    randomised = ResectionTask(task.surgery, {"randomize": True}, split="train")
    randomised.reset(3, LESION)
    policy.reset(seed=3)
    for _ in range(12):
        randomised.fire(randomised.command(policy.act(randomised.view())))
    true, nominal = randomised.draw.beam, randomised.view().beam
    model = policy.planner.model
    assert model.samples >= 3
    assert model.gain == pytest.approx(true.amplitude / nominal.amplitude, rel=0.06)
    assert model.width == pytest.approx(true.sigma / nominal.sigma, rel=0.03)
    assert 2e-5 < policy.planner.pointing_error() < 4e-4  # pointing_sd 0.1 mm per axis


def test_resect_is_deterministic(task):
    first = _commands(task, ResectPolicy(), 6)
    again = _commands(task, ResectPolicy(), 6)
    for a, b in zip(first, again):
        assert a.amplitude == b.amplitude and np.array_equal(a.center, b.center) and not np.any(a.theta)
    assert task.metrics["critical_mm3"] == 0.0


def test_each_pulse_keeps_its_core_above_the_floor(task):
    """After every pulse the columns of its core (crater >= core x its peak) stay above floor - tau."""
    task.reset(0, LESION)
    policy = ResectPolicy()
    for _ in range(8):
        command = policy.act(task.view())
        task.fire(task.command(command))
        planner = policy.planner
        s_sq = (planner.x[None, :] - command.center[0]) ** 2 + (planner.y[:, None] - command.center[1]) ** 2
        core = planner.beam.radial_depth(s_sq) >= planner.settings.core * planner.beam.amplitude
        room = task.view().heights[planner.window] - planner.floor
        assert room[core].min() >= -planner.settings.depth_tolerance - 1e-8


def test_open_loop_equals_closed_loop_without_model_error(task):
    closed = _commands(task, ResectPolicy(adapt=False), 5)
    opened = _commands(task, ResectOpenPolicy(), 5)
    for a, b in zip(closed, opened):
        np.testing.assert_allclose(a.center, b.center, atol=1e-12)
        assert a.amplitude == pytest.approx(b.amplitude, rel=1e-6)


def test_raster_planner_keeps_the_box_and_the_line_of_sight(task):
    view = task.view()
    for command in _commands(task, RasterPlannerPolicy(), 4):
        assert np.all(command.theta >= view.theta_lower - 1e-12) and np.all(command.theta <= view.theta_upper + 1e-12)
        assert command.amplitude == pytest.approx(view.beam.amplitude)
    task.reset(0, LESION)
    policy = RasterPlannerPolicy()
    command = policy.act(task.view())
    center = np.array([*command.center, task.surgery.tissue.height_at(command.center)])
    assert line_of_sight_clear(view.heights, view.grid_x, view.grid_y, center, incident_vector(command.theta))


@pytest.mark.parametrize("key, value", [("margin", -1.0), ("pitch", 0.0), ("core", 1.0), ("overcut_weight", 0.5),
                                        ("center_stride", 0), ("tilt", 2.0), ("cleanup_tolerance", -1e-6),
                                        ("stop_residual", 1.0), ("stall_pulses", 0), ("noisy_overcut_budget", -0.01),
                                        ("overcut_budget", float("inf")), ("stall_pointing", float("nan")),
                                        ("cleanup_residual", float("-inf")), ("pitch", "0.2"), ("pitch", 10**400),
                                        ("iterations", 1.5), ("iterations", True), ("overcut_weight", False),
                                        ("adapt", 1), ("cleanup", None), ("iterations", 10**12),
                                        ("replan_iterations", 100_001)])
def test_bad_settings_are_named_errors(key, value):
    with pytest.raises(ParameterError, match=key):
        ResectSettings(**{key: value})


def test_settings_from_a_mapping():
    """Every field by name, ints where floats go (and numpy scalars); an unknown name or a non-object is named."""
    settings = ResectSettings.from_mapping({"overcut_weight": 100, "iterations": np.int64(7), "adapt": False})
    assert settings == ResectSettings(overcut_weight=100.0, iterations=7, adapt=False)
    assert ResectSettings.from_mapping({}) == ResectSettings()
    with pytest.raises(ConfigError, match="'pich'"):
        ResectSettings.from_mapping({"pich": 2e-4})
    with pytest.raises(ConfigError, match="list"):
        ResectSettings.from_mapping([["pitch", 2e-4]])


def test_lasersim_resect_runs_the_policy_and_stops_when_finished(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["resect", "--lesion", LESION, "--policy", "resect", "--out", str(out), "--json"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["policy"] == "resect" and metrics["critical_mm3"] == 0.0
    assert metrics["removed_mm3"] == pytest.approx(
        metrics["removed_target_mm3"] + metrics["overcut_mm3"] + metrics["critical_mm3"], abs=1e-9)
    assert metrics["n_pulses"] < metrics["budget"]  # stopped by the policy or the completeness threshold
    assert metrics["overcut_fraction"] < 0.02 and metrics["completeness"] > 0.4


def _episode(task, policy):
    task.reset(0, LESION)
    policy.reset(seed=0)
    out = []
    while not (policy.finished or task.terminated or task.truncated):
        out.append(task.command(policy.act(task.view())))
        task.fire(out[-1])
    return out, dict(task.metrics)


def test_the_budget_pass_only_appends_pulses_and_keeps_within_its_budget(task):
    """Nominal: the pulses before the budget pass are those without it; the over-cut ends within the budget."""
    without, plain = _episode(task, ResectPolicy(overcut_budget=0.0))
    budget = 0.012
    policy = ResectPolicy(overcut_budget=budget)
    with_budget, metrics = _episode(task, policy)
    assert len(with_budget) > len(without)
    for a, b in zip(without[:-1], with_budget):  # without: its last pulse is the idle one
        assert a.amplitude == b.amplitude and np.array_equal(a.center, b.center) and np.array_equal(a.theta, b.theta)
    assert metrics["completeness"] > plain["completeness"]
    assert metrics["overcut_fraction"] <= max(plain["overcut_fraction"], budget) + 1e-3  # the metric's own grid
    assert metrics["critical_mm3"] == 0.0


@pytest.fixture(scope="module")
def noisy():
    surgery = LaserSurgery(arm="none")
    yield ResectionTask(surgery, {"randomize": True}, split="train")
    surgery.close()


def test_under_pointing_error_the_budget_pass_spends_the_noisy_budget(noisy):
    """Randomised: the craters land off centre, so the budget pass gets noisy_overcut_budget and removes more
    target than with the nominal budget; the pulses before it are the same, no critical tissue is cut."""
    plain_policy, policy = ResectPolicy(noisy_overcut_budget=0.008), ResectPolicy()
    plain, plain_metrics = _episode(noisy, plain_policy)
    spent, metrics = _episode(noisy, policy)
    planner = policy.planner
    assert planner.pointing_error() > policy.settings.stall_pointing
    assert planner.budget_pass.budget == pytest.approx(policy.settings.noisy_overcut_budget * planner.target_volume)
    assert plain_policy.planner.budget_pass.budget == pytest.approx(0.008 * planner.target_volume)
    before = next(k for k, (a, b) in enumerate(zip(plain, spent)) if a.amplitude != b.amplitude)
    assert before > 10  # the plan and the clean-up pass: the same pulses
    assert metrics["completeness"] > plain_metrics["completeness"] + 0.05
    assert metrics["critical_mm3"] == 0.0
    budget_pass = planner.budget_pass
    assert budget_pass.overcut(noisy.view().heights[planner.window]) <= budget_pass.budget * 1.5  # pointing noise


def test_without_pointing_error_the_budget_is_the_nominal_one(task):
    """Nominal: the craters land where commanded, the budget pass keeps overcut_budget (the episode as before)."""
    policy = ResectPolicy(noisy_overcut_budget=0.5)
    pulses, metrics = _episode(task, policy)
    reference, reference_metrics = _episode(task, ResectPolicy(noisy_overcut_budget=0.0))
    planner = policy.planner
    assert planner.pointing_error() < policy.settings.stall_pointing
    assert planner.budget_pass.budget == pytest.approx(policy.settings.overcut_budget * planner.target_volume)
    assert len(pulses) == len(reference) and metrics["completeness"] == reference_metrics["completeness"]


def _phase(planner) -> str:
    return "budget" if planner.budget_pass is not None else "clean-up" if planner.cleanup is not None else "plan"


def test_the_stall_rule_holds_when_the_residual_stops_falling_under_pointing_error(noisy, monkeypatch):
    """Randomised: each verdict of ``stalled()`` equals the rule recomputed from the views (the residual,
    the sum of (h - F)_+ over the footprint, fell by less than stall_drop over the pass's last stall_pulses
    pulses; the pointing error above stall_pointing), the rule fires, and each time it does the pass ends."""
    verdicts, rule = [], ResectionPlanner.stalled

    def recorded(self) -> bool:
        verdicts.append(rule(self))
        return verdicts[-1]

    monkeypatch.setattr(ResectionPlanner, "stalled", recorded)
    policy = ResectPolicy()
    s = policy.settings
    noisy.reset(0, LESION)
    policy.reset(seed=0)
    noisy.fire(noisy.command(policy.act(noisy.view())))
    planner, residuals = policy.planner, [policy.planner.first_residual]
    assert verdicts == [False]
    while not (policy.finished or noisy.terminated or noisy.truncated):
        heights = np.asarray(noisy.view().heights[planner.window])
        residual = float(np.where(planner.footprint, np.maximum(heights - planner.floor, 0.0), 0.0).sum())
        assert planner.residual(heights) == pytest.approx(residual, rel=1e-12)
        phase, pointing, calls = _phase(planner), planner.pointing_error(), len(verdicts)
        command = policy.act(noisy.view())
        if len(verdicts) > calls:  # the planner reached the rule (it was not finished, the stop rule did not end it)
            residuals.append(residual)
            expected = (len(residuals) > s.stall_pulses and pointing > s.stall_pointing
                        and residual > (1.0 - s.stall_drop) * residuals[-1 - s.stall_pulses])
            assert verdicts[-1] == expected
            if expected:
                assert planner.finished or _phase(planner) != phase
        if _phase(planner) != phase:
            residuals = residuals[-1:]  # the next pass's history starts at the hand-over
        noisy.fire(noisy.command(command))
    assert sum(verdicts) >= 2 and len(verdicts) > 2 * s.stall_pulses
