"""``lasersim experiment``: files, JSON keys, the paper's claims, atomic output, bad input."""

import json

import numpy as np
import pytest

from lasersim import ConfigError, ObstacleCost, incident_vector
from lasersim.cli import main
from lasersim.planners import experiment_test1, experiments
from lasersim.planners.protocol import LOW_COST, project_protocol

PLANNERS = {"proj_gd_selection", "proj_gd", "lbfgsb", "grid", "multistart"}


@pytest.fixture(scope="module")
def run_all(tmp_path_factory):
    out = tmp_path_factory.mktemp("experiments") / "out"
    summaries = experiments.run_experiments(list(experiments.TESTS), str(out), seed=0)
    return out, summaries


def test_cli_prints_one_json_object_per_test_and_writes_files(run_all, capsys, tmp_path):
    out, summaries = run_all
    for name, figures in {
        "test1": ["orientation_error_histogram", "orientation_error_vs_coupling", "trajectories_3d"],
        "test2": ["final_cost_histogram", "trajectories_3d"],
        "test3": ["cost_distribution", "cost_trend", "cavities_before_after"],
    }.items():
        document = json.loads((out / name / "results.json").read_text())
        assert document["test"] == name and document["protocol"]["eps_mm"] == pytest.approx(0.6)
        for figure in figures:
            assert (out / name / f"{figure}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in out.iterdir()) == ["test1", "test2", "test3"]
    assert main(["experiment", "test1", "--out", str(tmp_path / "cli"), "--json"]) == 0
    printed = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert len(printed) == 1
    assert {"orientation_error_deg_median", "orientation_error_deg_p95", "n_cases"} <= printed[0].keys()
    # deterministic under the seed: the CLI's test1 equals the fixture's, wall time aside
    again = json.loads((tmp_path / "cli" / "test1" / "results.json").read_text())
    first = json.loads((out / "test1" / "results.json").read_text())
    assert {k: v for k, v in again.items() if k != "wall_s"} == {k: v for k, v in first.items() if k != "wall_s"}


def test_summary_keys(run_all):
    _, summaries = run_all
    assert summaries["test1"]["n_cases"] == 54 * 49
    assert {"n_points", "fraction_final_cost_le_0p5mm", "final_cost_mm_median"} <= summaries["test2"].keys()
    test3 = summaries["test3"]
    assert test3["n_cases"] == 54
    for key in ("fraction_cost_reduced_or_zero", "fraction_within_5pct_of_grid_optimum", "final_cost_mm_mean",
                "iterations_median", "wall_ms_median"):
        assert set(test3[key]) == PLANNERS


@pytest.fixture(scope="module")
def protocol():
    return project_protocol(0)


def test_test1_horizontal_ablation_reproduces_the_numbers_before_the_paper_setup(run_all):
    ablation = run_all[1]["test1"]["ablation_horizontal"]
    assert "v_H only" in ablation["setup"]
    assert ablation["orientation_error_deg_median"] == pytest.approx(0.7326168723932379, rel=1e-9)
    assert ablation["orientation_error_deg_p95"] == pytest.approx(6.523592175920298, rel=1e-9)
    assert ablation["orientation_error_deg_max"] == pytest.approx(13.942739754262831, rel=1e-9)


def test_test1_paper_setup_is_primary_and_its_errors_grow_with_the_coupling(run_all, tmp_path):
    summary = run_all[1]["test1"]
    assert "v_R = v_H + v_G" in summary["setup"]
    assert summary["orientation_error_deg_median"] == pytest.approx(2.1320606931278823, rel=1e-9)
    assert summary["orientation_error_deg_p95"] > 3 * summary["ablation_horizontal"]["orientation_error_deg_p95"]
    document = json.loads((run_all[0] / "test1" / "results.json").read_text())
    paper = document["setups"]["paper"]
    medians = [row["orientation_error_deg_median"] for row in paper["orientation_error_deg_by_coupling"]]
    assert medians == sorted(medians) and medians[-1] > 10 * medians[0]
    assert sum(row["n_steps"] for row in paper["orientation_error_deg_by_coupling"]) == summary["n_steps"]
    # the linear prediction J_xy J_xy^T (u_H + u_z grad h) accounts for every step's direction
    assert paper["linear_prediction_residual_deg_max"] < 1.0


def _finite_difference_jacobian(protocol, point, theta, h=1e-7):
    """dQ/d(theta_x, theta_y) (3, 2) by central differences of the beam model."""
    def position(angles):
        return protocol.beam.ablate(point, protocol.center, incident_vector(angles))[0]
    columns = []
    for axis in range(2):
        step = np.zeros(3)
        step[axis] = h
        columns.append((position(theta + step) - position(theta - step)) / (2 * h))
    return np.column_stack(columns)


@pytest.mark.parametrize("setup", list(experiment_test1.SETUPS))
def test_test1_point_robot_climbs_the_steering_vector_of_its_setup(protocol, setup):
    point = np.array([[0.6e-3, -0.35e-3, 0.0]])
    reference = np.array([np.cos(1.3) * np.cos(2.0), np.cos(1.3) * np.sin(2.0), np.sin(1.3)])  # 74 deg up
    target = reference if setup == "paper" else np.array([reference[0], reference[1], 0.0])
    u = experiment_test1.steering(setup, reference)
    positions, slopes, predicted = experiment_test1.trajectory(protocol, point, u)
    theta = np.zeros(3)
    for step in range(experiment_test1.STEPS):  # the same ascent from finite-difference Jacobians
        jacobian = _finite_difference_jacobian(protocol, point, theta)
        ascent = np.append(jacobian.T @ target, 0.0)
        theta = theta + experiment_test1.STEP * ascent / np.linalg.norm(ascent)
        expected = protocol.beam.ablate(point, protocol.center, incident_vector(theta))[0]
        np.testing.assert_allclose(positions[step + 1], expected, rtol=0, atol=1e-10)
        # the reachable surface's slope solves J_xy^T grad h = J_z; the xy step follows J_xy J_xy^T (u_H + u_z grad h)
        slope = np.linalg.solve(jacobian[:2].T, jacobian[2])
        assert slopes[step] == pytest.approx(np.linalg.norm(slope), rel=1e-5, abs=1e-9)
        direction = jacobian[:2] @ jacobian[:2].T @ (target[:2] + target[2] * slope)
        np.testing.assert_allclose(predicted[step] / np.linalg.norm(predicted[step]),
                                   direction / np.linalg.norm(direction), atol=1e-6)
    # zero at the perpendicular pulse (r is perpendicular to v), the slope grows with the tilt; then the
    # vertical part of v_R steers the robot away from where v_H alone would: it is not inert
    assert slopes[0] == pytest.approx(0.0, abs=1e-9) and slopes[-1] > 0.2
    horizontal = jacobian[:2] @ jacobian[:2].T @ reference[:2]
    apart = np.degrees(np.arccos(direction @ horizontal / np.linalg.norm(direction) / np.linalg.norm(horizontal)))
    assert (apart > 10.0) == (setup == "paper")


def test_test1_unknown_setup_is_a_named_error():
    with pytest.raises(ConfigError, match="setup must be one of"):
        experiment_test1.steering("vertical", np.array([1.0, 0.0, 0.0]))


def test_test2_most_point_robots_end_at_low_cost(run_all):
    summary = run_all[1]["test2"]
    assert summary["n_points"] == 6 * 9 * 49
    assert summary["fraction_final_cost_le_0p5mm"] >= 0.95
    assert summary["fraction_final_cost_le_0p5mm"] > summary["fraction_initial_cost_le_0p5mm"]


def test_initial_low_cost_fractions_equal_an_independent_count(run_all, protocol):
    cost = ObstacleCost(protocol.eps)
    low = 0
    for b, field in enumerate(protocol.fields):
        for theta0 in protocol.initial_angles[b]:
            ablated = protocol.beam.ablate(protocol.points, protocol.center, incident_vector(theta0))
            low += int(np.sum(cost.value(field.value(ablated)) <= LOW_COST))
    fraction = low / protocol.initial_angles[..., 0].size / len(protocol.points)
    assert run_all[1]["test2"]["fraction_initial_cost_le_0p5mm"] == pytest.approx(fraction, abs=1e-15)
    assert run_all[1]["test3"]["initial_fraction_point_cost_le_0p5mm"] == pytest.approx(fraction, abs=1e-15)
    document = json.loads((run_all[0] / "test2" / "results.json").read_text())
    assert np.mean(document["fraction_initial_cost_le_0p5mm_per_boundary"]) == pytest.approx(fraction)


def test_test3_every_planner_reduces_the_cost_and_ours_beats_the_paper(run_all):
    test3 = run_all[1]["test3"]
    assert all(share == 1.0 for share in test3["fraction_cost_reduced_or_zero"].values())
    assert test3["fraction_within_5pct_of_grid_optimum"]["multistart"] >= 0.95
    assert test3["final_cost_mm_mean"]["multistart"] < test3["final_cost_mm_mean"]["proj_gd_selection"]
    assert test3["final_cost_mm_mean"]["grid"] <= test3["initial_cost_mm_mean"]


def test_bad_input_writes_nothing(tmp_path, capsys):
    existing = tmp_path / "file"
    existing.write_text("x")
    assert main(["experiment", "test1", "--out", str(existing)]) == 2
    assert "not a folder" in capsys.readouterr().err
    assert main(["experiment", "test1", "--out", str(tmp_path / "neg"), "--seed", "-1"]) == 2
    assert "seed" in capsys.readouterr().err
    assert main(["experiment", "test1", "--out", str(existing / "out")]) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_a_failing_test_leaves_the_output_folder_untouched(tmp_path, monkeypatch):
    out = tmp_path / "out"
    (out / "test3").mkdir(parents=True)
    (out / "test3" / "results.json").write_text("old")

    def quick(protocol):
        return {"test": "test1"}, {"test": "test1"}, {}

    def broken(protocol):
        raise RuntimeError("boom")

    monkeypatch.setitem(experiments.TESTS, "test1", quick)
    monkeypatch.setitem(experiments.TESTS, "test2", broken)
    with pytest.raises(RuntimeError, match="boom"):
        experiments.run_experiments(["test1", "test2"], str(out))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    assert sorted(p.name for p in out.iterdir()) == ["test3"] and (out / "test3" / "results.json").read_text() == "old"
