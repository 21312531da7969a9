"""The laser-tissue parameter table in assets/lasers.csv."""

import csv
from importlib import resources

import pytest

from lasersim import ConfigError, GaussianBeam, default_beam, laser_parameters, laser_table
from lasersim.parameters import DEFAULT_LASER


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
    assert list(rows[0]) == ["name", "laser", "wavelength_um", "spot_1e2_mm", "tissue", "amplitude_mm",
                             "sigma_mm", "fit_rmse_mm", "source"]
    table = laser_table()
    assert sorted(table) == sorted(row["name"] for row in rows)
    for row in rows:
        assert table[row["name"]].beam.sigma == pytest.approx(float(row["sigma_mm"]) * 1e-3, rel=1e-15)


def test_unknown_laser_is_a_config_error_naming_the_known_ones():
    with pytest.raises(ConfigError, match=f"unknown laser 'nd_yag'.*{DEFAULT_LASER}"):
        laser_parameters("nd_yag")
