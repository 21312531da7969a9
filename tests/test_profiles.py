"""The profile registry, and the BeamProfile seam end to end with a profile that is not Gaussian.

A cosine bump (the test double: the profile of docs/examples/custom_profile.py, one class
written the way a user adds a profile) runs through a pulse on the tissue, the planner, a
whole episode and the gym env.
"""

from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium
import numpy as np
import pytest

import lasersim.envs  # noqa: F401  (registers the env)
from lasersim import (
    PROFILES,
    GaussianBeam,
    ParameterError,
    RadialBeam,
    SuperGaussianBeam,
    TissueState,
    make_profile,
    profile_class,
    profile_from_spec,
    profile_name,
    register_profile,
)
from lasersim import parameters as parameters_module
from lasersim.envs.episode import run_episode
from lasersim.envs.gym_env import ENV_ID
from lasersim.envs.surgery import LaserSurgery
from lasersim.parameters import append_laser_row, default_table_path, laser_table
from lasersim.planners import plan
from lasersim.rotation import incident_vector


def _example(name: str):
    """Import ``docs/examples/NAME.py`` as a module."""
    path = Path(__file__).resolve().parents[1] / "docs" / "examples" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


CosineBump = _example("custom_profile").CosineBump
"""The test double: the documented example's profile, d = L (1 + cos(pi s / R)) / 2 inside R."""


class AllTarget:
    """A signed field that is target everywhere."""

    def value(self, points):
        return np.ones(len(points))


BUMP = CosineBump(1.4e-3, 1.6e-3)
GAUSSIAN_TWIN = GaussianBeam(1.4e-3, 0.6e-3)


def test_registry_names_the_built_in_profiles():
    assert PROFILES["gaussian"] is GaussianBeam
    assert profile_class("super_gaussian") is SuperGaussianBeam
    assert profile_class("radial") is RadialBeam
    assert profile_name(GaussianBeam(1e-3, 1e-3)) == "gaussian"
    assert make_profile("gaussian", {"amplitude_mm": 1.0, "sigma_mm": 0.5}) == GaussianBeam(1e-3, 0.5e-3)
    spec = {"kind": "super_gaussian", "amplitude_mm": 1.0, "sigma_mm": 0.5, "shape_exponent": 2.0}
    assert profile_from_spec(spec) == SuperGaussianBeam(1e-3, 0.5e-3, 2.0)
    gaussian = GaussianBeam(1e-3, 2e-4)
    assert profile_from_spec({"kind": "gaussian", **gaussian.parameters_mm()}) == gaussian


def test_unknown_or_bad_profiles_are_named_errors(monkeypatch):
    with pytest.raises(ParameterError, match="unknown beam profile 'lorentz'.*gaussian"):
        profile_class("lorentz")
    with pytest.raises(ParameterError, match="cannot load beam profile 'no_such_module:X'"):
        profile_class("no_such_module:X")
    with pytest.raises(ParameterError, match="not a BeamProfile subclass"):
        profile_class("math:pi")
    with pytest.raises(ParameterError, match="taken"):
        register_profile("gaussian", CosineBump)
    with pytest.raises(ParameterError, match="must be a BeamProfile subclass"):
        register_profile("x", dict)
    with pytest.raises(ParameterError, match=r"missing \['sigma_mm'\]"):
        make_profile("gaussian", {"amplitude_mm": 1.0})
    for spec in ({"amplitude_mm": 1.0}, {"kind": 3}, "gaussian"):
        with pytest.raises(ParameterError, match="a profile spec is"):
            profile_from_spec(spec)


def test_a_registered_profile_is_named_and_loaded_by_module_path(monkeypatch):
    monkeypatch.setitem(PROFILES, "cosine_bump", CosineBump)
    assert profile_name(BUMP) == "cosine_bump"
    assert profile_class(f"{__name__}:CosineBump") is CosineBump


def test_test_double_slope_matches_finite_differences():
    s_sq = np.linspace(0.0, 3e-6, 41)
    step = 1e-12
    numeric = (BUMP.radial_depth(s_sq + step) - BUMP.radial_depth(np.maximum(s_sq - step, 0.0))) / (
        s_sq + step - np.maximum(s_sq - step, 0.0))
    np.testing.assert_allclose(BUMP.radial_slope(s_sq), numeric, rtol=2e-4, atol=1e-3)


def test_the_test_double_carves_the_tissue_with_its_own_footprint():
    axis = np.linspace(-4e-3, 4e-3, 161)
    tissue = TissueState(axis, axis, np.zeros((161, 161)), AllTarget())
    result = tissue.apply_pulse(np.zeros(3), [0.0, 0.0, -1.0], BUMP)
    volumes = result.volumes
    depth = -tissue.heights
    rows, cols = result.window
    r = np.hypot(*np.meshgrid(axis, axis))
    np.testing.assert_allclose(depth, BUMP.radial_depth(r**2), atol=1e-15)
    assert depth[r > BUMP.radius].max() == 0.0 and depth.max() == pytest.approx(BUMP.amplitude)
    # The window comes from the profile's support radius (the bump has no sigma): it covers the bump.
    spacing = axis[1] - axis[0]
    assert axis[cols][-1] + spacing > BUMP.support_radius(tissue.cutoff)
    assert -axis[cols][0] + spacing > BUMP.support_radius(tissue.cutoff)
    assert volumes.removed == pytest.approx(BUMP.plane_integral(), rel=1e-3)


def test_the_planner_optimises_the_test_double_with_its_own_gradient():
    from lasersim.boundaries import GaussianBowl

    bowl = GaussianBowl(depth=2e-3, width=1.2e-3, center_xy=(0.5e-3, 0.3e-3))
    field = bowl.field(np.array([-3e-3, -3e-3, -3e-3]), np.array([3e-3, 3e-3, 0.4e-3]), 0.1e-3)
    axis = np.linspace(-1e-3, 1e-3, 7)
    points = np.stack(np.meshgrid(axis, axis, [0.0], indexing="ij"), axis=-1).reshape(-1, 3)
    from lasersim import ContourObjective

    objective = ContourObjective(BUMP, field, points, np.zeros(3), eps=0.6e-3)
    theta = np.array([0.2, -0.1, 0.0])
    _, gradient = objective.value_and_grad(theta)
    step = 1e-6
    numeric = [(objective.value(theta + step * e) - objective.value(theta - step * e)) / (2 * step) for e in np.eye(3)]
    np.testing.assert_allclose(gradient, numeric, rtol=1e-4, atol=1e-9)
    result = plan(objective, np.zeros(3), method="multistart")
    assert result.initial_cost > 0.0
    assert result.cost < 0.5 * result.initial_cost
    # The batched evaluation (every angle at once, through BeamProfile.depth) agrees with one at a time.
    np.testing.assert_allclose(objective.values(np.array([theta, result.theta])),
                               [objective.value(theta), result.cost], rtol=1e-10)


@pytest.fixture
def bump_table(tmp_path, monkeypatch):
    """A laser table with a row ``bump`` of the test double, used as the packaged one."""
    monkeypatch.setitem(PROFILES, "cosine_bump", CosineBump)
    table = tmp_path / "lasers.csv"
    table.write_text(default_table_path().read_text(encoding="utf-8"))
    append_laser_row("bump", BUMP, 1e-4, "test double", path=table)
    monkeypatch.setattr(parameters_module, "default_table_path", lambda: table)
    assert laser_table()["bump"].beam == BUMP
    return table


SHORT = {"raster_size": [2.4e-3, 1.2e-3], "laser": "bump"}


def test_a_whole_episode_runs_on_the_test_double(bump_table):
    surgery = LaserSurgery(SHORT, arm="kinematic")
    assert surgery.beam == BUMP
    # A perpendicular pulse on the flat surface removes the bump's plane integral.
    surgery.fire(surgery.plan("perpendicular"))
    assert surgery.tissue.totals.removed == pytest.approx(BUMP.plane_integral(), rel=0.01)
    result = run_episode(surgery, "planner")
    assert len(result.records) == 6
    assert surgery.tissue.totals.removed > 3.0 * BUMP.plane_integral()


def test_the_gym_env_runs_on_the_test_double(bump_table):
    env = gymnasium.make(ENV_ID, config=SHORT, arm="kinematic", control_amplitude=True)
    env.reset(seed=0)
    task = env.unwrapped.task
    assert task.surgery.beam == BUMP
    # Half the amplitude range: the profile's with_amplitude scales the bump, whose volume scales alike.
    amplitude = task.decode_action(np.array([0.1, -0.1, 0.5])).amplitude
    _, reward, *_, info = env.step(np.array([0.1, -0.1, 0.5], dtype=np.float32))
    assert np.isfinite(reward)
    expected = BUMP.with_amplitude(amplitude).plane_integral() * 1e9
    assert info["removed_mm3"] == pytest.approx(expected, rel=0.01)
    assert amplitude < BUMP.amplitude
    env.close()


def test_direction_keeps_every_profile_on_the_same_model():
    # The kinematic model is shared: the same points, centre and direction move along v by each profile's depth.
    points = np.array([[0.3e-3, -0.2e-3, 0.0], [1.2e-3, 0.4e-3, -0.1e-3]])
    v = incident_vector([0.2, 0.1, 0.0])
    for beam in (BUMP, GAUSSIAN_TWIN, SuperGaussianBeam(1.4e-3, 0.6e-3, 2.0)):
        moved = beam.ablate(points, np.zeros(3), v)
        np.testing.assert_allclose(moved - points, np.outer(beam.depth(points, np.zeros(3), v), v), atol=1e-18)
