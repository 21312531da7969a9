"""``lasersim fit``: JSON and table output, CSV input, one-line errors with exit code 2."""

import json
import subprocess
import sys

import pytest

from lasersim import CavityCloud, SuperGaussianBeam, fit_beam, fit_profile, synthetic_cavity_clouds, write_cavity_csv
from lasersim.cli import main


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_synthetic_json_matches_the_library_fit(capsys):
    summary = _json(capsys, ["fit", "--synthetic", "--json"])
    fit = fit_beam(synthetic_cavity_clouds(seed=0))
    assert summary["amplitude_mm"] == pytest.approx(fit.amplitude * 1e3, rel=1e-12)
    assert summary["sigma_mm"] == pytest.approx(fit.sigma * 1e3, rel=1e-12)
    assert summary["rmse_mm"] == pytest.approx(fit.rmse * 1e3, rel=1e-12)
    assert (summary["n_points"], summary["n_angles"]) == (20000, 4)
    assert summary["rmse_mm"] == pytest.approx(0.1468, rel=0.10)
    assert len(summary["per_angle"]) == 4
    assert sum(row["n_points"] for row in summary["per_angle"]) == 20000
    assert sorted(tuple(row["theta_deg"]) for row in summary["per_angle"]) == [
        (0.0, -30.0, 0.0), (0.0, 0.0, 0.0), (15.0, 0.0, 0.0), (30.0, 30.0, 0.0)]
    other_seed = _json(capsys, ["fit", "--synthetic", "--json", "--seed", "1"])
    assert other_seed["amplitude_mm"] != summary["amplitude_mm"]


def test_csv_files_are_fitted_together(tmp_path, capsys):
    cloud = synthetic_cavity_clouds(repeats=2, points_per_cloud=200, seed=6)
    half = len(cloud) // 2
    first, second = tmp_path / "a.csv", tmp_path / "b.csv"
    write_cavity_csv(first, CavityCloud(cloud.angles[:half], cloud.points[:half]))
    write_cavity_csv(second, CavityCloud(cloud.angles[half:], cloud.points[half:]))
    summary = _json(capsys, ["fit", str(first), str(second), "--json"])
    fit = fit_beam(cloud)
    assert summary["amplitude_mm"] == pytest.approx(fit.amplitude * 1e3, rel=1e-9)
    assert summary["sigma_mm"] == pytest.approx(fit.sigma * 1e3, rel=1e-9)
    assert summary["n_points"] == len(cloud)
    assert str(first) in summary["source"]


def test_table_output(capsys):
    assert main(["fit", "--synthetic"]) == 0
    out = capsys.readouterr().out
    assert "20000 points, 4 incidence angles" in out
    assert "L_G" in out and "sigma_G" in out and "RMSE" in out
    assert "(30, 30, 0)" in out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["fit"], "no input"),
        (["fit", "--synthetic", "x.csv"], "not both"),
        (["fit", "{missing}"], "cannot read"),
        (["fit", "{bad}"], "line 3, column 'x'"),
        (["fit", "{flat}"], "zero depth"),
        (["fit", "--synthetic-profile", '{{"kind": "gaussian"}}'], "only goes with --synthetic"),
        (["fit", "--synthetic", "--synthetic-profile", "{{kind"], "--synthetic-profile is not valid JSON"),
        (["fit", "--synthetic", "--synthetic-profile", '{{"kind": "lorentz"}}'], "unknown beam profile 'lorentz'"),
        (["fit", "--synthetic", "--synthetic-profile", '{{"kind": "super_gaussian", "amplitude_mm": 1, '
          '"sigma_mm": 0.7, "shape_exponent": 0}}'], "shape_exponent must be > 0"),
    ],
)
def test_bad_input_gives_one_line_and_exit_code_2(tmp_path, capsys, argv, message):
    (tmp_path / "bad.csv").write_text("theta_x,theta_y,theta_z,x,y,z\n0,0,0,0,0,-1\n0,0,0,oops,0,-1\n")
    (tmp_path / "flat.csv").write_text("theta_x,theta_y,theta_z,x,y,z\n" + "0,0,0,0.1,0.2,0\n" * 5)
    names = {"missing": tmp_path / "missing.csv", "bad": tmp_path / "bad.csv", "flat": tmp_path / "flat.csv"}
    assert main([arg.format(**names) for arg in argv]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("lasersim fit: error: ")
    assert message in captured.err
    assert captured.err.count("\n") == 1


def test_console_script_exits_2_without_traceback(tmp_path):
    bad = tmp_path / "nan.csv"
    bad.write_text("theta_x,theta_y,theta_z,x,y,z\n0,0,0,nan,0,-1\n")
    result = subprocess.run([sys.executable, "-m", "lasersim.cli", "fit", str(bad)],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    assert result.stderr.strip() == f"lasersim fit: error: {bad}: line 2, column 'x': 'nan' is not finite"


def test_auto_json_has_the_model_keys_and_every_candidate(tmp_path, capsys):
    from lasersim import SuperGaussianBeam

    truth = SuperGaussianBeam(1.4e-3, 0.65e-3, 2.0)
    write_cavity_csv(tmp_path / "sg.csv", synthetic_cavity_clouds(truth, repeats=5, points_per_cloud=200, seed=1))
    summary = _json(capsys, ["fit", str(tmp_path / "sg.csv"), "--model", "auto", "--json"])
    assert summary["model"] == "super_gaussian"
    assert summary["shape_exponent"] == pytest.approx(2.0, rel=0.05)
    for key in ("amplitude_mm", "sigma_mm", "rmse_mm", "n_points", "n_angles", "heldout_rmse_mm", "standard_errors"):
        assert key in summary
    assert [c["model"] for c in summary["candidates"]] == ["gaussian", "super_gaussian", "radial"]
    for candidate in summary["candidates"]:
        assert set(candidate) >= {"rmse_mm", "heldout_rmse_mm", "n_parameters", "bic", "parameters"}
    assert [c["n_parameters"] for c in summary["candidates"]] == [2, 3, 12]
    assert summary["amplitude_mm"] == summary["parameters"]["amplitude_mm"]


def test_ply_and_npz_inputs(tmp_path, capsys):
    import numpy as np

    cloud = synthetic_cavity_clouds(repeats=2, points_per_cloud=200, seed=6)
    table = np.column_stack((np.degrees(cloud.angles), cloud.points * 1e3, cloud.pulses))
    np.savez(tmp_path / "c.npz", cloud=table)
    write_cavity_csv(tmp_path / "c.csv", cloud)
    from_npz = _json(capsys, ["fit", str(tmp_path / "c.npz"), "--json"])
    from_csv = _json(capsys, ["fit", str(tmp_path / "c.csv"), "--json"])
    assert from_npz["amplitude_mm"] == pytest.approx(from_csv["amplitude_mm"], rel=1e-12)


def test_save_row_appends_the_fitted_profile_once(tmp_path, capsys):
    from lasersim.parameters import default_table_path, laser_table

    table = tmp_path / "lasers.csv"
    table.write_text(default_table_path().read_text(encoding="utf-8"))
    summary = _json(capsys, ["fit", "--synthetic", "--model", "super_gaussian", "--save-row", "mine",
                             "--table", str(table), "--json"])
    row = laser_table(table)["mine"]
    assert row.beam.parameters_mm()["shape_exponent"] == pytest.approx(summary["shape_exponent"], rel=1e-15)
    assert row.fit_rmse * 1e3 == pytest.approx(summary["rmse_mm"], rel=1e-15)
    before = table.read_bytes()
    assert main(["fit", "--synthetic", "--save-row", "mine", "--table", str(table)]) == 2
    assert "'mine' already exists" in capsys.readouterr().err
    assert table.read_bytes() == before


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["fit", "--synthetic", "--model", "lorentz"], "unknown model 'lorentz'"),
        (["fit", "--synthetic", "--table", "t.csv"], "--table only goes with --save-row"),
        (["fit", "{ply}"], "theta_z missing"),
    ],
)
def test_bad_model_table_or_ply_gives_one_line_and_exit_code_2(tmp_path, capsys, argv, message):
    import numpy as np
    from plyfile import PlyData, PlyElement

    vertex = np.zeros(3, dtype=[(name, "f8") for name in ("theta_x", "theta_y", "x", "y", "z")])
    PlyData([PlyElement.describe(vertex, "vertex")]).write(str(tmp_path / "c.ply"))
    assert main([arg.format(ply=tmp_path / "c.ply") for arg in argv]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1 and message in captured.err


@pytest.mark.parametrize("scale", [1e160, 1e300])
def test_huge_coordinates_leave_stdout_empty_under_json(tmp_path, scale):
    import numpy as np

    cloud = synthetic_cavity_clouds(repeats=1, points_per_cloud=100, seed=0)
    path = tmp_path / "huge.csv"
    table = np.column_stack((np.degrees(cloud.angles), cloud.points * 1e3 * scale))
    np.savetxt(path, table, fmt="%.17g", delimiter=",", header="theta_x,theta_y,theta_z,x,y,z", comments="")
    result = subprocess.run([sys.executable, "-m", "lasersim.cli", "fit", str(path), "--json"],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert result.stdout == ""
    assert "outside the physical range" in result.stderr and result.stderr.count("\n") == 1


def test_synthetic_clouds_of_a_given_profile_are_the_librarys_and_refit_to_it(capsys):
    spec = {"kind": "super_gaussian", "amplitude_mm": 1.4, "sigma_mm": 0.7, "shape_exponent": 1.8}
    summary = _json(capsys, ["fit", "--synthetic", "--synthetic-profile", json.dumps(spec), "--seed", "3",
                             "--model", "super_gaussian", "--json"])
    truth = SuperGaussianBeam(1.4e-3, 0.7e-3, 1.8)
    fit = fit_profile(synthetic_cavity_clouds(truth, seed=3), "super_gaussian")
    assert summary["parameters"] == fit.beam.parameters_mm()
    assert summary["shape_exponent"] == pytest.approx(1.8, rel=0.02)
    assert summary["source"].startswith("ours, synthetic clouds of") and json.dumps(spec) in summary["source"]
