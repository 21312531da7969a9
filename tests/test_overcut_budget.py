"""Tests of the budget pass (lasersim.planners.overcut_budget)."""

import numpy as np
import pytest

from lasersim.errors import ParameterError
from lasersim.parameters import default_beam
from lasersim.planners.overcut_budget import BudgetPass

DX = 1e-4
X = np.arange(-40, 41) * DX
Y = np.arange(-35, 36) * DX
CELL = DX * DX


@pytest.fixture(scope="module")
def beam():
    return default_beam()


def _pocket(depth: float, radius: float) -> np.ndarray:
    """A floor: a narrow round pocket ``depth`` deep (a thin lesion) about a lattice node, the flat surface around it."""
    r = np.hypot(X[None, :], Y[:, None] - 1e-4)
    return np.where(r < radius, -depth * (1.0 - (r / radius) ** 2), 0.0)


def _pass(beam, floor, critical=None, **kwargs):
    settings = dict(stride=2, budget=1e-11, price=2.0, candidates=24, min_removed=1e-15, tolerance=5e-6)
    settings.update(kwargs)
    critical = np.full(floor.shape, -np.inf) if critical is None else critical
    return BudgetPass(X, Y, floor, critical, beam, **settings)


def _exact(beam, heights, floor, center, amplitude):
    """(removed, over-cut) m^3 of a perpendicular pulse, the profile evaluated on the whole grid."""
    s_sq = (X[None, :] - center[0]) ** 2 + (Y[:, None] - center[1]) ** 2
    cut = beam.with_amplitude(amplitude).radial_depth(s_sq)
    residual = np.maximum(heights - floor, 0.0)
    return CELL * np.minimum(cut, residual).sum(), CELL * np.maximum(cut - residual, 0.0).sum()


def test_the_chosen_pulse_is_the_best_trade_of_all_nodes_and_levels(beam):
    floor = _pocket(3e-4, 1.2e-3)
    heights = np.zeros_like(floor)
    lattice = floor[::2, ::2].size
    chosen = _pass(beam, floor, candidates=lattice, budget=1.0).next_pulse(heights, 1.0, beam.amplitude)
    levels = np.linspace(0.0025, 1.0, 400) * beam.amplitude
    best, best_value = None, -np.inf
    for row in range(0, len(Y), 2):
        for col in range(0, len(X), 2):
            if abs(X[col]) > 1.6e-3 or abs(Y[row] - 1e-4) > 1.6e-3:  # far nodes only over-cut
                continue
            for amplitude in levels:
                removed, over = _exact(beam, heights, floor, (X[col], Y[row]), amplitude)
                if removed - 2.0 * over > best_value:
                    best_value, best = removed - 2.0 * over, (X[col], Y[row], amplitude)
    removed, over = _exact(beam, heights, floor, chosen.center, chosen.amplitude)
    assert removed - 2.0 * over >= best_value - 1e-6 * abs(best_value)  # exact: at least the grid's best
    np.testing.assert_allclose(chosen.center, best[:2], atol=1e-12)
    assert chosen.amplitude == pytest.approx(best[2], abs=levels[1])
    assert np.array_equal(chosen.direction, [0.0, 0.0, -1.0])


def test_the_episode_keeps_within_its_budget_and_above_the_critical_floor(beam):
    """Fired until finished on a thin pocket: the over-cut (a voxel count) stays within the budget."""
    floor = _pocket(2e-4, 1.5e-3)
    critical = np.where(np.hypot(X[None, :], Y[:, None]) < 4e-4, -1.2e-4, -np.inf)
    target = CELL * np.maximum(-floor, 0.0).sum()
    budget = 0.02 * target
    budget_pass = _pass(beam, floor, critical, budget=budget)
    heights = np.zeros_like(floor)
    for _ in range(60):
        pulse = budget_pass.next_pulse(heights, 1.0, beam.amplitude)
        if pulse is None:
            break
        s_sq = (X[None, :] - pulse.center[0]) ** 2 + (Y[:, None] - pulse.center[1]) ** 2
        heights -= beam.with_amplitude(pulse.amplitude).radial_depth(s_sq)
    else:
        pytest.fail("the pass did not finish")
    over = CELL * np.maximum(floor - heights, 0.0).sum()
    assert over <= budget * (1.0 + 1e-6) + 1e-6 * target  # the kernel's support ends at 1e-6 of its peak
    assert over >= 0.9 * budget  # and spent
    assert np.all(heights >= critical - 5e-6 - 1e-12)
    removed = CELL * np.minimum(-heights, -floor).clip(0.0).sum()
    assert removed > 0.2 * target  # it bought residual with the budget (25 %)


def test_no_budget_fires_nothing(beam):
    floor = _pocket(3e-4, 1.2e-3)
    assert _pass(beam, floor, budget=0.0).next_pulse(np.zeros_like(floor), 1.0, beam.amplitude) is None


@pytest.mark.parametrize("key, value", [("budget", -1.0), ("price", -0.1), ("candidates", 0)])
def test_bad_parameters_are_named_errors(beam, key, value):
    with pytest.raises(ParameterError, match=key if key != "candidates" else "candidates"):
        _pass(beam, _pocket(3e-4, 1.2e-3), **{key: value})
