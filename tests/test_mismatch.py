"""Tests of lasersim.envs.mismatch: the true profiles, the true-cost policy, the experiment command and its row."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import quad

from lasersim.cli import main
from lasersim.clouds import synthetic_cavity_clouds
from lasersim.envs.episode import run_episode
from lasersim.envs.mismatch import RUN_KEYS, RUNS, TRUE_LASER, TrueCostPolicy, equal_volume_super_gaussian
from lasersim.envs.surgery import LaserSurgery
from lasersim.fitting import fit_profile
from lasersim.parameters import laser_parameters
from lasersim.super_gaussian import SuperGaussianBeam

SHORT = {"raster_size": [0.0012, 0.0], "raster_spacing": 0.0012, "raster_center": [-0.0025, 0.0]}  # 2, by the margin


@pytest.mark.parametrize("p", [0.7, 1.5, 2.0])
def test_equal_volume_super_gaussians_keep_the_peak_and_the_pulse_volume(p):
    nominal = laser_parameters("co2_paper").beam
    beam = equal_volume_super_gaussian(nominal, p)
    assert beam.amplitude == nominal.amplitude and beam.shape_exponent == p
    # V = 2 pi int_0^inf d(s) s ds, by quadrature of the profile itself.
    volume = 2 * math.pi * quad(lambda s: float(beam.radial_depth(np.array([s * s]))[0]) * s, 0, 0.01,
                                points=[1e-3], limit=200)[0]
    assert volume == pytest.approx(nominal.plane_integral(), rel=1e-7)


def test_the_true_cost_policy_books_the_true_profiles_cost_and_passes_commands_on():
    surgery = LaserSurgery({**SHORT, "tissue_profile": TRUE_LASER}, arm="kinematic")
    wrapper = TrueCostPolicy("planner", surgery)
    result = run_episode(surgery, wrapper)
    assert len(wrapper.costs) == len(result.records) and wrapper.name == "planner"
    assert [r.planned_theta.tolist() for r in result.records] == [
        r.planned_theta.tolist() for r in run_episode(surgery, "planner").records]
    surgery.use_profiles(beam=surgery.tissue_beam)  # planned on the true profile: the two costs agree
    result = run_episode(surgery, wrapper)
    assert wrapper.costs == [r.contour_cost_m for r in result.records]


def test_the_fitted_row_is_what_its_source_command_makes():
    row = laser_parameters(TRUE_LASER)
    spec = json.loads(row.source[row.source.index("{"):row.source.index("}") + 1])
    truth = SuperGaussianBeam(spec["amplitude_mm"] * 1e-3, spec["sigma_mm"] * 1e-3, spec["shape_exponent"])
    # auto keeps the super-Gaussian's full-data fit (auto's choice on such clouds is test_fitting's)
    fit = fit_profile(synthetic_cavity_clouds(truth, seed=0), "super_gaussian")
    assert row.source.startswith("lasersim fit --model auto: ours, synthetic")
    assert fit.beam.parameters_mm() == pytest.approx(row.beam.parameters_mm(), rel=1e-9)
    assert 1.5 <= row.beam.shape_exponent <= 2.0
    assert row.beam.plane_integral() == pytest.approx(laser_parameters("co2_paper").beam.plane_integral(), rel=0.01)


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("mismatch")
    config = folder / "short.json"
    config.write_text(json.dumps(SHORT))
    out = folder / "out"
    return out, ["experiment", "mismatch", "--config", str(config), "--out", str(out), "--json"]


def test_the_mismatch_command_writes_its_files_and_consistent_volumes(short_run, capsys):
    out, argv = short_run
    assert main(argv) == 0
    printed = json.loads(capsys.readouterr().out)
    document = json.loads((out / "metrics.json").read_text())
    assert sorted(path.name for path in out.iterdir()) == ["metrics.json", "mismatch.png"]
    assert printed == {key: value for key, value in document.items() if key != "config"}
    assert document["config"]["raster_size"] == SHORT["raster_size"]
    assert document["nominal"]["source"] == "co2_paper" and document["true"]["source"] == TRUE_LASER
    exponents = [case["shape_exponent"] for case in document["sensitivity"]]
    assert exponents[0] == 1.0 and exponents == sorted(exponents) and {1.5, 2.0} <= set(exponents)
    fitted = next(case for case in document["sensitivity"] if case["true"]["source"] == TRUE_LASER)
    for case in document["sensitivity"]:
        for name in RUNS:
            run = case[name]
            assert set(run) == set(RUN_KEYS) and run["n_pulses"] == 2
            assert run["removed_mm3"] == pytest.approx(run["removed_target_mm3"] + run["overcut_mm3"], rel=1e-12)
        assert case["planner_true"]["contour_cost_mm_mean"] == case["planner_true"]["nominal_contour_cost_mm_mean"]
        if case["shape_exponent"] != 1.0:  # the Gaussian's prediction is not the true cost
            nominal = case["planner_nominal"]
            assert nominal["contour_cost_mm_mean"] != nominal["nominal_contour_cost_mm_mean"]
    no_mismatch = document["sensitivity"][0]
    assert no_mismatch["planner_nominal"] == no_mismatch["planner_true"]
    assert all(document[name] == fitted[name] for name in RUNS)


def test_bad_input_leaves_no_folder_and_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"raster_spacin": 0.001}))
    out = tmp_path / "out"
    assert main(["experiment", "mismatch", "--config", str(bad), "--out", str(out)]) == 2
    assert "unknown episode config key" in capsys.readouterr().err and not out.exists()
    assert main(["experiment", "test1", "--config", str(bad), "--out", str(out)]) == 2
    assert "--config only goes with mismatch" in capsys.readouterr().err and not out.exists()
    assert main(["experiment", "mismatch", "--out", str(bad)]) == 2  # checked before the runs
    assert "not a folder" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == [bad]
