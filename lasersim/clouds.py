r"""Cavity point clouds for fitting the beam: CSV reader and writer, synthetic Micro-CT-like clouds.

A cloud holds the measured points of one or more laser cavities, each point
tagged with the incidence angle of the pulse that made it. The ablation centre
is at the origin and the surface before the pulse is the plane z = 0 (DESIGN.md).

CSV format (one row per measured point, any number of angles and repeats)::

    theta_x,theta_y,theta_z,x,y,z
    15.0,0.0,0.0,0.12,-0.31,-1.05

angles in degrees (``v = Rx Ry Rz v0``, ``v0 = (0, 0, -1)``), points in
millimetres. :class:`CavityCloud` holds them in SI units (radians, metres).

Synthetic clouds (:func:`synthetic_cavity_clouds`) stand in for the paper's
Micro-CT data, which is not public. For each incidence angle and repeat, surface
points :math:`q` are drawn uniformly on the disc of radius
:math:`\rho = 3\sigma_G / |v_z|` of the plane z = 0 (it covers the crater's
elliptical footprint, :math:`s \le 3\sigma_G`, plus some flat surface around
it), carved by the beam, and displaced along the beam by the measurement noise:

.. math::

    P = q + v\,\big(d(s) + \eta\big), \qquad \eta \sim \mathcal N(0, \sigma_\eta^2)\ \text{i.i.d.}

The noise models the error of the segmented cavity surface along the beam. It
leaves :math:`s = \lVert P \times v\rVert` unchanged, so the fit is unbiased and
its residual RMS estimates :math:`\sigma_\eta`; the default :math:`\sigma_\eta` is
the paper's fit RMSE (0.1468 mm, table ``assets/lasers.csv``), which the fit
therefore reproduces.
"""

from __future__ import annotations

import csv
import math
import os
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lasersim.beam import GaussianBeam
from lasersim.errors import DataFormatError, EmptyInputError, NonFiniteError, ParameterError, ShapeError
from lasersim.output_folder import default_mode
from lasersim.parameters import laser_parameters
from lasersim.rotation import incident_vector
from lasersim.units import M_PER_MM
from lasersim.validation import as_array, as_points

COLUMNS = ("theta_x", "theta_y", "theta_z", "x", "y", "z")
"""CSV header: incidence angles (deg), then the measured point (mm)."""

DEFAULT_ANGLES_DEG = ((0.0, 0.0, 0.0), (15.0, 0.0, 0.0), (0.0, -30.0, 0.0), (30.0, 30.0, 0.0))
"""Synthetic incidence angles (deg): 0, 15, 30 and 41.4 deg off the normal, in different planes."""


@dataclass(frozen=True)
class CavityCloud:
    """Measured cavity points and the incidence angle of each, SI units.

    Attributes:
        angles: (N, 3) incidence angles theta of the pulse that made each point, radians.
        points: (N, 3) measured points, metres; ablation centre at the origin, surface z = 0.
    """

    angles: np.ndarray
    points: np.ndarray

    def __post_init__(self) -> None:
        points = as_points(self.points, "points")
        angles = as_points(self.angles, "angles")
        if len(angles) != len(points):
            raise ShapeError(f"angles and points differ in length: {len(angles)} vs {len(points)}")
        object.__setattr__(self, "angles", angles)
        object.__setattr__(self, "points", points)

    def __len__(self) -> int:
        return len(self.points)

    @classmethod
    def concatenate(cls, clouds: Sequence[CavityCloud]) -> CavityCloud:
        """Return one cloud holding the points of ``clouds`` in order."""
        if not clouds:
            raise EmptyInputError("no cavity clouds to concatenate")
        return cls(
            np.concatenate([cloud.angles for cloud in clouds]),
            np.concatenate([cloud.points for cloud in clouds]),
        )


def _parse_cell(text: str, path: Path, line: int, column: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise DataFormatError(f"{path}: line {line}, column {column!r}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise NonFiniteError(f"{path}: line {line}, column {column!r}: {text!r} is not finite")
    return value


def read_cavity_csv(path: str | os.PathLike) -> CavityCloud:
    """Read a cavity CSV (header ``theta_x,theta_y,theta_z,x,y,z``, deg and mm, any column order).

    Blank lines are skipped. Errors name the file, the line (1 = header) and the column.

    Raises:
        DataFormatError: unreadable file, missing, unknown or repeated columns, a row with
            the wrong number of cells, a non-numeric cell.
        NonFiniteError: a NaN or infinite cell.
        EmptyInputError: an empty file or no data rows.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFormatError(f"{path}: cannot read: {exc}") from None
    reader = csv.reader(text.splitlines())
    header = next((row for row in reader if any(cell.strip() for cell in row)), None)
    if header is None:
        raise EmptyInputError(f"{path}: empty file, expected header {','.join(COLUMNS)}")
    names = [cell.strip() for cell in header]
    missing = [name for name in COLUMNS if name not in names]
    unknown = [name for name in names if name not in COLUMNS]
    if missing or unknown or len(names) != len(COLUMNS):
        problems = [f"missing column(s) {', '.join(missing)}"] if missing else []
        problems += [f"unexpected column(s) {', '.join(map(repr, unknown))}"] if unknown else []
        problems += [] if problems else ["repeated column(s)"]
        raise DataFormatError(f"{path}: header {','.join(names)}: {'; '.join(problems)}; "
                              f"expected {','.join(COLUMNS)}")
    order = [names.index(name) for name in COLUMNS]
    rows = []
    for row in reader:
        if not any(cell.strip() for cell in row):
            continue
        if len(row) != len(COLUMNS):
            raise DataFormatError(
                f"{path}: line {reader.line_num}: {len(row)} cells, expected {len(COLUMNS)}"
            )
        rows.append([_parse_cell(row[i], path, reader.line_num, names[i]) for i in order])
    if not rows:
        raise EmptyInputError(f"{path}: no data rows")
    table = np.array(rows)
    return CavityCloud(np.radians(table[:, :3]), table[:, 3:] * M_PER_MM)


def write_cavity_csv(path: str | os.PathLike, cloud: CavityCloud) -> None:
    """Write ``cloud`` as a cavity CSV (deg, mm, 17 significant digits), whole or not at all.

    The file is written to a temporary name in the same folder, then renamed; it gets the
    permissions of an ordinary new file (0o666 less the umask).
    """
    path = Path(path)
    table = np.hstack((np.degrees(cloud.angles), cloud.points / M_PER_MM))
    handle = tempfile.NamedTemporaryFile(
        "w", dir=path.parent, prefix=f".{path.name}.", suffix=".tmp", delete=False, encoding="utf-8"
    )
    try:
        with handle:
            np.savetxt(handle, table, fmt="%.17g", delimiter=",", header=",".join(COLUMNS), comments="")
        os.chmod(handle.name, default_mode())  # NamedTemporaryFile makes it private
        os.replace(handle.name, path)
    except BaseException:
        os.unlink(handle.name)
        raise


def synthetic_cavity_clouds(
    beam: GaussianBeam | None = None,
    angles_deg: Sequence[Sequence[float]] = DEFAULT_ANGLES_DEG,
    repeats: int = 10,
    points_per_cloud: int = 500,
    noise: float | None = None,
    seed: int = 0,
) -> CavityCloud:
    """Return seeded Micro-CT-like cavities, ``len(angles_deg) * repeats`` clouds stacked in one.

    See the module docstring for the model. Deterministic for a given seed, bit for bit.

    Args:
        beam: the true beam; default the paper's fitted CO2 beam (L_G = 1.4376 mm,
            sigma_G = 0.6486 mm).
        angles_deg: incidence angles theta (deg), one row per angle; each must hit the
            surface at most 80 deg off the normal.
        repeats: clouds (pulses) per angle, >= 1.
        points_per_cloud: measured points per cloud, >= 1.
        noise: standard deviation of the measurement noise along the beam, metres, >= 0;
            default the paper's fit RMSE, 0.1468 mm.
        seed: seed of :func:`numpy.random.default_rng`.

    Raises:
        ParameterError: a count < 1, negative noise, or an angle more than 80 deg off the normal.
    """
    parameters = laser_parameters()
    beam = parameters.beam if beam is None else beam
    noise = parameters.fit_rmse if noise is None else float(noise)
    angles = np.radians(as_array(angles_deg, "angles_deg", (None, 3)))
    if len(angles) == 0 or repeats < 1 or points_per_cloud < 1:
        raise ParameterError(
            f"need at least one angle, repeat and point, got {len(angles)}, {repeats}, {points_per_cloud}"
        )
    if not (math.isfinite(noise) and noise >= 0.0):
        raise ParameterError(f"noise must be finite and >= 0, got {noise}")
    rng = np.random.default_rng(seed)
    n = repeats * points_per_cloud
    all_points = []
    for theta in angles:
        v = incident_vector(theta)
        if -v[2] < math.cos(math.radians(80.0)):
            raise ParameterError(f"angle {np.degrees(theta)} deg is more than 80 deg off the normal")
        radius = 3.0 * beam.sigma / -v[2] * np.sqrt(rng.random(n))
        azimuth = 2.0 * np.pi * rng.random(n)
        surface = np.column_stack((radius * np.cos(azimuth), radius * np.sin(azimuth), np.zeros(n)))
        all_points.append(beam.ablate(surface, np.zeros(3), v) + np.outer(noise * rng.standard_normal(n), v))
    return CavityCloud(np.repeat(angles, n, axis=0), np.concatenate(all_points))
