"""Tests of the crater deconvolution (lasersim.planners.deconvolution)."""

import numpy as np
import pytest

from lasersim.beam import GaussianBeam
from lasersim.errors import ParameterError
from lasersim.planners.deconvolution import CraterDeconvolution, crater_kernel

BEAM = GaussianBeam(amplitude=1.4e-3, sigma=0.65e-3)


def _direct(kernel, amplitudes):
    """sum_k a_k k(x - c_k) by explicit loops (the independent computation)."""
    m = kernel.shape[0] // 2
    out = np.zeros_like(amplitudes)
    for i, j in zip(*np.nonzero(amplitudes)):
        for di in range(-m, m + 1):
            for dj in range(-m, m + 1):
                r, c = i + di, j + dj
                if 0 <= r < out.shape[0] and 0 <= c < out.shape[1]:
                    out[r, c] += amplitudes[i, j] * kernel[di + m, dj + m]
    return out


def test_kernel_is_the_profile_per_unit_amplitude():
    kernel = crater_kernel(BEAM, 2e-4)
    m = kernel.shape[0] // 2
    assert kernel[m, m] == pytest.approx(1.0)
    assert kernel[m, m + 3] == pytest.approx(np.exp(-(6e-4) ** 2 / (2 * BEAM.sigma**2)))
    assert kernel[0, m] < 1e-6 * 1.01
    assert np.sum(kernel) * 4e-8 == pytest.approx(2 * np.pi * BEAM.sigma**2, rel=1e-3)


def test_fft_convolution_equals_the_direct_sum():
    rng = np.random.default_rng(3)
    kernel = crater_kernel(BEAM, 4e-4)
    amplitudes = np.where(rng.random((17, 13)) < 0.2, rng.random((17, 13)) * 1e-3, 0.0)
    solver = CraterDeconvolution(kernel, amplitudes.shape)
    np.testing.assert_allclose(solver.convolve(amplitudes), _direct(kernel, amplitudes), atol=1e-9)


def test_flat_target_is_reproduced():
    """A uniform thickness D: the plan's cut is D inside to 3 % (1.5 % on average, below D: over-cut costs w = 20 x)."""
    kernel = crater_kernel(BEAM, 2e-4)
    n, depth = 70, 3e-4
    wanted = np.zeros((n, n))
    wanted[10:-10, 10:-10] = depth
    solver = CraterDeconvolution(kernel, wanted.shape, overcut_weight=20.0)
    plan = solver.solve(wanted, upper=BEAM.amplitude, iterations=1500)
    cut = solver.convolve(plan)
    inner = slice(25, -25)
    np.testing.assert_allclose(cut[inner, inner], depth, rtol=0.03)
    assert np.mean(cut[inner, inner]) == pytest.approx(depth, rel=0.015)  # w = 20 keeps the ripple under D
    assert np.all(plan >= 0.0)
    assert solver.objective(plan, wanted) < solver.objective(np.zeros_like(plan), wanted) * 0.2  # the step edges stay


def test_mask_and_bounds_hold_and_warm_start_does_not_worsen():
    kernel = crater_kernel(BEAM, 2e-4)
    wanted = np.zeros((40, 40))
    wanted[12:28, 12:28] = 5e-4
    mask = np.zeros(wanted.shape, bool)
    mask[::2, ::2] = True
    solver = CraterDeconvolution(kernel, wanted.shape, allowed=mask)
    plan = solver.solve(wanted, upper=1e-4, iterations=200)
    assert np.all(plan[~mask] == 0.0) and plan.max() <= 1e-4 and plan.min() >= 0.0
    again = solver.solve(wanted, start=plan, upper=1e-4, iterations=20)
    assert solver.objective(again, wanted) <= solver.objective(plan, wanted) * (1 + 1e-6)


def test_overcut_weight_trades_residual_for_overcut():
    kernel = crater_kernel(BEAM, 2e-4)
    wanted = np.zeros((40, 40))
    wanted[15:25, 15:25] = 4e-4  # a step: no crater fits it exactly
    over = {}
    for w in (1.0, 50.0):
        solver = CraterDeconvolution(kernel, wanted.shape, overcut_weight=w)
        gap = solver.convolve(solver.solve(wanted, iterations=800)) - wanted
        over[w] = np.sum(np.maximum(gap, 0.0))
    assert over[50.0] < 0.5 * over[1.0]


def test_bad_arguments_are_named_errors():
    with pytest.raises(ParameterError, match="kernel"):
        CraterDeconvolution(np.ones((4, 4)), (5, 5))
    with pytest.raises(ParameterError, match="overcut_weight"):
        CraterDeconvolution(np.ones((3, 3)), (5, 5), overcut_weight=0.5)
    with pytest.raises(ParameterError, match="pitch"):
        crater_kernel(BEAM, 0.0)
