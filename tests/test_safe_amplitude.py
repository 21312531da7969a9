"""Tests of the safe amplitude (lasersim.planners.safe_amplitude)."""

import numpy as np
import pytest

from lasersim.beam import GaussianBeam
from lasersim.errors import ParameterError
from lasersim.planners.safe_amplitude import NEGLIGIBLE_DEPTH, safe_amplitude

BEAM = GaussianBeam(amplitude=1.4e-3, sigma=0.65e-3)


def _columns(seed=0):
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-2e-3, 2e-3, (400, 2))
    s_sq = np.sum(xy**2, axis=1)
    room = 3e-4 + 1e-3 * np.sum(xy, axis=1) ** 2 / 4e-6 + rng.uniform(0, 1e-4, 400)
    return s_sq, room


@pytest.mark.parametrize("gain", [0.8, 1.0, 1.2])
def test_bisection_equals_the_gaussian_closed_form(gain):
    s_sq, room = _columns()
    tau = 5e-6
    closed = np.min((np.maximum(room + tau, 0) + NEGLIGIBLE_DEPTH) / (gain * np.exp(-s_sq / (2 * BEAM.sigma**2))))
    a = safe_amplitude(BEAM, s_sq, room, BEAM.amplitude, gain=gain, tolerance=tau)
    assert a == pytest.approx(min(closed, BEAM.amplitude), rel=1e-9)


def test_predicted_cavity_keeps_the_margin_and_is_tight():
    s_sq, room = _columns(1)
    heights = np.zeros_like(room)
    floor = heights - room  # the floor under each column (boundary plus margin)
    a = safe_amplitude(BEAM, s_sq, room, BEAM.amplitude, tolerance=0.0)
    cavity = heights - BEAM.with_amplitude(a).radial_depth(s_sq)
    assert np.all(cavity >= floor - NEGLIGIBLE_DEPTH)
    deeper = heights - BEAM.with_amplitude(a * 1.001).radial_depth(s_sq)
    assert np.any(deeper < floor - NEGLIGIBLE_DEPTH)


def test_room_already_negative_at_the_centre_allows_nothing():
    s_sq = np.array([0.0, 1e-6])
    assert safe_amplitude(BEAM, s_sq, np.array([-1e-5, 1e-3]), BEAM.amplitude, tolerance=0.0) < 1e-8


def test_core_ignores_only_the_tails():
    s_sq = np.array([0.0, (3 * BEAM.sigma) ** 2])
    room = np.array([1e-3, 0.0])
    full = safe_amplitude(BEAM, s_sq, room, BEAM.amplitude, tolerance=0.0)
    cored = safe_amplitude(BEAM, s_sq, room, BEAM.amplitude, tolerance=0.0, core=0.05)  # exp(-4.5) = 0.011 < 0.05
    assert full < 1e-6 and cored == pytest.approx(1e-3, rel=1e-5)


def test_upper_bound_and_errors():
    s_sq, room = np.zeros(1), np.ones(1)
    assert safe_amplitude(BEAM, s_sq, room, 1e-3) == 1e-3
    for kwargs, key in (({"gain": 0.0}, "gain"), ({"core": 1.0}, "core")):
        with pytest.raises(ParameterError, match=key):
            safe_amplitude(BEAM, s_sq, room, 1e-3, **kwargs)
    with pytest.raises(ParameterError, match="upper"):
        safe_amplitude(BEAM, s_sq, room, 0.0)
