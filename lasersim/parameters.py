"""Laser-tissue parameter table (``assets/lasers.csv``), one row per laser and tissue.

Columns: ``name, laser, wavelength_um, spot_1e2_mm, tissue, model, fit_rmse_mm, source``
and the profiles' parameter columns (``amplitude_mm, sigma_mm, shape_exponent, knots_mm,
depths_mm``). ``model`` names the crater profile (:data:`~lasersim.profiles.PROFILES`);
a row fills the parameter columns of its model (:meth:`BeamProfile.parameters_mm`'s keys;
a list is space-separated numbers) and leaves the others empty. Every column that is not
one of the descriptive ones is a parameter column, so a new profile's parameters are new
columns. A table without ``model`` (the format before profiles) reads as Gaussian rows.
``wavelength_um`` and ``spot_1e2_mm`` may be empty (unknown, e.g. a fitted row). Values are
stored in the paper's millimetres and converted to metres here, once. Add a laser or
tissue by adding a row, or with ``lasersim fit --save-row NAME`` (:func:`append_laser_row`).
"""

from __future__ import annotations

import csv
import io
import os
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from lasersim.beam_profile import BeamProfile
from lasersim.errors import ConfigError, LasersimError
from lasersim.output_folder import staged_file
from lasersim.profiles import make_profile, profile_name
from lasersim.units import M_PER_MM, MM_PER_M

DEFAULT_LASER = "co2_paper"
DESCRIPTIVE_COLUMNS = ("name", "laser", "wavelength_um", "spot_1e2_mm", "tissue", "model", "fit_rmse_mm", "source")
"""The columns that describe a row; every other column is a profile parameter."""


@dataclass(frozen=True)
class LaserParameters:
    """One row of the table, in SI units (metres); ``wavelength`` and ``spot_diameter`` may be None."""

    name: str
    laser: str
    wavelength: float | None
    spot_diameter: float | None
    tissue: str
    beam: BeamProfile
    fit_rmse: float
    source: str


def default_table_path() -> Path:
    """Return the path of the packaged ``assets/lasers.csv``."""
    return Path(str(resources.files("lasersim.assets").joinpath("lasers.csv")))


def _number(text: str, row: str, column: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ConfigError(f"laser row {row!r}: column {column} holds {text!r}, not a number") from None


def _cell(text: str, row: str, column: str) -> float | list[float]:
    """Parse a parameter cell: one number, or space-separated numbers (a list)."""
    values = [_number(part, row, column) for part in text.split()]
    return values if len(values) > 1 else values[0]


def _row(cells: dict[str, str]) -> LaserParameters:
    name = cells["name"]
    model = (cells.get("model") or "gaussian").strip()
    parameters = {
        column: _cell(text, name, column)
        for column, text in cells.items()
        if column not in DESCRIPTIVE_COLUMNS and text and text.strip()
    }
    try:
        beam = make_profile(model, parameters)
    except LasersimError as exc:
        raise ConfigError(f"laser row {name!r} (model {model}): {exc}") from None
    optional = {
        key: _number(cells[column], name, column) * scale if cells.get(column, "").strip() else None
        for key, column, scale in (("wavelength", "wavelength_um", 1e-6), ("spot_diameter", "spot_1e2_mm", M_PER_MM))
    }
    return LaserParameters(
        name=name,
        laser=cells["laser"],
        tissue=cells["tissue"],
        beam=beam,
        fit_rmse=_number(cells["fit_rmse_mm"], name, "fit_rmse_mm") * M_PER_MM,
        source=cells["source"],
        **optional,
    )


def laser_table(path: str | os.PathLike | None = None) -> dict[str, LaserParameters]:
    """Return every row of the table at ``path`` (default: the packaged one) keyed by ``name``.

    Raises:
        ConfigError: an unreadable table, a non-numeric cell or a row whose profile parameters are invalid.
    """
    path = default_table_path() if path is None else Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read the laser table {path}: {exc}") from None
    return {row["name"]: _row(row) for row in csv.DictReader(text.splitlines())}


def laser_parameters(name: str = DEFAULT_LASER) -> LaserParameters:
    """Return the row ``name`` of the packaged parameter table."""
    table = laser_table()
    if name not in table:
        raise ConfigError(f"unknown laser {name!r}; known: {', '.join(sorted(table))}")
    return table[name]


def default_beam() -> BeamProfile:
    """Return the paper's fitted CO2 beam: Gaussian, L_G = 1.4376 mm, sigma_G = 0.6486 mm."""
    return laser_parameters().beam


def _format(value: float | list[float]) -> str:
    return " ".join(repr(float(x)) for x in value) if isinstance(value, list) else repr(float(value))


def append_laser_row(
    name: str,
    beam: BeamProfile,
    fit_rmse: float,
    source: str,
    *,
    laser: str = "fitted",
    tissue: str = "",
    path: str | os.PathLike | None = None,
) -> None:
    """Append a row for ``beam`` (fit RMSE ``fit_rmse``, m) to the table at ``path``, whole or not at all.

    The new table is written to a temporary file in the same folder, read back, then renamed
    over the old one. New parameter columns are added (empty in the old rows).

    Raises:
        ConfigError: a duplicate or empty name, or an unreadable or unwritable table.
    """
    path = default_table_path() if path is None else Path(path)
    if not name or not name.strip() or name != name.strip():
        raise ConfigError(f"laser row name must be non-empty without surrounding spaces, got {name!r}")
    table = laser_table(path)
    if name in table:
        raise ConfigError(f"laser row {name!r} already exists in {path}; choose another name")
    rows = list(csv.DictReader(path.read_text(encoding="utf-8").splitlines()))
    header = list(rows[0]) if rows else list(DESCRIPTIVE_COLUMNS)
    new = {"name": name, "laser": laser, "tissue": tissue, "model": profile_name(beam),
           "fit_rmse_mm": repr(fit_rmse * MM_PER_M), "source": source}
    new.update({key: _format(value) for key, value in beam.parameters_mm().items()})
    header += [column for column in new if column not in header]
    for row in rows:
        row.setdefault("model", "gaussian")  # a table from before profiles: Gaussian rows
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=header, restval="", lineterminator="\n")
    writer.writeheader()
    writer.writerows([*rows, new])
    try:
        with staged_file(path, mode=path.stat().st_mode & 0o777, check=laser_table) as handle:  # must read back
            handle.write(buffer.getvalue())
    except OSError as exc:
        raise ConfigError(f"cannot write the laser table {path}: {exc.strerror}") from None
