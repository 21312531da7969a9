"""``lasersim experiment``: files, JSON keys, the paper's claims, atomic output, bad input."""

import json

import pytest

from lasersim.cli import main
from lasersim.planners import experiments

PLANNERS = {"proj_gd_selection", "proj_gd", "lbfgsb", "grid", "multistart"}


@pytest.fixture(scope="module")
def run_all(tmp_path_factory):
    out = tmp_path_factory.mktemp("experiments") / "out"
    summaries = experiments.run_experiments(list(experiments.TESTS), str(out), seed=0)
    return out, summaries


def test_cli_prints_one_json_object_per_test_and_writes_files(run_all, capsys, tmp_path):
    out, summaries = run_all
    for name, figures in {
        "test1": ["orientation_error_histogram", "trajectories_3d"],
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


def test_test1_point_robots_follow_the_reference_vectors(run_all):
    assert run_all[1]["test1"]["orientation_error_deg_median"] < 2.0


def test_test2_most_point_robots_end_at_low_cost(run_all):
    summary = run_all[1]["test2"]
    assert summary["n_points"] == 6 * 9 * 49
    assert summary["fraction_final_cost_le_0p5mm"] >= 0.95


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
