"""``lasersim bench sdf``: the ball mask and the figures of both transforms."""

import json

import numpy as np
import pytest

from lasersim import bench_sdf
from lasersim.cli import main


def test_ball_mask_holds_the_voxels_within_the_radius():
    mask = bench_sdf.ball_mask(20)
    centre = 9.5
    radius = 0.35 * 20
    i, j, k = np.indices(mask.shape)
    expected = np.count_nonzero((i - centre) ** 2 + (j - centre) ** 2 + (k - centre) ** 2 < radius**2)
    assert mask.shape == (20, 20, 20) and np.count_nonzero(mask) == expected
    assert mask[10, 10, 10] and not mask[0, 0, 0]
    np.testing.assert_array_equal(mask, mask[::-1, ::-1, ::-1])  # centred


def test_bench_prints_every_figure_and_the_transforms_agree(monkeypatch, capsys):
    monkeypatch.setattr(bench_sdf, "MASK_SIZE", 24)
    monkeypatch.setattr(bench_sdf, "REPEATS", 1)
    assert main(["bench", "sdf", "--json"]) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures["benchmark"] == "sdf" and figures["mask_voxels"] == 24**3
    assert figures["spacing_anisotropic_mm"] == pytest.approx([0.05, 0.05, 0.2])
    assert len(figures["load_average_1min"]) == 2
    for grid in ("", "_anisotropic"):
        assert figures[f"sdf_edt_vs_scipy{grid}_max_abs_diff_m"] < 1e-15  # integer spacing ratios: float64 rounding
        seconds = figures[f"sdf_from_mask_256{grid}_s"], figures[f"sdf_from_mask_256{grid}_scipy_s"]
        assert figures[f"sdf_from_mask_256{grid}_speedup"] == pytest.approx(seconds[1] / seconds[0])
        assert figures[f"sdf_from_mask_256{grid}_cpu_s"] > 0.0 and figures[f"sdf_from_mask_256{grid}_scipy_cpu_s"] > 0.0
