"""Laser-tissue parameter table (``assets/lasers.csv``), one row per laser and tissue.

Columns: ``name, laser, wavelength_um, spot_1e2_mm, tissue, amplitude_mm, sigma_mm,
fit_rmse_mm, source``. Values are stored in the paper's millimetres and converted
to metres here, once. Add a laser or tissue by adding a row.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from importlib import resources

from lasersim.beam import GaussianBeam
from lasersim.errors import ConfigError
from lasersim.units import M_PER_MM

DEFAULT_LASER = "co2_paper"


@dataclass(frozen=True)
class LaserParameters:
    """One row of the table, in SI units (metres)."""

    name: str
    laser: str
    wavelength: float
    spot_diameter: float
    tissue: str
    beam: GaussianBeam
    fit_rmse: float
    source: str


def laser_table() -> dict[str, LaserParameters]:
    """Return every row of ``assets/lasers.csv`` keyed by ``name``."""
    text = resources.files("lasersim.assets").joinpath("lasers.csv").read_text(encoding="utf-8")
    return {
        row["name"]: LaserParameters(
            name=row["name"],
            laser=row["laser"],
            wavelength=float(row["wavelength_um"]) * 1e-6,
            spot_diameter=float(row["spot_1e2_mm"]) * M_PER_MM,
            tissue=row["tissue"],
            beam=GaussianBeam(float(row["amplitude_mm"]) * M_PER_MM, float(row["sigma_mm"]) * M_PER_MM),
            fit_rmse=float(row["fit_rmse_mm"]) * M_PER_MM,
            source=row["source"],
        )
        for row in csv.DictReader(text.splitlines())
    }


def laser_parameters(name: str = DEFAULT_LASER) -> LaserParameters:
    """Return the row ``name`` of the parameter table."""
    table = laser_table()
    if name not in table:
        raise ConfigError(f"unknown laser {name!r}; known: {', '.join(sorted(table))}")
    return table[name]


def default_beam() -> GaussianBeam:
    """Return the paper's fitted CO2 beam: L_G = 1.4376 mm, sigma_G = 0.6486 mm."""
    return laser_parameters().beam
