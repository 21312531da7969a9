"""The perpendicular-plan LP bound: a second formulation, random plans, a carve on TissueState, invariants, bad input."""

import numpy as np
import pytest
from scipy.optimize import linprog

from lasersim.boundaries import GaussianBowl
from lasersim.errors import ParameterError
from lasersim.parameters import default_beam
from lasersim.planners import superposition_bound, superposition_bounds
from lasersim.resection_metrics import ResectionGrid
from lasersim.tissue import TissueState

BEAM = default_beam()
MM = 1e-3


def _slab(size_mm: float = 3.0, depth_mm: float = 0.5, spacing_mm: float = 0.2, half_mm: float = 3.0):
    """A square slab of constant reach on a small grid: (x, y, reach), m."""
    axis = np.arange(-half_mm, half_mm + 1e-9, spacing_mm) * MM
    gx, gy = np.meshgrid(axis, axis)
    inside = (np.abs(gx) <= size_mm / 2 * MM) & (np.abs(gy) <= size_mm / 2 * MM)
    return axis, axis, np.where(inside, depth_mm * MM, 0.0)


def _kernel(x, y, centres):
    """Dense crater matrix (columns x centres) per unit amplitude, the full Gaussian (no cutoff)."""
    gx, gy = np.meshgrid(x, y)
    s_sq = (gx.ravel()[:, None] - centres[:, 0]) ** 2 + (gy.ravel()[:, None] - centres[:, 1]) ** 2
    return BEAM.radial_depth(s_sq) / BEAM.amplitude


def _dense_bound(x, y, reach, centres, budget):
    """The programme in its first formulation (r <= K a, o >= K a - rho), dense, on given centres, mm."""
    k = _kernel(x, y, centres)
    rho = reach.ravel() / MM
    n, m = k.shape
    eye = np.eye(n)
    a_ub = np.block([
        [-k, eye, np.zeros((n, n))],
        [k, np.zeros((n, n)), -eye],
        [np.zeros((1, m + n)), np.ones((1, n))],
    ])
    b_ub = np.concatenate((np.zeros(n), rho, [budget * rho.sum()]))
    bounds = [(0, None)] * m + [(0, r) for r in rho] + [(0, None)] * n
    cost = np.concatenate((np.zeros(m), -np.ones(n), np.zeros(n)))
    result = linprog(cost, A_ub=a_ub, b_ub=b_ub, bounds=bounds, method="highs-ipm")
    assert result.status == 0
    return -result.fun / rho.sum(), k


def test_matches_a_second_formulation_and_beats_random_plans():
    x, y, reach = _slab(size_mm=1.6, depth_mm=0.6, spacing_mm=0.4, half_mm=4.0)
    pitch = 0.8 * MM
    bound = superposition_bound(x, y, reach, BEAM, budget=0.02, pitch=pitch, cutoff=1e-9)
    # the same lattice (anchored at the first column), every node within the support of the target
    lattice = x[0] + pitch * np.arange(int(round((x[-1] - x[0]) / pitch)) + 1)
    centres = np.array([(cx, cy) for cy in lattice for cx in lattice])
    dense, k = _dense_bound(x, y, reach, centres, 0.02)
    assert bound.completeness == pytest.approx(dense, abs=1e-6)
    rho = reach.ravel()
    rng = np.random.default_rng(0)
    best = 0.0
    for _ in range(3000):  # random plans, each scaled down until its over-cut fits: none beats the optimum
        amplitudes = rng.exponential(size=len(centres)) * (rng.random(len(centres)) < 0.2) * MM
        for _ in range(40):
            cut = k @ amplitudes
            if np.maximum(cut - rho, 0.0).sum() <= 0.02 * rho.sum():
                break
            amplitudes = amplitudes * 0.85
        best = max(best, np.minimum(cut, rho).sum() / rho.sum())
    assert 0.0 < best <= bound.completeness + 1e-9


def test_wide_slab_with_a_large_budget_is_removed_whole():
    x, y, reach = _slab(size_mm=2.0, depth_mm=0.4, spacing_mm=0.2, half_mm=2.0)
    bound = superposition_bound(x, y, reach, BEAM, budget=50.0, pitch=0.4 * MM)
    assert bound.completeness == pytest.approx(1.0, abs=1e-9)
    assert bound.overcut_fraction <= 50.0


def test_the_plan_carved_on_tissue_scores_what_the_bound_predicts():
    lesion = GaussianBowl(depth=0.8 * MM, width=0.6 * MM)  # narrower than the crater: a bound well below 1
    axis = np.arange(-5.0, 5.0 + 1e-9, 0.1) * MM
    pristine = np.zeros((len(axis), len(axis)))
    grid = ResectionGrid(axis, axis, pristine, lesion)
    bound = superposition_bound(axis, axis, grid.reach, BEAM, budget=0.01, pitch=0.3 * MM, stride=1)
    field = lesion.field([axis[0], axis[0], -3 * MM], [axis[-1], axis[-1], 1e-4], 5e-5)
    tissue = TissueState(axis, axis, pristine, field, cutoff=1e-9)
    for (cx, cy), amplitude in zip(bound.centres, bound.amplitudes):
        tissue.apply_pulse((cx, cy, 0.0), (0.0, 0.0, -1.0), BEAM.with_amplitude(amplitude))
    measured = grid.metrics(tissue.heights)
    assert 0.5 < bound.completeness < 0.9
    assert measured["completeness"] == pytest.approx(bound.completeness, abs=2e-4)
    assert measured["overcut_fraction"] == pytest.approx(bound.overcut_fraction, abs=2e-4)
    assert measured["critical_mm3"] == 0.0


def test_monotone_in_the_budget_and_the_pitch():
    x, y, reach = _slab(size_mm=2.4, depth_mm=0.8, spacing_mm=0.2, half_mm=3.0)
    bounds = superposition_bounds(x, y, reach, BEAM, budgets=(0.0, 0.005, 0.01, 0.05), pitch=0.4 * MM)
    values = [b.completeness for b in bounds]
    assert all(b - a >= -1e-9 for a, b in zip(values, values[1:]))
    assert values[-1] > values[0] + 0.01
    assert all(b.overcut_fraction <= b.budget + 1e-9 for b in bounds)
    finer = superposition_bound(x, y, reach, BEAM, budget=0.01, pitch=0.2 * MM)  # holds the 0.4 mm lattice
    assert finer.completeness >= values[2] - 1e-9


def test_critical_tissue_is_never_cut():
    x, y, reach = _slab(size_mm=2.4, depth_mm=0.8, spacing_mm=0.2, half_mm=3.0)
    critical = np.full(reach.shape, np.nan)
    critical[:, : len(x) // 2] = 0.5 * MM  # a structure 0.5 mm deep under the slab's left half
    free = superposition_bound(x, y, reach, BEAM, budget=0.05, pitch=0.4 * MM)
    bound = superposition_bound(x, y, reach, BEAM, budget=0.05, pitch=0.4 * MM, critical_depth=critical)
    pad = (len(bound.x) - len(x)) // 2
    inner = bound.cut[pad: pad + len(y), pad: pad + len(x)]
    assert (inner[:, : len(x) // 2] <= 0.5 * MM + 1e-9).all()
    assert free.cut[pad: pad + len(y), pad: pad + len(x)][:, : len(x) // 2].max() > 0.5 * MM
    assert bound.completeness <= free.completeness + 1e-9


@pytest.mark.parametrize("options, word", [
    ({"budget": -0.01}, "budget"), ({"pitch": 0.0}, "pitch"), ({"pitch": -1e-4}, "pitch"),
    ({"stride": 0}, "stride"), ({"cutoff": 1.5}, "cutoff"), ({"max_nonzeros": 10}, "max_nonzeros"),
    ({"budget": np.inf}, "budget"), ({"pitch": np.inf}, "pitch"), ({"pitch": np.nan}, "pitch"),
    ({"stride": np.inf}, "stride"), ({"stride": np.nan}, "stride"), ({"stride": 1.5}, "stride"),
    ({"method": "simplex"}, "method"), ({"max_nonzeros": np.nan}, "max_nonzeros"),
    ({"pitch": 1e-9}, "lattice"),  # about 1e13 centres: refused before the lattice is allocated
])
def test_bad_input_raises(options, word):
    x, y, reach = _slab()
    with pytest.raises(ParameterError, match=word):
        superposition_bound(x, y, reach, BEAM, **options)


def test_uneven_columns_and_negative_critical_depths_are_named():
    x, y, reach = _slab()
    uneven = x.copy()
    uneven[1:] += 0.3 * (x[1] - x[0])  # one wide first step
    with pytest.raises(ParameterError, match="evenly spaced"):
        superposition_bound(uneven, y, reach, BEAM)
    with pytest.raises(ParameterError, match="critical_depth"):
        superposition_bound(x, y, reach, BEAM, critical_depth=np.full(reach.shape, -1e-4))


def test_empty_target_raises():
    x, y, reach = _slab()
    with pytest.raises(ParameterError, match="empty target"):
        superposition_bound(x, y, np.zeros_like(reach), BEAM)
