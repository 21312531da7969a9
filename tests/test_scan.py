"""Scan NPZ lesions: round trip, named errors for every malformed file, the field against closed forms."""

import io
import zipfile

import numpy as np
import pytest

import lasersim.scan as scan_module
from lasersim import ConfigError, GaussianBowl, SlopedMargin
from lasersim.scan import LesionScan, ScanLesion, load_scan, save_scan

H = 1e-4
LOWER = np.array([-3e-3, -2.5e-3, -3e-3])
SHAPE = (61, 51, 31)  # x, y in [-3, 3] x [-2.5, 2.5] mm, z in [-3, 0] mm


def _nodes() -> np.ndarray:
    axes = [LOWER[k] + H * np.arange(SHAPE[k]) for k in range(3)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)


def _voxelise(lesion) -> np.ndarray:
    nodes = _nodes()
    return lesion.signed_distance(nodes.reshape(-1, 3)).reshape(SHAPE) > 0.0


MARGIN = SlopedMargin(slope=0.5236, offset=-1e-3, floor=5e-4)
BOWL = GaussianBowl(depth=2e-3, width=1.2e-3, center_xy=(3e-4, -2e-4))


def _write_npz(path, **arrays) -> None:
    np.savez(path, **arrays)


def _good(**changes):
    target = np.zeros((4, 5, 6), bool)
    target[:, :, 3:] = True
    arrays = {"target": target, "spacing": np.full(3, H), "origin": np.array([0.0, 0.0, -5e-4])}
    arrays.update(changes)
    return {key: value for key, value in arrays.items() if value is not None}


def test_save_and_load_round_trip_with_the_critical_mask(tmp_path):
    target = _voxelise(MARGIN)
    critical = ~target & (np.linalg.norm(_nodes() - [0.0, 0.0, -2.5e-3], axis=-1) < 4e-4)
    path = tmp_path / "lesion.npz"
    save_scan(path, target, (H, H, H), LOWER, critical=critical)
    scan = load_scan(path)
    np.testing.assert_array_equal(scan.target, target)
    np.testing.assert_array_equal(scan.critical, critical)
    np.testing.assert_array_equal(scan.spacing, [H, H, H])
    np.testing.assert_array_equal(scan.origin, LOWER)
    assert critical.sum() > 100 and not scan.target.flags.writeable and not scan.critical.flags.writeable
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lesion.npz"]  # no temporary left behind
    save_scan(tmp_path / "plain.npz", target, H * np.ones(3), LOWER)
    assert load_scan(tmp_path / "plain.npz").critical is None


@pytest.mark.parametrize("lesion", [MARGIN, BOWL], ids=["sloped_margin", "bowl"])
def test_scan_field_agrees_with_the_analytic_boundary_to_a_voxel(tmp_path, lesion):
    path = tmp_path / "lesion.npz"
    save_scan(path, _voxelise(lesion), (H, H, H), LOWER)
    scanned = ScanLesion(str(path))
    upper = LOWER + H * (np.array(SHAPE) - 1)
    points = np.random.default_rng(5).uniform(LOWER + 5e-4, upper - [5e-4, 5e-4, 0.0], (4000, 3))
    error = np.abs(scanned.signed_distance(points) - lesion.signed_distance(points))
    assert error.max() < np.sqrt(3.0) * H
    assert error.mean() < 0.5 * H
    # the scan's own grid is its field; an offset moves it
    field = scanned.field(None, None, None, offset=(0.1, 0.2, 0.3))
    np.testing.assert_allclose(field.value(points + [0.1, 0.2, 0.3]), scanned.signed_distance(points), atol=1e-15)


def test_air_above_the_surface_counts_with_the_target(tmp_path):
    target = np.zeros((5, 5, 8), bool)
    target[:, :, 3:6] = True  # z = -2h .. 0; the nodes at z = h, 2h are air
    scan = LesionScan(target, np.full(3, H), [0.0, 0.0, -5 * H])
    assert scan.field_mask[:, :, 6:].all() and not scan.target[:, :, 6:].any()
    values = scan.field().values[2, 2]
    assert (values[3:] > 0).all() and (values[:3] < 0).all()
    np.testing.assert_allclose(values[:3], [-2.5 * H, -1.5 * H, -0.5 * H], atol=1e-15)


@pytest.mark.parametrize(
    "arrays, match",
    [
        (_good(target=None), r"missing \['target'\]"),
        (_good(spacing=None), r"missing \['spacing'\]"),
        (_good(origin=None), r"missing \['origin'\]"),
        (_good(extra=np.zeros(3)), r"unknown \['extra'\]"),
        (_good(target=np.ones((4, 5, 6), np.uint8)), "'target' must be a bool array"),
        (_good(target=np.ones((4, 5), bool)), "'target' must be 3D"),
        (_good(target=np.ones((4, 1, 6), bool)), "'target' must be 3D"),
        (_good(critical=np.zeros((4, 5, 5), bool)), "'critical' has shape"),
        (_good(critical=np.zeros((4, 5, 6), np.float32)), "'critical' must be a bool array"),
        (_good(critical=np.ones((4, 5, 6), bool)), "'critical' overlaps 'target'"),
        (_good(spacing=np.array([H, np.nan, H])), "spacing contains NaN"),
        (_good(spacing=np.array([H, 0.0, H])), "'spacing' must be > 0"),
        (_good(spacing=np.array([H, -H, H])), "'spacing' must be > 0"),
        (_good(spacing=np.full(2, H)), "spacing must have shape"),
        (_good(spacing=np.array(["a", "b", "c"])), "'spacing' must be numeric"),
        (_good(origin=np.array([0.0, np.inf, 0.0])), "origin contains NaN or infinity"),
        (_good(origin=np.zeros((3, 3))), "'origin' has shape"),
        (_good(target=np.ones((4, 5, 6), bool)), "no boundary: every voxel is target"),
        (_good(target=np.zeros((4, 5, 6), bool)), "no boundary: every voxel is healthy"),
    ],
)
def test_malformed_scans_are_config_errors_naming_the_key(tmp_path, arrays, match):
    path = tmp_path / "bad.npz"
    _write_npz(path, **arrays)
    with pytest.raises(ConfigError, match=match):
        load_scan(path)


def test_unreadable_files_and_too_large_arrays_are_config_errors(tmp_path, monkeypatch):
    with pytest.raises(ConfigError, match="cannot read scan"):
        load_scan(tmp_path / "missing.npz")
    (tmp_path / "text.npz").write_text("not a zip")
    with pytest.raises(ConfigError, match="cannot read scan"):
        load_scan(tmp_path / "text.npz")
    _write_npz(tmp_path / "pickled.npz", **_good(origin=np.array([object(), 0.0, 0.0], dtype=object)))
    with pytest.raises(ConfigError, match="origin"):
        load_scan(tmp_path / "pickled.npz")
    with zipfile.ZipFile(tmp_path / "broken.npz", "w") as archive:  # a member that is not .npy
        archive.writestr("target.npy", b"garbage")
        for key in ("spacing", "origin"):
            buffer = io.BytesIO()
            np.save(buffer, np.zeros(3))
            archive.writestr(f"{key}.npy", buffer.getvalue())
    with pytest.raises(ConfigError, match="'target' is not a readable"):
        load_scan(tmp_path / "broken.npz")
    _write_npz(tmp_path / "ok.npz", **_good())
    monkeypatch.setattr(scan_module, "MAX_SCAN_VOXELS", 100)  # 4 x 5 x 6 = 120 voxels
    with pytest.raises(ConfigError, match="'target' has shape .* more than the 100"):
        load_scan(tmp_path / "ok.npz")
    with pytest.raises(ConfigError, match="'target' has 120 voxels"):
        LesionScan(**_good())


def test_save_scan_checks_first_and_writes_nothing_on_error(tmp_path):
    path = tmp_path / "lesion.npz"
    with pytest.raises(ConfigError, match="no boundary"):
        save_scan(path, np.ones((4, 4, 4), bool), (H, H, H), np.zeros(3))
    with pytest.raises(ConfigError, match="'spacing' must be > 0"):
        save_scan(path, _good()["target"], (H, H, 0.0), np.zeros(3))
    assert list(tmp_path.iterdir()) == []


def test_scan_lesion_rejects_a_non_string_path():
    with pytest.raises(ConfigError, match="scan path must be a string"):
        ScanLesion(3)
