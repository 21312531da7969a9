"""``lasersim bench tissue``: its pulse sequence, and a small run's figures (the two kernels agree)."""

import json

import numpy as np
import pytest

from lasersim import bench_tissue
from lasersim.cli import main


def test_the_sequence_is_seeded_and_tilted_into_the_tissue():
    pulses = bench_tissue.pulse_sequence(50, seed=4)
    again = bench_tissue.pulse_sequence(50, seed=4)
    for (xy, v, scale), (xy2, v2, scale2) in zip(pulses, again):
        np.testing.assert_array_equal(xy, xy2)
        np.testing.assert_array_equal(v, v2)
        assert scale == scale2 and 0.5 <= scale <= 1.5
        assert np.linalg.norm(v) == pytest.approx(1.0) and 0.0 < -v[2] and np.arccos(-v[2]) <= bench_tissue.MAX_TILT
        assert np.abs(xy).max() <= 2e-3


def test_bench_prints_every_figure_and_the_kernels_agree(monkeypatch, capsys):
    monkeypatch.setattr(bench_tissue, "GRID_NODES", 101)
    monkeypatch.setattr(bench_tissue, "N_PULSES", 8)
    monkeypatch.setattr(bench_tissue, "PROFILE_PULSES", 3)
    monkeypatch.setattr(bench_tissue, "REPEATS", 1)
    assert main(["bench", "tissue", "--json"]) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures["benchmark"] == "tissue" and figures["n_pulses"] == 8 and figures["grid_nodes"] == "101 x 101"
    assert figures["max_abs_diff_m"] == 0.0 and figures["bit_identical"] is True
    assert figures["profile_max_abs_diff_m"] == {"super_gaussian": 0.0, "radial": 0.0}
    assert 0 < figures["shadowed_pulses"] <= 8  # craters stack: some later pulse's lit floor rises above the surface
    assert figures["kernel_first_call_s"] > 0.0
    for stage in ("carve", "pulse"):
        assert figures[f"{stage}_speedup"] == pytest.approx(figures[f"{stage}_ms_numpy"] / figures[f"{stage}_ms_numba"])
