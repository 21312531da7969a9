r"""Cavity point clouds for fitting the beam: CSV, PLY and NPY/NPZ readers, CSV writer, synthetic clouds.

A cloud holds the measured points of one or more laser cavities, each point
tagged with the incidence angle of the pulse that made it. The ablation centre
is at the origin and the surface before the pulse is the plane z = 0 (DESIGN.md).

CSV format (one row per measured point, any number of angles and repeats)::

    theta_x,theta_y,theta_z,x,y,z
    15.0,0.0,0.0,0.12,-0.31,-1.05

angles in degrees (``v = Rx Ry Rz v0``, ``v0 = (0, 0, -1)``), points in
millimetres. An optional ``pulse`` column (an integer per row) says which pulse made each
point; without it, the points of one incidence angle in one file count as one pulse.
:class:`CavityCloud` holds them in SI units (radians, metres). The same table can come as
a PLY file (vertex properties ``x, y, z`` in mm, ``theta_x, theta_y, theta_z`` in degrees,
optional ``pulse``; read with ``plyfile``) or an NPY/NPZ array (M, 6) in the CSV's column
order, (M, 7) with the pulse last (an NPZ holds one array, or one named ``cloud``).
Every reader checks the same: finite numbers, coordinates within
:data:`COORDINATE_LIMIT_MM` of the ablation centre and angles within
:data:`ANGLE_LIMIT_DEG` (a cavity is millimetres across: anything beyond is a unit or
export error, and would overflow the fit), integer pulse ids.

Synthetic clouds (:func:`synthetic_cavity_clouds`) stand in for the paper's
Micro-CT data, which is not public. For each incidence angle and repeat, surface
points :math:`q` are drawn uniformly on the disc of radius
:math:`\rho = s_{1\%} / |v_z|` of the plane z = 0, with :math:`s_{1\%}` the
profile's radius where the cut falls to :math:`e^{-4.5}` = 1.1 % of its peak
(:math:`3\sigma_G` for the Gaussian: the disc covers the crater's elliptical
footprint plus some flat surface around it), carved by the profile, and displaced along the beam by the measurement noise:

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
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lasersim.beam_profile import BeamProfile
from lasersim.errors import DataFormatError, EmptyInputError, NonFiniteError, ParameterError, ShapeError
from lasersim.output_folder import staged_file
from lasersim.parameters import laser_parameters
from lasersim.rotation import incident_vector
from lasersim.units import M_PER_MM
from lasersim.validation import as_array, as_points

COLUMNS = ("theta_x", "theta_y", "theta_z", "x", "y", "z")
"""CSV header: incidence angles (deg), then the measured point (mm)."""
PULSE_COLUMN = "pulse"
"""Optional column: the pulse (an integer id) that made each point."""
COORDINATE_LIMIT_MM = 1000.0
"""Largest accepted |x|, |y|, |z| of a measured point, mm (1 m)."""
ANGLE_LIMIT_DEG = 360.0
"""Largest accepted |theta| of an incidence angle, deg."""
SYNTHETIC_DEPTH_FRACTION = math.exp(-4.5)
"""Depth, as a fraction of the peak, at the rim of the synthetic sampling disc (3 sigma for the Gaussian)."""

DEFAULT_ANGLES_DEG = ((0.0, 0.0, 0.0), (15.0, 0.0, 0.0), (0.0, -30.0, 0.0), (30.0, 30.0, 0.0))
"""Synthetic incidence angles (deg): 0, 15, 30 and 41.4 deg off the normal, in different planes."""


@dataclass(frozen=True)
class CavityCloud:
    """Measured cavity points, the incidence angle of each and the pulse that made it, SI units.

    Attributes:
        angles: (N, 3) incidence angles theta of the pulse that made each point, radians.
        points: (N, 3) measured points, metres; ablation centre at the origin, surface z = 0.
        pulses: (N,) integer pulse id of each point; default (None): one pulse per distinct angle.
    """

    angles: np.ndarray
    points: np.ndarray
    pulses: np.ndarray | None = None

    def __post_init__(self) -> None:
        points = as_points(self.points, "points")
        angles = as_points(self.angles, "angles")
        if len(angles) != len(points):
            raise ShapeError(f"angles and points differ in length: {len(angles)} vs {len(points)}")
        if self.pulses is None:
            pulses = np.unique(angles, axis=0, return_inverse=True)[1].reshape(-1)
        else:
            pulses = as_array(self.pulses, "pulses", (len(points),))
            if not (pulses == np.round(pulses)).all():
                raise ShapeError("pulses must be integer ids")
        object.__setattr__(self, "angles", angles)
        object.__setattr__(self, "points", points)
        object.__setattr__(self, "pulses", np.asarray(pulses, dtype=np.int64))

    def __len__(self) -> int:
        return len(self.points)

    @classmethod
    def concatenate(cls, clouds: Sequence[CavityCloud]) -> CavityCloud:
        """Return one cloud holding the points of ``clouds`` in order (pulse ids kept distinct per cloud)."""
        if not clouds:
            raise EmptyInputError("no cavity clouds to concatenate")
        offsets = np.cumsum([0] + [int(cloud.pulses.max()) + 1 for cloud in clouds[:-1]])
        return cls(
            np.concatenate([cloud.angles for cloud in clouds]),
            np.concatenate([cloud.points for cloud in clouds]),
            np.concatenate([cloud.pulses + offset for cloud, offset in zip(clouds, offsets)]),
        )


def _parse_cell(text: str, path: Path, line: int, column: str) -> float:
    try:
        value = float(text)
    except ValueError:
        shown = text if len(text) <= 40 else f"{text[:40]}... ({len(text)} characters)"
        raise DataFormatError(f"{path}: line {line}, column {column!r}: {shown!r} is not a number") from None
    if not math.isfinite(value):
        raise NonFiniteError(f"{path}: line {line}, column {column!r}: {text[:40]!r} is not finite")
    return value


def _cloud_from_table(table: np.ndarray, source: Path, where) -> CavityCloud:
    """Check a (M, 6 or 7) table in the CSV's column order (deg, mm[, pulse]) and return it in SI units.

    ``where(i)`` names row i in messages (a line or row number).

    Raises:
        NonFiniteError: a NaN or infinite value.
        DataFormatError: a coordinate or angle outside the physical range, a non-integer pulse id.
    """
    if not np.isfinite(table).all():
        row, column = np.argwhere(~np.isfinite(table))[0]
        raise NonFiniteError(f"{source}: {where(row)}, column {(*COLUMNS, PULSE_COLUMN)[column]!r}: not finite")
    for columns, limit, unit in ((slice(0, 3), ANGLE_LIMIT_DEG, "deg"), (slice(3, 6), COORDINATE_LIMIT_MM, "mm")):
        outside = np.abs(table[:, columns]) > limit
        if outside.any():
            row, column = np.argwhere(outside)[0]
            name = COLUMNS[columns][column]
            raise DataFormatError(
                f"{source}: {where(row)}, column {name!r}: {table[row, columns][column]:.6g} {unit} is outside "
                f"the physical range +-{limit:g} {unit} (a cavity is millimetres across: check the units)"
            )
    pulses = None
    if table.shape[1] == len(COLUMNS) + 1:
        pulses = table[:, -1]
        bad = (pulses != np.round(pulses)) | (np.abs(pulses) > 2**53)
        if bad.any():
            row = int(np.argmax(bad))
            raise DataFormatError(f"{source}: {where(row)}, column {PULSE_COLUMN!r}: {pulses[row]:g} is not an integer id")
        pulses = np.unique(pulses, return_inverse=True)[1].reshape(-1)
    return CavityCloud(np.radians(table[:, :3]), table[:, 3:6] * M_PER_MM, pulses)


def read_cavity_csv(path: str | os.PathLike) -> CavityCloud:
    """Read a cavity CSV (header ``theta_x,theta_y,theta_z,x,y,z[,pulse]``, deg and mm, any column order).

    Blank lines are skipped. Errors name the file, the line (1 = header) and the column.
    Without a ``pulse`` column, the points of each incidence angle form one pulse.

    Raises:
        DataFormatError: unreadable file, missing, unknown or repeated columns, a row with
            the wrong number of cells, a non-numeric or over-long cell, a coordinate or angle
            outside the physical range (:data:`COORDINATE_LIMIT_MM`, :data:`ANGLE_LIMIT_DEG`).
        NonFiniteError: a NaN or infinite cell.
        EmptyInputError: an empty file or no data rows.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFormatError(f"{path}: cannot read: {exc}") from None
    reader = csv.reader(text.splitlines())
    try:
        header = next((row for row in reader if any(cell.strip() for cell in row)), None)
        if header is None:
            raise EmptyInputError(f"{path}: empty file, expected header {','.join(COLUMNS)}")
        names = [cell.strip() for cell in header]
        wanted = (*COLUMNS, PULSE_COLUMN) if PULSE_COLUMN in names else COLUMNS
        missing = [name for name in COLUMNS if name not in names]
        unknown = [name for name in names if name not in wanted]
        if missing or unknown or len(names) != len(wanted):
            problems = [f"missing column(s) {', '.join(missing)}"] if missing else []
            problems += [f"unexpected column(s) {', '.join(map(repr, unknown))}"] if unknown else []
            problems += [] if problems else ["repeated column(s)"]
            raise DataFormatError(f"{path}: header {','.join(names)}: {'; '.join(problems)}; "
                                  f"expected {','.join(COLUMNS)}[,{PULSE_COLUMN}]")
        order = [names.index(name) for name in wanted]
        rows, lines = [], []
        for row in reader:
            if not any(cell.strip() for cell in row):
                continue
            if len(row) != len(wanted):
                raise DataFormatError(f"{path}: line {reader.line_num}: {len(row)} cells, expected {len(wanted)}")
            rows.append([_parse_cell(row[i], path, reader.line_num, names[i]) for i in order])
            lines.append(reader.line_num)
    except csv.Error as exc:
        raise DataFormatError(f"{path}: line {reader.line_num}: not a valid CSV row: {exc}") from None
    if not rows:
        raise EmptyInputError(f"{path}: no data rows")
    return _cloud_from_table(np.array(rows), path, lambda i: f"line {lines[i]}")


def read_cavity_ply(path: str | os.PathLike) -> CavityCloud:
    """Read a PLY cloud: vertex properties ``x, y, z`` (mm) and ``theta_x, theta_y, theta_z`` (deg), optional ``pulse``.

    Raises:
        DataFormatError: unreadable or malformed file, no ``vertex`` element, a missing
            property, a coordinate or angle outside the physical range.
        NonFiniteError: a NaN or infinite value.
        EmptyInputError: no vertices.
    """
    from plyfile import PlyData  # lazily: only PLY input needs it

    path = Path(path)
    try:
        data = PlyData.read(str(path))
    except Exception as exc:  # plyfile raises PlyParseError, ValueError, OSError, struct.error ...
        raise DataFormatError(f"{path}: cannot read as PLY: {exc}") from None
    if "vertex" not in data:
        raise DataFormatError(f"{path}: no 'vertex' element; expected vertex properties {','.join(COLUMNS)}")
    vertex = data["vertex"]
    present = [prop.name for prop in vertex.properties]
    missing = [name for name in COLUMNS if name not in present]
    if missing:
        raise DataFormatError(f"{path}: vertex property(ies) {', '.join(missing)} missing; expected {','.join(COLUMNS)}")
    if vertex.count == 0:
        raise EmptyInputError(f"{path}: no vertices")
    wanted = (*COLUMNS, PULSE_COLUMN) if PULSE_COLUMN in present else COLUMNS
    table = np.column_stack([np.asarray(vertex[name], dtype=np.float64) for name in wanted])
    return _cloud_from_table(table, path, lambda i: f"vertex {i}")


def read_cavity_array(path: str | os.PathLike) -> CavityCloud:
    """Read an NPY or NPZ cloud: an (M, 6) array in the CSV's column order (deg, mm), or (M, 7) with the pulse last.

    An NPZ must hold one array, or one named ``cloud``.

    Raises:
        DataFormatError: unreadable file, an NPZ with several arrays and none named ``cloud``,
            a coordinate or angle outside the physical range.
        ShapeError: not a numeric (M, 6) or (M, 7) array.
        NonFiniteError: a NaN or infinite value.
        EmptyInputError: no rows.
    """
    path = Path(path)
    try:
        loaded = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        raise DataFormatError(f"{path}: cannot read as NPY/NPZ: {exc}") from None
    if isinstance(loaded, np.lib.npyio.NpzFile):
        with loaded:
            names = loaded.files
            if len(names) != 1 and "cloud" not in names:
                raise DataFormatError(f"{path}: NPZ holds arrays {names}; expected one, or one named 'cloud'")
            loaded = loaded["cloud" if "cloud" in names else names[0]]
    if loaded.ndim != 2 or loaded.shape[1] not in (len(COLUMNS), len(COLUMNS) + 1) or loaded.dtype.kind not in "biuf":
        raise ShapeError(f"{path}: expected a numeric (M, 6) array {','.join(COLUMNS)} (or (M, 7) with "
                         f"{PULSE_COLUMN}), got {loaded.dtype} {loaded.shape}")
    if len(loaded) == 0:
        raise EmptyInputError(f"{path}: no rows")
    return _cloud_from_table(np.asarray(loaded, dtype=np.float64), path, lambda i: f"row {i}")


READERS = {".csv": read_cavity_csv, ".ply": read_cavity_ply, ".npy": read_cavity_array, ".npz": read_cavity_array}
"""Cloud reader by file suffix (lower case)."""


def read_cavity_cloud(path: str | os.PathLike) -> CavityCloud:
    """Read a cavity cloud with the reader of its suffix (``.csv``, ``.ply``, ``.npy``, ``.npz``).

    Raises:
        DataFormatError: an unknown suffix, or the reader's errors.
    """
    path = Path(path)
    reader = READERS.get(path.suffix.lower())
    if reader is None:
        raise DataFormatError(f"{path}: unknown cloud format {path.suffix!r}; expected one of {', '.join(READERS)}")
    return reader(path)


def write_cavity_csv(path: str | os.PathLike, cloud: CavityCloud) -> None:
    """Write ``cloud`` as a cavity CSV with its pulse column (deg, mm, 17 significant digits), whole or not at all.

    The file is written to a temporary name in the same folder, then renamed; it gets the
    permissions of an ordinary new file (0o666 less the umask).
    """
    path = Path(path)
    table = np.hstack((np.degrees(cloud.angles), cloud.points / M_PER_MM, cloud.pulses[:, None]))
    with staged_file(path) as handle:
        np.savetxt(handle, table, fmt=["%.17g"] * len(COLUMNS) + ["%d"], delimiter=",",
                   header=",".join((*COLUMNS, PULSE_COLUMN)), comments="")


def synthetic_cavity_clouds(
    beam: BeamProfile | None = None,
    angles_deg: Sequence[Sequence[float]] = DEFAULT_ANGLES_DEG,
    repeats: int = 10,
    points_per_cloud: int = 500,
    noise: float | None = None,
    seed: int = 0,
) -> CavityCloud:
    """Return seeded Micro-CT-like cavities, ``len(angles_deg) * repeats`` clouds (pulses) stacked in one.

    See the module docstring for the model. Deterministic for a given seed, bit for bit.

    Args:
        beam: the true crater profile (any :class:`BeamProfile`); default the paper's fitted
            CO2 beam (L_G = 1.4376 mm, sigma_G = 0.6486 mm).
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
    rim = beam.support_radius(beam.amplitude * SYNTHETIC_DEPTH_FRACTION)
    all_points = []
    for theta in angles:
        v = incident_vector(theta)
        if -v[2] < math.cos(math.radians(80.0)):
            raise ParameterError(f"angle {np.degrees(theta)} deg is more than 80 deg off the normal")
        radius = rim / -v[2] * np.sqrt(rng.random(n))
        azimuth = 2.0 * np.pi * rng.random(n)
        surface = np.column_stack((radius * np.cos(azimuth), radius * np.sin(azimuth), np.zeros(n)))
        all_points.append(beam.ablate(surface, np.zeros(3), v) + np.outer(noise * rng.standard_normal(n), v))
    pulses = np.repeat(np.arange(len(angles) * repeats), points_per_cloud)
    return CavityCloud(np.repeat(angles, n, axis=0), np.concatenate(all_points), pulses)
