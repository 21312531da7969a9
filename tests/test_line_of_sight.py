"""Tests of the line-of-sight check (lasersim.planners.line_of_sight) against a brute-force ray march."""

import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator

from lasersim.errors import ParameterError
from lasersim.planners.line_of_sight import first_hit, line_of_sight_clear
from lasersim.rotation import incident_vector

X = np.linspace(-2e-3, 2e-3, 41)
Y = np.linspace(-2e-3, 2e-3, 41)


def _surface(seed):
    rng = np.random.default_rng(seed)
    gx, gy = np.meshgrid(X, Y)
    h = 1e-3 * np.sin(gx / 2e-4 + rng.uniform(0, 6)) * np.cos(gy / 4e-4 + rng.uniform(0, 6))
    return h - 8e-4 * np.exp(-(gx**2 + gy**2) / (2 * (6e-4) ** 2))  # a crater with ridges around it


def _march(heights, center, v, step=1e-7, lift=1e-3):
    """Distance to the centre where the ray first meets the bilinear surface, by marching (the reference)."""
    surface = RegularGridInterpolator((Y, X), heights)
    t0 = (heights.max() + lift - center[2]) / -v[2]
    t = np.append(np.arange(0.0, t0, step), t0)
    p = center - t0 * v + t[:, None] * v
    inside = (p[:, 0] >= X[0]) & (p[:, 0] <= X[-1]) & (p[:, 1] >= Y[0]) & (p[:, 1] <= Y[-1])
    below = np.zeros(len(t), bool)
    below[inside] = p[inside, 2] <= surface(p[inside][:, [1, 0]]) + 1e-12
    return t0 - t[np.argmax(below)] if below.any() else 0.0


def _cases(seed, n=8):
    heights = _surface(seed)
    rng = np.random.default_rng(100 + seed)
    surface = RegularGridInterpolator((Y, X), heights)
    for _ in range(n):
        xy = rng.uniform(-1e-3, 1e-3, 2)
        center = np.array([*xy, surface([[xy[1], xy[0]]])[0]])
        yield heights, center, incident_vector(np.array([*rng.uniform(-0.8, 0.8, 2), 0.0]))


@pytest.mark.parametrize("seed", range(6))
def test_first_hit_matches_a_brute_force_march(seed):
    for heights, center, v in _cases(seed):
        assert first_hit(heights, X, Y, center, v) == pytest.approx(_march(heights, center, v), abs=2e-7)


def test_the_random_cases_hold_blocked_and_clear_beams():
    clear = [line_of_sight_clear(*case[:1], X, Y, *case[1:]) for seed in range(6) for case in _cases(seed)]
    assert 5 <= sum(clear) <= len(clear) - 5


def test_flat_surface_and_perpendicular_beams_are_always_clear():
    heights = _surface(0)
    flat = np.zeros_like(heights)
    for theta in ((0.0, 0.0, 0.0), (0.5, -0.4, 0.0)):
        assert line_of_sight_clear(flat, X, Y, np.array([1e-4, -2e-4, 0.0]), incident_vector(np.array(theta)))
    surface = RegularGridInterpolator((Y, X), heights)
    for x in np.linspace(-1e-3, 1e-3, 5):
        center = np.array([x, 3e-4, surface([[3e-4, x]])[0]])
        assert line_of_sight_clear(heights, X, Y, center, np.array([0.0, 0.0, -1.0]))


def test_a_wall_blocks_a_grazing_beam():
    heights = np.where(X[None, :] < 0.0, 1e-3, 0.0) * np.ones((len(Y), 1))
    center = np.array([2e-4, 0.0, 0.0])
    towards_wall = incident_vector(np.array([0.0, -0.7, 0.0]))  # v_x > 0: comes from the wall's side
    assert towards_wall[0] > 0
    assert not line_of_sight_clear(heights, X, Y, center, towards_wall)
    assert line_of_sight_clear(heights, X, Y, center, incident_vector(np.array([0.0, 0.7, 0.0])))


def test_an_upward_direction_is_a_named_error():
    with pytest.raises(ParameterError, match="direction"):
        first_hit(np.zeros((3, 3)), X[:3], Y[:3], np.zeros(3), np.array([0.0, 0.0, 1.0]))
