"""Tests of ``lasersim resect`` (lasersim.envs.resect_command) on a scan NPZ the project has never seen."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from lasersim.cli import main
from lasersim.scan import save_scan


def _fresh_scan(path, rng: np.random.Generator) -> None:
    """A random dome-shaped lesion with a vessel below it, voxels of 0.2 x 0.2 x 0.1 mm."""
    x = np.arange(-3.0, 3.01, 0.2) * 1e-3
    z = np.arange(-2.5, 0.01, 0.1) * 1e-3
    gx, gy, gz = np.meshgrid(x, x, z, indexing="ij")
    radius, depth = rng.uniform(1.8, 2.6) * 1e-3, rng.uniform(0.6, 1.2) * 1e-3
    boundary = depth * np.clip(1.0 - (gx**2 + gy**2) / radius**2, 0.0, None)
    target = (gz > -boundary) & (boundary > 0.0)
    vessel = (gx - 0.5e-3) ** 2 + (gz + depth + 0.9e-3) ** 2 < (0.25e-3) ** 2
    save_scan(path, target, (0.2e-3, 0.2e-3, 0.1e-3), (x[0], x[0], z[0]), critical=vessel & ~target)


def test_resect_on_a_fresh_scan_writes_consistent_volumes(tmp_path, capsys):
    scan = tmp_path / "unseen.npz"
    _fresh_scan(scan, np.random.default_rng(20261214))
    out = tmp_path / "run"
    assert main(["resect", "--lesion", str(scan), "--policy", "raster_perpendicular", "--out", str(out),
                 "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    metrics = json.loads((out / "metrics.json").read_text())
    assert printed == metrics
    assert metrics["lesion"] == "unseen" and metrics["randomized"] is False
    assert abs(metrics["removed_mm3"] - (metrics["removed_target_mm3"] + metrics["overcut_mm3"]
                                         + metrics["critical_mm3"])) <= 1e-9
    assert 0.0 < metrics["completeness"] <= 1.0 and metrics["target_mm3"] > 0.0
    assert metrics["n_pulses"] <= metrics["budget"]
    with open(out / "pulses.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert 0 < len(rows) <= metrics["n_pulses"]
    # the pulses' own volumes add up to what the metrics removed (nothing carved outside a pulse)
    assert sum(float(r["removed_mm3"]) for r in rows) == pytest.approx(metrics["removed_mm3"], rel=1e-9)
    assert (out / "resection.png").stat().st_size > 0


def test_resect_with_randomisation_keeps_the_volumes_consistent(tmp_path, capsys):
    scan = tmp_path / "unseen.npz"
    _fresh_scan(scan, np.random.default_rng(7))
    assert main(["resect", "--lesion", str(scan), "--randomize", "on", "--seed", "3", "--out", str(tmp_path / "r"),
                 "--json"]) == 0
    metrics = json.loads(capsys.readouterr().out)
    assert metrics["randomized"] is True
    assert abs(metrics["removed_mm3"] - (metrics["removed_target_mm3"] + metrics["overcut_mm3"]
                                         + metrics["critical_mm3"])) <= 1e-9


def test_resect_with_a_bad_lesion_exits_2_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["resect", "--lesion", str(tmp_path / "missing.npz"), "--out", str(out)]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert not out.exists()
