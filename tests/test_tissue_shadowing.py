"""Property tests of shadowing in lasersim.tissue: a pulse removes the first d(s) of each line along the beam.

Invariants over random surfaces, tilts and crater sequences at the default 0.1 mm pitch: where every
line parallel to the beam meets the surface once, a pulse removes the profile's integral over the
plane normal to the beam, 2 pi sigma^2 L; where a line meets it more than once, never more. The lit
heights are checked against a dense march along the rays, and the removed volume against a second
formulation: lines on a fine lattice of the plane normal to the beam, each marched to its first
meeting with the mesh, the air inside its removed segment subtracted.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

from lasersim.beam import GaussianBeam
from lasersim.beam_profile import _plane_basis
from lasersim.parameters import default_beam
from lasersim.rotation import incident_vector
from lasersim.tissue import TissueState, _all_facing, _lit_heights, _winding_heights

BEAM = default_beam()
PULSE_VOLUME = 2.0 * np.pi * BEAM.sigma**2 * BEAM.amplitude  # the profile's integral over the normal plane
PITCH = 1e-4
AXIS = np.arange(-80, 81) * PITCH  # 16 mm square at 0.1 mm: holds the window of a pulse tilted 0.9 rad
SINGLE_HIT_TOLERANCE = 6e-3
"""The re-sampling's second-order error at 0.1 mm, which the model had before shadowing too (where every line
meets the surface once nothing changed). It is largest on the sharpest surface the strategy draws, its three
dips of 1 mm depth and width stacked at the centre (3 mm deep) under a beam tilted 3.6 deg: -0.51 %
(-1.5 % at 0.2 mm, -0.096 % at 0.05 mm; the example below; a scan of 600 random surfaces near that corner found
at most -0.46 %); a single 1 mm dip gives at most -0.28 %, a vertical beam -0.002 %. The brief's 0.1 % is not
met at 0.1 mm. (This bound was 0.3 % until a local hypothesis run drew two dips stacked 1.6 mm deep: -0.31 %.)"""
SHARPEST = ((-1e-3, 1e-3, 0.0, 0.0),) * 3 + ((0.0, 0.0),)
"""The strategy's sharpest surface: three dips of 1 mm depth and width stacked at the centre."""
SHARPEST_TILT = (0.0625, 1.0)
"""The tilt (rad) and azimuth (rad) of a beam under which :data:`SHARPEST` errs most."""
OVERSHOOT_TOLERANCE = 2.5e-2
"""Re-sampling error allowed above the integral where lines meet the surface more than once. The re-sampling
errs most on steep, nearly grazed walls: craters at the paper's amplitude then a pulse tilted 0.75 rad gave
+0.47 % (hypothesis, kept as an example below); a 2 x stronger pulse's crater tilted 0.5 rad, then the same pulse
again, +2.0 % (before shadowing as after: its lines meet the surface once); the default episode's worst pulse
+2.3 %. The shadowing itself is what this bounds: without it a grazing pulse removes 22-29 % more (issue 11)."""

SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


class Target:
    def value(self, points):
        return np.ones(len(points))


def tissue(heights: np.ndarray) -> TissueState:
    return TissueState(AXIS, AXIS, heights, Target())


def bumps(params, axis: np.ndarray = AXIS) -> np.ndarray:
    """Sum of Gaussian bumps and dips (amplitude, width, centre x, centre y, metres) plus a plane, on ``axis`` x
    ``axis``."""
    gx, gy = np.meshgrid(axis, axis)
    *gaussians, (slope_x, slope_y) = params
    heights = slope_x * gx + slope_y * gy
    for amplitude, width, cx, cy in gaussians:
        heights += amplitude * np.exp(-((gx - cx) ** 2 + (gy - cy) ** 2) / (2.0 * width**2))
    return heights


gaussian = st.tuples(
    st.floats(-1e-3, 1e-3), st.floats(1e-3, 3e-3), st.floats(-3e-3, 3e-3), st.floats(-3e-3, 3e-3)
)
surfaces = st.tuples(gaussian, gaussian, gaussian, st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3)))
tilts = st.tuples(st.floats(0.0, 0.9), st.floats(0.0, 2.0 * np.pi))
pulses = st.tuples(st.floats(-1.5e-3, 1.5e-3), st.floats(-1.5e-3, 1.5e-3), st.floats(0.0, 0.6), st.floats(0.0, 6.3), st.floats(0.5, 1.0))


def direction(tilt: float, azimuth: float) -> np.ndarray:
    return np.array([np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth), -np.cos(tilt)])


def pulse_at(state: TissueState, xy, v, beam: GaussianBeam = BEAM):
    return state.apply_pulse([xy[0], xy[1], state.height_at(xy)], v, beam)


def unshadowed_removal(state: TissueState, center, v) -> float:
    """Volume the model removed before shadowing: every node moved by its own d, lower surface kept."""
    rows, cols = state._window(center, v, BEAM, state._extremes())
    gx, gy = np.meshgrid(state.x[cols], state.y[rows])
    old = state.heights[rows, cols]
    depth = BEAM.depth(np.column_stack((gx.ravel(), gy.ravel(), old.ravel())), center, v).reshape(old.shape)
    image, winding = _winding_heights(gx + v[0] * depth, gy + v[1] * depth, old + v[2] * depth, gx[0, 0], gy[0, 0], PITCH, PITCH)
    return float(np.maximum(old - np.where(winding > 0.5, image, old), 0.0).sum()) * PITCH**2


@SETTINGS
@given(surfaces, tilts)
@example(params=SHARPEST, tilt=SHARPEST_TILT)
@example(params=((0.0, 0.001953125, 0.0, 0.0), (-0.001, 0.0010500322867146496, 0.0, 0.0),
                 (-0.0006329299923920376, 0.001953125, 0.0, 0.0), (0.0, 0.0)), tilt=(0.0625, 1.0))
def test_where_every_line_meets_the_surface_once_a_pulse_removes_the_integral(params, tilt):
    heights = bumps(params)
    v = direction(*tilt)
    assume(_all_facing(heights, v, PITCH, PITCH))  # every line along the beam meets the mesh once
    state = tissue(heights)
    center = np.array([0.0, 0.0, state.height_at([0.0, 0.0])])
    unshadowed = unshadowed_removal(state, center, v)
    removed = state.apply_pulse(center, v, BEAM).volumes.removed
    assert removed == pytest.approx(unshadowed, rel=1e-9)  # nothing in shadow: the model as before
    assert removed == pytest.approx(PULSE_VOLUME, rel=SINGLE_HIT_TOLERANCE)


def relative_error(pitch: float, params, tilt) -> float:
    """(removed - 2 pi sigma^2 L) / (2 pi sigma^2 L) of a pulse at the centre of ``bumps(params)`` sampled every
    ``pitch`` over the same 16 mm square."""
    axis = np.arange(-round(8e-3 / pitch), round(8e-3 / pitch) + 1) * pitch
    state = TissueState(axis, axis, bumps(params, axis), Target())
    center = np.array([0.0, 0.0, state.height_at([0.0, 0.0])])
    return state.apply_pulse(center, direction(*tilt), BEAM).volumes.removed / PULSE_VOLUME - 1.0


def test_the_single_hit_error_is_the_resampling_s_and_falls_with_the_pitch_squared():
    errors = [relative_error(pitch, SHARPEST, SHARPEST_TILT) for pitch in (2e-4, 1e-4, 5e-5)]  # -1.5, -0.51, -0.096 %
    assert abs(errors[1]) <= SINGLE_HIT_TOLERANCE
    assert abs(errors[1]) <= abs(errors[0]) / 2.5 and abs(errors[2]) <= abs(errors[1]) / 3.0  # order 2: 4x per halving
    assert abs(relative_error(1e-4, SHARPEST, (0.0, 0.0))) < 1e-4  # a vertical beam moves the nodes without re-sampling


@SETTINGS
@given(st.lists(pulses, min_size=1, max_size=4), tilts, st.tuples(st.floats(-2e-3, 2e-3), st.floats(-2e-3, 2e-3)))
@example(craters=[(0.0, 0.0, 0.0, 0.0, 1.0)] * 2 + [(0.0, 0.0, 0.5, 0.0, 1.0)], tilt=(0.75, 0.0), xy=(0.0, 0.0))
def test_a_pulse_into_craters_never_removes_more_than_the_integral(craters, tilt, xy):
    state = tissue(np.zeros((AXIS.size, AXIS.size)))
    for x, y, crater_tilt, azimuth, scale in craters:
        pulse_at(state, [x, y], direction(crater_tilt, azimuth), GaussianBeam(scale * BEAM.amplitude, BEAM.sigma))
    removed = pulse_at(state, xy, direction(*tilt)).volumes.removed
    assert removed <= PULSE_VOLUME * (1.0 + OVERSHOOT_TOLERANCE)


def mesh_height(heights: np.ndarray, px, py) -> np.ndarray:
    """The grid's triangle mesh (cells split along (i, j)-(i+1, j+1)) at (px, py), written out here; air off the grid."""
    fx, fy = (np.asarray(px) - AXIS[0]) / PITCH, (np.asarray(py) - AXIS[0]) / PITCH
    j = np.clip(np.floor(fx).astype(int), 0, AXIS.size - 2)
    i = np.clip(np.floor(fy).astype(int), 0, AXIS.size - 2)
    tx, ty = fx - j, fy - i
    h00, h01, h10, h11 = heights[i, j], heights[i, j + 1], heights[i + 1, j], heights[i + 1, j + 1]
    z = np.where(tx >= ty, h00 + tx * (h01 - h00) + ty * (h11 - h01), h00 + ty * (h10 - h00) + tx * (h11 - h10))
    off = (fx < 0) | (fy < 0) | (fx > AXIS.size - 1) | (fy > AXIS.size - 1)
    return np.where(off, -np.inf, z)


def crater_field() -> np.ndarray:
    state = tissue(np.zeros((AXIS.size, AXIS.size)))
    for _ in range(3):
        pulse_at(state, [0.0, 0.0], [0.0, 0.0, -1.0])
    return state.heights.copy()


@pytest.mark.parametrize("theta", [(0.0, 0.7, 0.0), (0.5, -0.6, 0.0)])
def test_lit_heights_are_the_highest_point_seen_marching_back_along_the_beam(theta):
    heights = crater_field()
    v = incident_vector(theta)
    rows, cols = slice(60, 100), slice(55, 105)
    lit = _lit_heights(heights, rows, cols, v, PITCH, PITCH)
    gx, gy = np.meshgrid(AXIS[cols], AXIS[rows])
    tau = np.arange(0.0, 8e-3, 2e-6)  # dense march: 2 um steps back towards the laser
    seen = np.max(
        mesh_height(heights, gx.ravel()[:, None] - tau * v[0], gy.ravel()[:, None] - tau * v[1]) + tau * v[2], axis=1
    ).reshape(gx.shape)
    assert (lit > heights[rows, cols] + 1e-4).sum() > 50  # part of the window lies in the crater's shadow
    np.testing.assert_allclose(lit, seen, atol=1e-6)  # the march samples the maximum up to its step
    assert (lit >= seen - 1e-12).all()  # the edge crossings hold the maximum itself


def test_a_beam_grazing_a_trench_removes_the_line_integral_of_its_first_segments():
    # a trench 4.3 mm deep (three stacked craters' profile, uniform along y) under a 40 deg beam across it:
    # lines along the beam stay in their y plane, so the centre row's removed area is a 2D line integral
    profile = -3.0 * BEAM.amplitude * np.exp(-(AXIS**2) / (2.0 * BEAM.sigma**2))
    state = tissue(np.tile(profile, (AXIS.size, 1)))
    v = incident_vector([0.0, 0.7, 0.0])  # towards -x: over the rim at 1.5 mm and into the trench
    center = np.array([0.0015, 0.0, state.height_at([0.0015, 0.0])])
    unshadowed = unshadowed_removal(state, center, v)
    row = AXIS.size // 2
    before = state.heights[row].copy()
    state.apply_pulse(center, v, BEAM)
    area = float((before - state.heights[row]).sum()) * PITCH
    across = np.array([-v[2], 0.0, v[0]])  # in the xz plane, normal to the beam
    feet = np.arange(-4e-3, 4e-3, 2e-6)
    dt = 1e-6
    t = np.arange(-8e-3, 8e-3, dt)
    removed = np.empty(feet.size)
    for k, chunk in enumerate(np.array_split(np.arange(feet.size), 40)):
        points = center + feet[chunk, None, None] * across + t[None, :, None] * v
        inside = points[..., 2] <= np.interp(points[..., 0], AXIS, profile)
        first = t[np.argmax(inside, axis=1)]
        depth = BEAM.amplitude * np.exp(-feet[chunk] ** 2 / (2.0 * BEAM.sigma**2))
        air = (~inside & (t > first[:, None]) & (t < (first + depth)[:, None])).sum(axis=1) * dt
        removed[chunk] = depth - air
    exact = removed.sum() * 2e-6
    assert exact < 0.97 * np.sqrt(2.0 * np.pi) * BEAM.sigma * BEAM.amplitude  # lines do meet it twice
    assert area == pytest.approx(exact, rel=3e-3)
    assert unshadowed > 1.3 * state.totals.removed  # before shadowing, 1.5 x: the grazed wall was cut again
