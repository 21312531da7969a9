"""Cavity clouds: CSV reader/writer round trips and errors, the synthetic Micro-CT-like generator."""

import numpy as np
import pytest

from lasersim import (
    CavityCloud,
    DataFormatError,
    EmptyInputError,
    NonFiniteError,
    ParameterError,
    ShapeError,
    axis_distance,
    default_beam,
    incident_vector,
    read_cavity_csv,
    synthetic_cavity_clouds,
    write_cavity_csv,
)
from lasersim.clouds import COLUMNS, DEFAULT_ANGLES_DEG

HEADER = ",".join(COLUMNS)


def _write(tmp_path, text, name="cloud.csv"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_reader_converts_degrees_and_millimetres_to_si(tmp_path):
    path = _write(tmp_path, f"{HEADER}\n15,0,0,0.5,-1.25,-1.0\n\n0, 30 ,0,1e-1,0,0\n")
    cloud = read_cavity_csv(path)
    np.testing.assert_allclose(cloud.angles, np.radians([[15.0, 0.0, 0.0], [0.0, 30.0, 0.0]]), rtol=1e-15)
    np.testing.assert_allclose(cloud.points, [[0.5e-3, -1.25e-3, -1e-3], [1e-4, 0.0, 0.0]], rtol=1e-15)
    assert len(cloud) == 2


def test_reader_accepts_any_column_order(tmp_path):
    path = _write(tmp_path, "z,y,x,theta_z,theta_y,theta_x\n-3,2,1,0,20,10\n")
    cloud = read_cavity_csv(path)
    np.testing.assert_allclose(cloud.angles, np.radians([[10.0, 20.0, 0.0]]))
    np.testing.assert_allclose(cloud.points, [[1e-3, 2e-3, -3e-3]])


def test_write_then_read_round_trips(tmp_path):
    cloud = synthetic_cavity_clouds(repeats=2, points_per_cloud=50, seed=3)
    path = tmp_path / "out.csv"
    write_cavity_csv(path, cloud)
    again = read_cavity_csv(path)
    np.testing.assert_allclose(again.angles, cloud.angles, rtol=1e-15, atol=1e-18)
    np.testing.assert_allclose(again.points, cloud.points, rtol=1e-15, atol=1e-21)
    np.testing.assert_array_equal(again.pulses, cloud.pulses)
    assert path.read_text().splitlines()[0] == f"{HEADER},pulse"
    # Written whole under its own name: no temporary file left, an old file replaced.
    write_cavity_csv(path, CavityCloud(cloud.angles[:1], cloud.points[:1]))
    assert [p.name for p in tmp_path.iterdir()] == ["out.csv"]
    assert len(read_cavity_csv(path)) == 1


def test_failed_write_leaves_nothing(tmp_path):
    with pytest.raises(OSError):
        write_cavity_csv(tmp_path / "missing" / "out.csv", synthetic_cavity_clouds(repeats=1))
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "taken").mkdir()  # the final rename fails: the temporary file must go too
    with pytest.raises(OSError):
        write_cavity_csv(tmp_path / "taken", synthetic_cavity_clouds(repeats=1))
    assert [p.name for p in tmp_path.iterdir()] == ["taken"]
    assert list((tmp_path / "taken").iterdir()) == []


@pytest.mark.parametrize(
    ("text", "error", "message"),
    [
        ("theta_x,theta_y,x,y,z\n1,2,3,4,5\n", DataFormatError, "missing column.*theta_z"),
        (f"{HEADER},w\n1,2,3,4,5,6,7\n", DataFormatError, "unexpected column.*'w'"),
        (f"{HEADER},x\n1,2,3,4,5,6,7\n", DataFormatError, "repeated column"),
        ("a b c\n1\n", DataFormatError, "missing column"),
        (f"{HEADER}\n1,2,3,4,5,6\n1,2,3,4,5\n", DataFormatError, "line 3: 5 cells, expected 6"),
        (f"{HEADER}\n1,2,3,4,5,6\n1,2,3,4,5,6,7\n", DataFormatError, "line 3: 7 cells"),
        (f"{HEADER}\n1,2,3,4,5,6\n1,2,abc,4,5,6\n", DataFormatError,
         "line 3, column 'theta_z': 'abc' is not a number"),
        (f"{HEADER}\n1,2,3,4,,6\n", DataFormatError, "line 2, column 'y': '' is not a number"),
        (f"{HEADER}\n1,2,3,4,5,nan\n", NonFiniteError, "line 2, column 'z': 'nan' is not finite"),
        (f"{HEADER}\n\n1,2,3,-inf,5,6\n", NonFiniteError, "line 3, column 'x'"),
        (f"{HEADER}\n1e999,2,3,4,5,6\n", NonFiniteError, "column 'theta_x'"),
        ("", EmptyInputError, "empty file"),
        ("\n\n", EmptyInputError, "empty file"),
        (f"{HEADER}\n", EmptyInputError, "no data rows"),
    ],
)
def test_bad_csv_raises_an_error_naming_file_line_and_column(tmp_path, text, error, message):
    path = _write(tmp_path, text, "bad_cloud.csv")
    with pytest.raises(error, match=message) as info:
        read_cavity_csv(path)
    assert "bad_cloud.csv" in str(info.value)
    assert "\n" not in str(info.value)


def test_unreadable_file_is_a_data_format_error(tmp_path):
    with pytest.raises(DataFormatError, match="nothing.csv: cannot read"):
        read_cavity_csv(tmp_path / "nothing.csv")
    (tmp_path / "binary.csv").write_bytes(b"\xff\xfe\x00\x81")
    with pytest.raises(DataFormatError, match="cannot read"):
        read_cavity_csv(tmp_path / "binary.csv")


def test_cloud_validates_its_arrays():
    with pytest.raises(ShapeError, match="differ in length"):
        CavityCloud(np.zeros((2, 3)), np.zeros((3, 3)))
    with pytest.raises(ShapeError, match="angles"):
        CavityCloud(np.zeros((2, 2)), np.zeros((2, 3)))
    with pytest.raises(NonFiniteError, match="points"):
        CavityCloud(np.zeros((1, 3)), [[0.0, np.nan, 0.0]])
    with pytest.raises(EmptyInputError, match="points"):
        CavityCloud(np.zeros((0, 3)), np.zeros((0, 3)))
    with pytest.raises(EmptyInputError):
        CavityCloud.concatenate([])


def test_concatenate_keeps_order():
    a = CavityCloud(np.zeros((1, 3)), [[1.0, 2.0, 3.0]])
    b = CavityCloud(np.ones((2, 3)), [[4.0, 5.0, 6.0], [7.0, 8.0, 9.0]])
    both = CavityCloud.concatenate([a, b])
    np.testing.assert_array_equal(both.points, np.arange(1.0, 10.0).reshape(3, 3))
    np.testing.assert_array_equal(both.angles, [[0, 0, 0], [1, 1, 1], [1, 1, 1]])


def test_synthetic_clouds_default_setup_and_determinism():
    cloud = synthetic_cavity_clouds()
    assert len(cloud) == len(DEFAULT_ANGLES_DEG) * 10 * 500
    angles = np.unique(cloud.angles, axis=0)
    assert len(angles) == 4
    tilts = [np.degrees(np.arccos(-incident_vector(theta)[2])) for theta in angles]
    assert sorted(np.round(tilts, 1)) == [0.0, 15.0, 30.0, 41.4]
    again = synthetic_cavity_clouds()
    np.testing.assert_array_equal(again.points, cloud.points)
    np.testing.assert_array_equal(again.angles, cloud.angles)
    assert not np.array_equal(synthetic_cavity_clouds(seed=1).points, cloud.points)


def test_noise_free_synthetic_points_lie_on_the_model():
    # Independent reconstruction: with q on z = 0 and P = q + v d, d = P_z / v_z and s = |P x v|.
    beam = default_beam()
    cloud = synthetic_cavity_clouds(repeats=2, points_per_cloud=300, noise=0.0, seed=5)
    for theta in np.unique(cloud.angles, axis=0):
        members = (cloud.angles == theta).all(axis=1)
        points, v = cloud.points[members], incident_vector(theta)
        depth = points[:, 2] / v[2]
        s = np.linalg.norm(np.cross(points, v), axis=1)
        np.testing.assert_allclose(depth, beam.amplitude * np.exp(-0.5 * (s / beam.sigma) ** 2),
                                   rtol=1e-12, atol=1e-18)
        surface = points - np.outer(depth, v)
        np.testing.assert_allclose(surface[:, 2], 0.0, atol=1e-18)
        assert axis_distance(surface, np.zeros(3), v).max() <= 3.0 * beam.sigma / -v[2] + 1e-15
        assert depth.min() < 0.02 * beam.amplitude  # some flat surface around the crater


def test_synthetic_noise_is_along_the_beam_with_the_requested_spread():
    noise = 0.1e-3
    clean = synthetic_cavity_clouds(repeats=4, points_per_cloud=500, noise=0.0, seed=7)
    noisy = synthetic_cavity_clouds(repeats=4, points_per_cloud=500, noise=noise, seed=7)
    v = np.array([incident_vector(theta) for theta in noisy.angles])
    offset = noisy.points - clean.points
    along = np.einsum("ij,ij->i", offset, v)
    np.testing.assert_allclose(offset, along[:, None] * v, atol=1e-18)  # no sideways component
    assert np.std(along) == pytest.approx(noise, rel=0.03)
    assert abs(np.mean(along)) < 4 * noise / np.sqrt(len(along))


@pytest.mark.parametrize(
    "kwargs",
    [dict(repeats=0), dict(points_per_cloud=0), dict(noise=-1e-4), dict(noise=np.nan),
     dict(angles_deg=[[85.0, 0.0, 0.0]]), dict(angles_deg=np.zeros((0, 3)))],
)
def test_synthetic_bad_parameters(kwargs):
    with pytest.raises(ParameterError):
        synthetic_cavity_clouds(**kwargs)


def test_synthetic_bad_angle_array_shape():
    with pytest.raises(ShapeError):
        synthetic_cavity_clouds(angles_deg=[[0.0, 0.0]])


def test_written_csv_gets_ordinary_permissions(tmp_path):
    import os
    import stat

    from lasersim.clouds import synthetic_cavity_clouds, write_cavity_csv

    old = os.umask(0o022)
    try:
        write_cavity_csv(tmp_path / "c.csv", synthetic_cavity_clouds(repeats=1, points_per_cloud=5))
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "c.csv").stat().st_mode) == 0o644  # not 0o600 (owner only)


# -- PLY and NPY/NPZ readers, pulses, physical range (issue 9 item 7) ----------------------------
def _table(cloud):
    return np.column_stack((np.degrees(cloud.angles), cloud.points * 1e3))


def _write_ply(path, table, names=("theta_x", "theta_y", "theta_z", "x", "y", "z"), text=False):
    from plyfile import PlyData, PlyElement

    vertex = np.empty(len(table), dtype=[(name, "f8") for name in names])
    for i, name in enumerate(names):
        vertex[name] = table[:, i]
    PlyData([PlyElement.describe(vertex, "vertex")], text=text).write(str(path))


@pytest.mark.parametrize("text", [False, True])
def test_ply_reader_matches_the_csv_reader(tmp_path, text):
    cloud = synthetic_cavity_clouds(repeats=1, points_per_cloud=40, seed=2)
    write_cavity_csv(tmp_path / "c.csv", cloud)
    _write_ply(tmp_path / "c.ply", _table(cloud), text=text)
    from lasersim import read_cavity_ply

    ply, csv = read_cavity_ply(tmp_path / "c.ply"), read_cavity_csv(tmp_path / "c.csv")
    np.testing.assert_allclose(ply.points, csv.points, rtol=1e-15, atol=1e-21)
    np.testing.assert_allclose(ply.angles, csv.angles, rtol=1e-15, atol=1e-18)


def test_ply_missing_a_property_is_a_named_error(tmp_path):
    from lasersim import read_cavity_ply

    _write_ply(tmp_path / "c.ply", np.zeros((3, 5)), names=("theta_x", "theta_y", "x", "y", "z"))
    with pytest.raises(DataFormatError, match=r"vertex property\(ies\) theta_z missing"):
        read_cavity_ply(tmp_path / "c.ply")
    (tmp_path / "junk.ply").write_bytes(b"not a ply file")
    with pytest.raises(DataFormatError, match="cannot read as PLY"):
        read_cavity_ply(tmp_path / "junk.ply")


def test_npy_and_npz_readers_match_the_csv_reader_and_keep_pulses(tmp_path):
    from lasersim import read_cavity_cloud

    cloud = synthetic_cavity_clouds(repeats=2, points_per_cloud=30, seed=4)
    table = np.column_stack((_table(cloud), cloud.pulses))
    np.save(tmp_path / "c.npy", table)
    np.savez(tmp_path / "c.npz", cloud=table[:, :6], other=np.zeros(2))
    write_cavity_csv(tmp_path / "c.csv", cloud)
    reference = read_cavity_cloud(tmp_path / "c.csv")
    for name in ("c.npy", "c.npz"):
        again = read_cavity_cloud(tmp_path / name)
        np.testing.assert_allclose(again.points, reference.points, rtol=1e-15, atol=1e-21)
    np.testing.assert_array_equal(read_cavity_cloud(tmp_path / "c.npy").pulses, reference.pulses)
    assert len(np.unique(reference.pulses)) == 8


@pytest.mark.parametrize(
    ("array", "error", "message"),
    [
        (np.zeros((4, 5)), ShapeError, r"\(M, 6\)"),
        (np.zeros((0, 6)), EmptyInputError, "no rows"),
        (np.array([[0, 0, 0, np.nan, 0, 0]]), NonFiniteError, "row 0, column 'x': not finite"),
        (np.array([[0, 0, 0, 0, 0, -2e3]]), DataFormatError, "row 0, column 'z'.*outside the physical range"),
        (np.array([[0, 0, 0, 0, 0, -1, 0.5]]), DataFormatError, "'pulse': 0.5 is not an integer"),
    ],
)
def test_bad_arrays_are_named_errors(tmp_path, array, error, message):
    from lasersim import read_cavity_array

    np.save(tmp_path / "bad.npy", array)
    with pytest.raises(error, match=message):
        read_cavity_array(tmp_path / "bad.npy")


def test_unknown_suffix_and_npz_without_a_cloud(tmp_path):
    from lasersim import read_cavity_cloud

    with pytest.raises(DataFormatError, match="unknown cloud format '.xyz'"):
        read_cavity_cloud(tmp_path / "c.xyz")
    np.savez(tmp_path / "two.npz", a=np.zeros((2, 6)), b=np.zeros((2, 6)))
    with pytest.raises(DataFormatError, match="one named 'cloud'"):
        read_cavity_cloud(tmp_path / "two.npz")


@pytest.mark.parametrize(
    ("row", "message"),
    [
        ("0,0,0,1e160,2e160,-1e160", "column 'x': 1e\\+160 mm is outside the physical range \\+-1000 mm"),
        ("0,0,0,1e300,0,-1e300", "column 'x': 1e\\+300 mm is outside the physical range"),
        ("1e300,0,0,0.1,0,-1", "column 'theta_x': 1e\\+300 deg is outside the physical range \\+-360 deg"),
    ],
)
def test_coordinates_outside_the_physical_range_are_rejected(tmp_path, row, message):
    path = _write(tmp_path, f"{HEADER}\n0,0,0,0.1,0,-1\n{row}\n")
    with pytest.raises(DataFormatError, match=f"line 3, {message}"):
        read_cavity_csv(path)


def test_a_200_kb_cell_is_a_data_format_error(tmp_path):
    path = _write(tmp_path, f"{HEADER}\n0,0,0,{'1' * 200_000},0,-1\n")
    with pytest.raises(DataFormatError, match="line 2"):
        read_cavity_csv(path)
    quoted = _write(tmp_path, f'{HEADER}\n0,0,0,"{"1" * 200_000}",0,-1\n', name="quoted.csv")
    with pytest.raises(DataFormatError, match="line 2"):
        read_cavity_csv(quoted)


def test_pulse_column_and_concatenation_keep_pulses_apart(tmp_path):
    path = _write(tmp_path, f"{HEADER},pulse\n0,0,0,0.1,0,-1,7\n0,0,0,0.2,0,-1,3\n0,0,0,0.3,0,-1,7\n")
    cloud = read_cavity_csv(path)
    assert cloud.pulses.tolist() == [1, 0, 1]
    both = CavityCloud.concatenate([cloud, cloud])
    assert both.pulses.tolist() == [1, 0, 1, 3, 2, 3]
    default = CavityCloud(np.radians([[0, 0, 0], [15, 0, 0], [0, 0, 0]]), np.zeros((3, 3)))
    assert default.pulses.tolist() == [0, 1, 0]  # one pulse per angle without ids


def test_synthetic_clouds_take_any_profile():
    from lasersim import SuperGaussianBeam

    beam = SuperGaussianBeam(1.0e-3, 0.5e-3, 2.0)
    cloud = synthetic_cavity_clouds(beam, repeats=2, points_per_cloud=100, noise=0.0)
    v = np.array([incident_vector(theta) for theta in cloud.angles])
    depth = cloud.points[:, 2] / v[:, 2]
    s = np.linalg.norm(np.cross(cloud.points, v), axis=1)
    np.testing.assert_allclose(depth, beam.radial_depth(s**2), atol=1e-15)
    rim = beam.support_radius(beam.amplitude * np.exp(-4.5))  # the disc covers the crater to 1.1 % of its peak
    assert 0.95 * rim < s.max() <= rim / (-v[:, 2]).min() * (1 + 1e-12)
    assert len(np.unique(cloud.pulses)) == 8
