"""An episode's lesion: the registry call, placement at the raster centre, scans from NPZ under `lasersim episode`."""

import json

import numpy as np
import pytest

from lasersim import ConfigError, GaussianBowl, SlopedMargin, save_scan
from lasersim.cli import main
from lasersim.envs.episode_config import EpisodeConfig
from lasersim.envs.raster import raster_lattice
from lasersim.envs.target_field import boundary_function, sample_field
from lasersim.scan import ScanLesion
from lasersim.sdf import SignedDistanceField

TOP = np.array([0.45, 0.05, 0.12])  # an arbitrary block top: the frame is relative to it
MAX_DEPTH = 5e-3
H = 1e-4
SCAN_LOWER = np.array([-5e-3, -4e-3, -4e-3])
SCAN_UPPER = np.array([5e-3, 4e-3, 0.0])
MARGIN = {"kind": "tilted_plane", "slope": 0.5236, "azimuth": 0.0, "offset": -0.003, "floor": 0.0005}
SHORT = {"raster_size": [0.0024, 0.0012], "raster_spacing": 0.0012}  # 3 x 2 pulses


def _write_scan(path, margin=MARGIN) -> None:
    """The sloped margin voxelised on a 0.1 mm grid of the tissue frame (a scan written with save_scan)."""
    axes = [np.arange(lo, hi + H / 2, H) for lo, hi in zip(SCAN_LOWER, SCAN_UPPER)]
    nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    plane = SlopedMargin(**{k: v for k, v in margin.items() if k != "kind"})
    target = plane.signed_distance(nodes.reshape(-1, 3)).reshape(nodes.shape[:3]) > 0.0
    critical = np.linalg.norm(nodes - [-3e-3, 0.0, -3e-3], axis=-1) < 5e-4
    save_scan(path, target, (H, H, H), SCAN_LOWER, critical=critical & ~target)


def _episode_field(config: EpisodeConfig) -> SignedDistanceField:
    raster = raster_lattice(config, TOP)
    return sample_field(config.lesion(), raster, config, TOP, MAX_DEPTH)


def test_analytic_lesions_are_placed_with_the_tissue_frame_at_the_block_top_centre():
    config = EpisodeConfig.from_dict({"raster_center": [1e-3, -2e-3], "boundary": MARGIN})  # moves the raster only
    placed = SlopedMargin(0.5236, 0.0, -0.003, 0.0005, tuple(TOP[:2]), float(TOP[2]))
    field = _episode_field(config)
    points = TOP + np.random.default_rng(1).uniform([-3e-3, -3e-3, -3e-3], [3e-3, 3e-3, 0.0], (500, 3))
    np.testing.assert_allclose(boundary_function(config.lesion(), TOP)(points), placed.signed_distance(points),
                               rtol=0, atol=1e-15)
    axes = [field.origin[k] + field.spacing[k] * np.arange(field.values.shape[k]) for k in range(3)]
    nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    np.testing.assert_allclose(field.values.ravel(), placed.signed_distance(nodes), rtol=0, atol=1e-15)
    bowl = EpisodeConfig.from_dict({"boundary": {"kind": "gaussian_bowl", "depth": 2e-3, "width": 1e-3,
                                                 "center_xy": [5e-4, 0.0]}})
    expected = GaussianBowl(2e-3, 1e-3, tuple(TOP[:2] + [5e-4, 0.0]), float(TOP[2]))
    np.testing.assert_allclose(boundary_function(bowl.lesion(), TOP)(points), expected.signed_distance(points),
                               rtol=0, atol=1e-6)  # the bowl's distance is iterative: ~1e-8 m


def test_scan_field_agrees_with_the_analytic_field_to_a_voxel(tmp_path):
    _write_scan(tmp_path / "lesion.npz")
    scanned = EpisodeConfig.from_dict({"boundary": {"kind": "scan", "path": str(tmp_path / "lesion.npz")}})
    analytic = EpisodeConfig.from_dict({"boundary": MARGIN})
    scan_field, exact_field = _episode_field(scanned), _episode_field(analytic)
    assert isinstance(scanned.lesion(), ScanLesion) and scanned.lesion().scan.critical.any()
    np.testing.assert_allclose(scan_field.origin, TOP + SCAN_LOWER, atol=1e-15)  # the scan's own grid, placed
    points = TOP + np.random.default_rng(2).uniform(SCAN_LOWER + [1e-3, 1e-3, 0.0], SCAN_UPPER - [1e-3, 1e-3, 0.0],
                                                    (5000, 3))
    error = np.abs(scan_field.value(points) - exact_field.value(points))
    assert error.max() < np.sqrt(3.0) * H
    assert np.median(error) < 0.5 * H


def test_scan_paths_are_relative_to_the_json_file_or_the_working_directory(tmp_path, monkeypatch):
    folder = tmp_path / "case"
    folder.mkdir()
    _write_scan(folder / "lesion.npz")
    (folder / "episode.json").write_text(json.dumps({"boundary": {"kind": "scan", "path": "lesion.npz"}}))
    monkeypatch.chdir(tmp_path)
    config = EpisodeConfig.from_json(folder / "episode.json")
    assert config.lesion().scan.source.endswith("case/lesion.npz")
    with pytest.raises(ConfigError, match="cannot read scan lesion.npz"):  # from a mapping: the working directory
        EpisodeConfig.from_dict({"boundary": {"kind": "scan", "path": "lesion.npz"}})
    monkeypatch.chdir(folder)
    assert EpisodeConfig.from_dict({"boundary": {"kind": "scan", "path": "lesion.npz"}}).lesion().scan.target.any()


@pytest.mark.parametrize(
    "boundary, match",
    [
        ({"kind": "scan"}, r"boundary 'scan' takes keys \['path'\].*missing \['path'\]"),
        ({"kind": "scan", "path": "x.npz", "spacing": 1e-4}, r"unknown \['spacing'\]"),
        ({"kind": "gaussian_bowl", "depth": 0.003, "width": 0.001, "center": [0, 0]}, r"unknown \['center'\]"),
        ({"kind": "tilted_plane", "slope": 2.0}, "boundary 'tilted_plane': slope must be in"),
        ({"kind": "cone"}, "boundary kind must be one of"),
    ],
)
def test_bad_boundaries_are_config_errors_naming_the_key(boundary, match):
    with pytest.raises(ConfigError, match=match):
        EpisodeConfig.from_dict({"boundary": boundary})


def test_a_bad_scan_file_is_a_config_error_through_the_episode_config(tmp_path):
    np.savez(tmp_path / "lesion.npz", target=np.ones((4, 4, 4), bool), origin=np.zeros(3))
    with pytest.raises(ConfigError, match=r"boundary 'scan': scan .*lesion.npz: .*missing \['spacing'\]"):
        EpisodeConfig.from_dict({"boundary": {"kind": "scan", "path": str(tmp_path / "lesion.npz")}})


def test_scan_lesion_under_lasersim_episode_cuts_less_healthy_tissue_with_the_planner(tmp_path, monkeypatch):
    _write_scan(tmp_path / "lesion.npz")
    config = tmp_path / "episode.json"
    config.write_text(json.dumps({**SHORT, "boundary": {"kind": "scan", "path": "lesion.npz"}}))
    monkeypatch.chdir(tmp_path.parent)  # the path resolves against the config file, not here
    out = tmp_path / "out"
    assert main(["episode", "--config", str(config), "--policy", "planner", "--out", str(out), "--compare"]) == 0
    comparison = json.loads((out / "comparison.json").read_text())
    planner, perpendicular = comparison["planner"], comparison["perpendicular"]
    assert planner["n_pulses"] == perpendicular["n_pulses"] == 6
    assert perpendicular["overcut_mm3"] > 1.0  # the margin is thin enough that perpendicular pulses break through
    assert planner["overcut_mm3"] < 0.5 * perpendicular["overcut_mm3"]
