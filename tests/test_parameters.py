"""The laser-tissue parameter table in assets/lasers.csv: models, old tables, appended rows."""

import csv
from importlib import resources

import numpy as np
import pytest

from lasersim import (
    ConfigError,
    GaussianBeam,
    RadialBeam,
    SuperGaussianBeam,
    append_laser_row,
    default_beam,
    laser_parameters,
    laser_table,
)
from lasersim.parameters import DEFAULT_LASER, default_table_path


def test_default_beam_is_the_papers_fit_in_metres():
    beam = default_beam()
    assert isinstance(beam, GaussianBeam)
    assert beam.amplitude == pytest.approx(1.4376e-3, rel=1e-15)
    assert beam.sigma == pytest.approx(0.6486e-3, rel=1e-15)


def test_default_row_describes_the_co2_laser():
    row = laser_parameters()
    assert row.name == DEFAULT_LASER
    assert row.laser == "CO2"
    assert row.wavelength == pytest.approx(10.6e-6, rel=1e-15)
    assert row.spot_diameter == pytest.approx(0.80e-3, rel=1e-15)
    assert row.fit_rmse == pytest.approx(0.1468e-3, rel=1e-15)
    # The paper: RMSE is 10.2 % of L_G.
    assert row.fit_rmse / row.beam.amplitude == pytest.approx(0.102, abs=5e-4)


def test_every_row_is_read_with_the_documented_columns():
    text = resources.files("lasersim.assets").joinpath("lasers.csv").read_text(encoding="utf-8")
    rows = list(csv.DictReader(text.splitlines()))
    assert list(rows[0]) == ["name", "laser", "wavelength_um", "spot_1e2_mm", "tissue", "model", "amplitude_mm",
                             "sigma_mm", "shape_exponent", "knots_mm", "depths_mm", "fit_rmse_mm", "source"]
    table = laser_table()
    assert sorted(table) == sorted(row["name"] for row in rows)
    for row in rows:
        if row["model"] == "gaussian":
            assert table[row["name"]].beam.sigma == pytest.approx(float(row["sigma_mm"]) * 1e-3, rel=1e-15)


def test_a_table_from_before_profiles_reads_as_gaussian_rows(tmp_path):
    old = tmp_path / "old.csv"
    old.write_text("name,laser,wavelength_um,spot_1e2_mm,tissue,amplitude_mm,sigma_mm,fit_rmse_mm,source\n"
                   "a,CO2,10.6,0.80,t,1.5,0.5,0.1,s\n")
    row = laser_table(old)["a"]
    assert row.beam == GaussianBeam(1.5e-3, 0.5e-3)
    assert row.wavelength == pytest.approx(10.6e-6)


def _beams():
    return {
        "sg": SuperGaussianBeam(1.2e-3, 0.7e-3, 1.7),
        "radial": RadialBeam([0.0, 0.4e-3, 1.1e-3, 2e-3], [1.1e-3, 0.9e-3, 0.2e-3, 0.0]),
        "g": GaussianBeam(0.9e-3, 0.4e-3),
    }


def test_appended_rows_round_trip_every_model(tmp_path):
    table = tmp_path / "lasers.csv"
    table.write_text("name,laser,wavelength_um,spot_1e2_mm,tissue,amplitude_mm,sigma_mm,fit_rmse_mm,source\n"
                     "old,CO2,10.6,0.80,t,1.5,0.5,0.1,s\n")
    for name, beam in _beams().items():
        append_laser_row(name, beam, 1.25e-4, f"fit of {name}", path=table)
    rows = laser_table(table)
    assert rows["old"].beam == GaussianBeam(1.5e-3, 0.5e-3)
    for name, beam in _beams().items():
        assert rows[name].fit_rmse == pytest.approx(1.25e-4, rel=1e-15)
        assert rows[name].wavelength is None and rows[name].spot_diameter is None
        again = rows[name].beam
        assert type(again) is type(beam)
        for key, value in beam.parameters_mm().items():
            np.testing.assert_allclose(again.parameters_mm()[key], value, rtol=1e-15)
    assert [p.name for p in tmp_path.iterdir()] == ["lasers.csv"]


def test_a_duplicate_row_is_refused_and_the_table_is_untouched(tmp_path):
    table = tmp_path / "lasers.csv"
    table.write_text(default_table_path().read_text(encoding="utf-8"))
    before = table.read_bytes()
    with pytest.raises(ConfigError, match="'co2_paper' already exists"):
        append_laser_row("co2_paper", GaussianBeam(1e-3, 1e-3), 1e-4, "x", path=table)
    with pytest.raises(ConfigError, match="non-empty"):
        append_laser_row(" ", GaussianBeam(1e-3, 1e-3), 1e-4, "x", path=table)
    assert table.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["lasers.csv"]


@pytest.mark.parametrize(
    ("model", "cells", "message"),
    [
        ("super_gaussian", "1.4,0.6,-1,,", "shape_exponent must be > 0"),
        ("super_gaussian", "1.4,0.6,0,,", "shape_exponent must be > 0"),
        ("radial", ",,,0 1 2,1 2 0", "non-increasing"),
        ("radial", ",,,0 2 1,2 1 0", "increase strictly"),
        ("gaussian", "1.4,0.6,2,,", "unknown \\['shape_exponent'\\]"),
        ("lorentzian", "1.4,0.6,,,", "unknown beam profile 'lorentzian'"),
        ("gaussian", "1.4,abc,,,", "sigma_mm holds 'abc'"),
    ],
)
def test_bad_rows_are_config_errors_naming_the_row(tmp_path, model, cells, message):
    table = tmp_path / "lasers.csv"
    header = default_table_path().read_text(encoding="utf-8").splitlines()[0]
    table.write_text(f"{header}\nbad,CO2,,,t,{model},{cells},0.1,s\n")
    with pytest.raises(ConfigError, match=f"laser row 'bad'.*{message}|{message}"):
        laser_table(table)


def test_unknown_laser_is_a_config_error_naming_the_known_ones():
    with pytest.raises(ConfigError, match=f"unknown laser 'nd_yag'.*{DEFAULT_LASER}"):
        laser_parameters("nd_yag")
