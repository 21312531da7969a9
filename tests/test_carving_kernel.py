"""The compiled carving kernel (lasersim.carving_kernel) gives the numpy reference's heights, bit for bit.

Random surfaces (Gaussian bumps and dips on a plane), tilts, peak depths and crater sequences at the
default 0.1 mm pitch, grazed crater walls whose lit floor rises above the surface and whose image folds,
and non-Gaussian profiles (the documented example's cosine bump, a super-Gaussian, a radial table): two
states, ``kernel="numpy"`` and ``kernel="numba"``, carve the same pulses; their heights, volumes and
damage records must be equal (the documented tolerance is 1e-12 m; the kernel keeps the reference's
operations in their order, so the test asks for equality). Each step is also checked on its own
against the reference function it replaces.
"""

from __future__ import annotations

import json
import runpy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lasersim import carving_kernel
from lasersim.beam import GaussianBeam
from lasersim.bench_model import comparison_profiles
from lasersim.parameters import default_beam
from lasersim.rotation import incident_vector
from lasersim.tissue import _QUERY_OFFSET, TissueState, _all_facing, _carving, _image_heights, _lit_heights
from test_tissue_shadowing import AXIS, PITCH, bumps, direction  # the surfaces of the shadowing properties

ROOT = Path(__file__).resolve().parents[1]
BEAM = default_beam()
CosineBump = runpy.run_path(str(ROOT / "docs" / "examples" / "custom_profile.py"))["CosineBump"]
SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])


class Plane:
    """Healthy below z = -1 mm: phi = z + 1 mm, so that volumes and damage records are booked too."""

    def value(self, points):
        return np.asarray(points)[:, 2] + 1e-3


def pair(heights: np.ndarray) -> dict[str, TissueState]:
    return {kernel: TissueState(AXIS, AXIS, heights, Plane(), kernel=kernel) for kernel in ("numpy", "numba")}


def assert_same_state(states: dict[str, TissueState]) -> None:
    reference, kernel = states["numpy"], states["numba"]
    np.testing.assert_array_equal(kernel.heights, reference.heights)
    np.testing.assert_array_equal(kernel.overcut_depth, reference.overcut_depth)
    assert kernel.totals == reference.totals


def pulse(states: dict[str, TissueState], xy, v, beam) -> None:
    for state in states.values():
        state.apply_pulse([xy[0], xy[1], state.height_at(xy)], v, beam)


gaussian = st.tuples(st.floats(-2e-3, 2e-3), st.floats(0.6e-3, 3e-3), st.floats(-3e-3, 3e-3), st.floats(-3e-3, 3e-3))
surfaces = st.tuples(gaussian, gaussian, gaussian, st.tuples(st.floats(-0.4, 0.4), st.floats(-0.4, 0.4)))
tilts = st.tuples(st.floats(0.0, 1.0), st.floats(0.0, 2.0 * np.pi))
pulses = st.tuples(
    st.floats(-2e-3, 2e-3), st.floats(-2e-3, 2e-3), st.floats(0.0, 0.9), st.floats(0.0, 2.0 * np.pi),
    st.floats(0.3, 2.5),
)


@SETTINGS
@given(surfaces, tilts, st.floats(0.3, 2.5), st.tuples(st.floats(-2e-3, 2e-3), st.floats(-2e-3, 2e-3)))
def test_one_pulse_on_a_random_surface_carves_the_same_heights(params, tilt, scale, xy):
    states = pair(bumps(params))
    pulse(states, xy, direction(*tilt), GaussianBeam(scale * BEAM.amplitude, BEAM.sigma))
    assert_same_state(states)


@SETTINGS
@given(st.lists(pulses, min_size=2, max_size=6))
def test_crater_sequences_carve_the_same_heights_after_every_pulse(craters):
    states = pair(np.zeros((AXIS.size, AXIS.size)))
    for x, y, tilt, azimuth, scale in craters:
        pulse(states, [x, y], direction(tilt, azimuth), GaussianBeam(scale * BEAM.amplitude, BEAM.sigma))
        assert_same_state(states)


def trench_states() -> dict[str, TissueState]:
    """Three stacked craters at the origin: a pit 4.3 mm deep whose walls a tilted beam grazes."""
    states = pair(np.zeros((AXIS.size, AXIS.size)))
    for _ in range(3):
        pulse(states, [0.0, 0.0], [0.0, 0.0, -1.0], BEAM)
    return states


def flipped_triangles(ix: np.ndarray, iy: np.ndarray) -> int:
    """Image triangles (cells split along (i, j)-(i+1, j+1)) whose orientation the map reversed: the image folds."""
    ax, ay = ix[:-1, :-1], iy[:-1, :-1]
    lower = (ix[:-1, 1:] - ax) * (iy[1:, 1:] - ay) - (iy[:-1, 1:] - ay) * (ix[1:, 1:] - ax)
    upper = (ix[1:, 1:] - ax) * (iy[1:, :-1] - ay) - (iy[1:, 1:] - ay) * (ix[1:, :-1] - ax)
    return int((lower < 0.0).sum() + (upper < 0.0).sum())


@pytest.mark.parametrize("theta", [(0.0, 0.7, 0.0), (0.5, -0.6, 0.0), (0.9, 0.3, 0.0), (0.0, 1.0, 0.0)])
def test_a_pulse_grazing_a_pit_is_shadowed_folds_and_carves_the_same_heights(theta):
    states = trench_states()
    v, beam = incident_vector(theta), GaussianBeam(2.0 * BEAM.amplitude, BEAM.sigma)
    center = np.array([1.2e-3, 0.4e-3, states["numpy"].height_at([1.2e-3, 0.4e-3])])
    heights = states["numpy"].heights.copy()
    (rows, cols), _ = states["numpy"].carve(center, v, beam)
    lit = {kernel: _lit_heights(heights, rows, cols, v, PITCH, PITCH, _carving(kernel)) for kernel in states}
    old = np.ascontiguousarray(heights[rows, cols])
    assert (lit["numpy"] > old + 1e-4).sum() > 50  # part of the window lies in the pit's shadow
    np.testing.assert_array_equal(lit["numba"], lit["numpy"])
    xs, ys = AXIS[cols], AXIS[rows]
    gx, gy = np.meshgrid(xs, ys)
    floor = lit["numpy"]
    depth = beam.depth(np.column_stack((gx.ravel(), gy.ravel(), floor.ravel())), center, v).reshape(old.shape)
    assert flipped_triangles(gx + v[0] * depth, gy + v[1] * depth) > 0  # the image folds over the grazed wall
    reference = _image_heights(xs, ys, floor, depth, v, old, PITCH, PITCH, _QUERY_OFFSET)
    kernel = carving_kernel.image_heights(xs, ys, floor, depth, v, old, PITCH, PITCH, _QUERY_OFFSET)
    np.testing.assert_array_equal(kernel, reference)
    assert (reference < old - 1e-4).any() and (reference <= old).all()
    for state in states.values():
        state.apply_pulse(center, v, beam)
    assert_same_state(states)


@SETTINGS
@given(surfaces, tilts)
def test_the_facing_test_agrees(params, tilt):
    heights = bumps(params)
    v = direction(*tilt)
    assert carving_kernel.all_facing(heights, v, PITCH, PITCH) == _all_facing(heights, v, PITCH, PITCH)


def test_the_facing_tests_bound_agrees_at_its_edges():
    """The gentle-row bound (no division) and the triangle-by-triangle test give the reference's answer where the bound
    is tight: planes falling against the beam along both axes (every triangle's test at v_z times the plane's factor),
    factors just under, at and over the bound's 1 - 1e-6 and the facing limit 1, unequal spacings; a cavity in a gentle
    plane (rows on either path); NaN and infinite heights; a vertical beam, one that does not point down; and inputs
    outside the bound's domain (a NaN spacing, a subnormal rate or bound, a beam longer than 1, v_z = -inf)."""
    rng = np.random.default_rng(7)
    factors = [0.5, 1.0 - 2e-6, 1.0 - 1e-6, 1.0 - 5e-7, 1.0 - 1e-9, 1.0, 1.0 + 5e-7, 2.0]
    for case in range(400):
        v = direction(rng.uniform(0.01, 1.4), rng.uniform(0.0, 2.0 * np.pi))
        dx, dy = PITCH * rng.uniform(0.5, 2.0), PITCH * rng.uniform(0.5, 2.0)
        rate = abs(v[0]) / dx + abs(v[1]) / dy
        step = -v[2] / rate * factors[case % len(factors)]
        m, n = int(rng.integers(2, 9)), int(rng.integers(2, 9))
        i, j = np.mgrid[:m, :n]
        heights = rng.uniform(-1e-3, 1e-3) - np.sign(v[0]) * step * j - np.sign(v[1]) * step * i
        if case % 3 == 0:  # a steep pit in the plane: its rows take the triangle test
            heights[m // 2, n // 2] -= 10 * step
        assert carving_kernel.all_facing(heights, v, dx, dy) == _all_facing(heights, v, dx, dy)
    flat = np.zeros((5, 6))
    for v in (np.array([0.0, 0.0, -1.0]), np.array([0.6, 0.0, -0.8]), np.array([0.0, 0.0, 1.0]), direction(0.3, 1.0)):
        for bad in (np.nan, np.inf, -np.inf, 1e308):
            heights = flat.copy()
            heights[2, 3], heights[2, 2] = bad, -1e308
            with np.errstate(over="ignore", invalid="ignore"):  # the reference's inf - inf and inf * 0
                assert carving_kernel.all_facing(heights, v, PITCH, PITCH) == _all_facing(heights, v, PITCH, PITCH)
        assert carving_kernel.all_facing(flat, v, PITCH, PITCH) == _all_facing(flat, v, PITCH, PITCH)
    subnormal_v = np.array([0.8402902223567764, 0.5421368297870928, -8.327133092953983e-299])
    step = 1544 * 5e-324 - 5e-324
    outside = [
        (np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([0.0, 0.0, -1.0]), np.nan, PITCH),
        (np.array([[0.0, -0.999], [0.0, -0.999]]) * 1e-290 / 1e-300 * 1e-300 / 1.45, np.array([1e-300, 0.0, -1e-290]),
         (1e-300 / 5e-324) / 1.45, PITCH),
        (np.array([[0.0, -1.7e308], [0.0, -1.7e308]]), np.array([10.0, 0.0, -1e308]), 1e10, 1e10),
        (flat, np.array([0.0, 0.0, -np.inf]), PITCH, PITCH),
        (np.array([[0.0, -step], [-step, -2 * step]]), subnormal_v, 1.2660787879055918e-22, 1.2660787879055918e-22),
    ]
    for heights, v, dx, dy in outside:
        with np.errstate(over="ignore", invalid="ignore"):
            assert carving_kernel.all_facing(heights, v, dx, dy) == _all_facing(heights, v, dx, dy)


def padded_facing(heights, rows, cols, v, highest) -> bool | None:
    """Whether every triangle the window's rays can pass faces the beam (tissue._lit_heights' padded neighbourhood and
    the reference's test); None when the rays' length is not positive (nothing to test)."""
    length = (highest - heights[rows, cols].min()) / -v[2]
    if length <= 0.0:
        return None
    pad_x, pad_y = (int(np.ceil(length * abs(v[k] / PITCH))) + 2 for k in (0, 1))
    m, n = heights.shape
    near = heights[max(rows.start - pad_y, 0):min(rows.stop + pad_y, m), max(cols.start - pad_x, 0):min(cols.stop + pad_x, n)]
    return _all_facing(near, v, PITCH, PITCH)


@pytest.mark.parametrize("theta", [(0.0, 0.7, 0.0), (0.5, -0.6, 0.0), (0.05, 0.02, 0.0), (0.0, 1.0, 0.0)])
def test_the_facing_floor_takes_the_references_first_steps(theta):
    # compiled: the window's rays' reach, the padded facing test in place and the lit floor's copy in one call
    v = incident_vector(theta)
    pit = trench_states()["numpy"].heights
    flat = np.zeros_like(pit)
    tall = pit.copy()
    tall[0, 0] = 1e5  # rays reaching over 1e7 cells: left to the caller
    states = set()
    for heights in (pit, flat, tall):
        highest = float(heights.max())
        for rows, cols in [(slice(60, 100), slice(60, 100)), (slice(0, 30), slice(131, 161)),
                           (slice(70, 75), slice(0, 12)), (slice(100, 160), slice(20, 40)),
                           (slice(60, 64), slice(0, heights.shape[1])), (slice(80, 81), slice(60, 100))]:  # contiguous
            state, lit = carving_kernel.facing_floor(heights, rows.start, rows.stop, cols.start, cols.stop, v, PITCH,
                                                     PITCH, highest)
            states.add(state)
            if heights is tall:
                assert state == 2
                continue
            facing = padded_facing(heights, rows, cols, v, highest)
            assert state == (1 if facing is False else 0)
            if state == 0:  # nothing in shadow: the lit floor is the window's heights, a copy
                reference = _lit_heights(heights, rows, cols, v, PITCH, PITCH, extremes=(heights.min(), highest))
                np.testing.assert_array_equal(lit, reference)
                assert lit.flags.c_contiguous and not np.shares_memory(lit, heights)
    assert states == ({0, 2} if theta[0] == 0.05 else {0, 1, 2})  # the pit's walls shadow the tilted beams


def moved_within(reach: float, seed: int, v: np.ndarray) -> tuple:
    """image_heights' arguments for a 24 x 24 window whose nodes move up to ``reach`` cells, at random per node
    (folds wherever neighbours move apart), a tenth of them by about the query offset, a tenth not at all."""
    rng = np.random.default_rng(seed)
    xs, ys = AXIS[:24], AXIS[3:27]
    old = rng.uniform(-2e-4, 0.0, (24, 24))
    lit = old + np.where(rng.random((24, 24)) < 0.2, rng.uniform(0.0, 1e-4, (24, 24)), 0.0)
    cells = rng.uniform(0.0, reach, (24, 24))
    cells[rng.random((24, 24)) < 0.1] = _QUERY_OFFSET[0] * rng.uniform(0.5, 1.5)
    cells[rng.random((24, 24)) < 0.1] = 0.0
    cells[0, 0] = reach  # the farthest node
    depth = cells * PITCH / np.abs(v[:2]).max()
    return xs, ys, lit, depth, v, old, PITCH, PITCH, _QUERY_OFFSET


def image_offsets(xs, ys, lit, depth, v, old, dx, dy, query_offset) -> np.ndarray:
    """How far each moved node lies from its own node along x and y, cells (the query grid's units, as the kernel)."""
    gx, gy = np.meshgrid(xs, ys)
    fx = (gx + v[0] * depth - (xs[0] + query_offset[0] * dx)) / dx - np.arange(xs.size)
    fy = (gy + v[1] * depth - (ys[0] + query_offset[1] * dy)) / dy - np.arange(ys.size)[:, None]
    return np.maximum(np.abs(fx), np.abs(fy))


@pytest.mark.parametrize("reach", [0.05, 0.5, 0.999, 1.001, 1.5])
@pytest.mark.parametrize("theta", [(0.0, 0.3, 0.0), (0.4, -0.2, 0.0), (-0.3, 0.0, 0.0), (0.2, 0.2, 0.0)])
def test_near_nodes_and_far_ones_resample_the_same_heights(reach, theta):
    # nodes each less than a cell from their own take the node-by-node path (image_heights' docstring), the
    # others the triangles': both give the reference's heights, on either side of the bound
    v = incident_vector(theta)
    for seed in range(4):
        args = moved_within(reach, seed, v)
        offsets = image_offsets(*args)
        assert (offsets.max() < 1.0) == (reach < 1.0)  # the bound holds exactly when the reach is under a cell
        reference = _image_heights(*args)
        np.testing.assert_array_equal(carving_kernel.image_heights(*args), reference)
        assert (reference < args[5]).sum() > 50  # many nodes carved
    if reach < 1.0:  # the near path, and the triangles' path on the same nodes, each the reference's
        xs, ys, lit, depth, v, old, dx, dy, (ox, oy) = args
        gx, gy = np.meshgrid(xs, ys)
        X, Y, Z = gx + v[0] * depth, gy + v[1] * depth, lit + v[2] * depth
        fx, fy = (X - (xs[0] + ox * dx)) / dx, (Y - (ys[0] + oy * dy)) / dy
        col, row = np.arange(xs.size), np.arange(ys.size)[:, None]
        flags = ((fx <= col) * 1 + (fx >= col) * 2 + (fy <= row) * 4 + (fy >= row) * 8).astype(np.uint8)
        qx0, qy0 = xs[0] + ox * dx, ys[0] + oy * dy
        np.testing.assert_array_equal(carving_kernel._near_heights(X, Y, Z, flags, old, qx0, qy0, dx, dy), reference)
        ranges = (np.ceil(fx).astype(np.int64), np.floor(fx).astype(np.int64), np.ceil(fy).astype(np.int64),
                  np.floor(fy).astype(np.int64))
        np.testing.assert_array_equal(carving_kernel._triangle_heights(X, Y, Z, *ranges, old, qx0, qy0, dx, dy),
                                      reference)


@pytest.mark.parametrize("name", ["cosine_bump", "super_gaussian", "radial"])
def test_non_gaussian_profiles_carve_the_same_heights(name):
    # the depths come from the profile's own numpy method under both kernels: the seam holds for any profile
    profiles = comparison_profiles(BEAM)
    profiles["cosine_bump"] = CosineBump(BEAM.amplitude, 2.5 * BEAM.sigma)
    profile = profiles[name]
    states = pair(np.zeros((AXIS.size, AXIS.size)))
    rng = np.random.default_rng(3)
    for _ in range(8):
        xy = rng.uniform(-1.5e-3, 1.5e-3, 2)
        pulse(states, xy, direction(rng.uniform(0.0, 0.8), rng.uniform(0.0, 2.0 * np.pi)),
              profile.with_amplitude(rng.uniform(0.5, 2.0) * profile.amplitude))
        assert_same_state(states)
    assert states["numpy"].heights.min() < -2.0 * BEAM.amplitude  # the craters stack: later pulses graze walls


def test_the_kernel_is_deterministic_run_to_run():
    runs = []
    for _ in range(2):
        state = trench_states()["numba"]
        for theta in ([0.0, 0.7, 0.0], [0.4, -0.5, 0.0]):
            state.apply_pulse([1e-3, 0.0, state.height_at([1e-3, 0.0])], incident_vector(theta), BEAM)
        runs.append(state.heights.copy())
    np.testing.assert_array_equal(runs[0], runs[1])


def test_numba_is_imported_on_the_first_pulse_not_on_import():
    code = (
        "import json, sys\nimport numpy as np\nimport lasersim\nfrom lasersim import TissueState, default_beam\n"
        "class F:\n    def value(self, p): return np.ones(len(p))\n"
        "axis = np.linspace(-3e-3, 3e-3, 61)\nloaded = ['numba' in sys.modules]\n"
        "for kernel in ('numpy', 'numba'):\n"
        "    state = TissueState(axis, axis, np.zeros((61, 61)), F(), kernel=kernel)\n"
        "    state.apply_pulse([0, 0, 0], [0, 0, -1], default_beam())\n"
        "    state.apply_pulse([0, 0, 0], [0.3, 0, -0.95], default_beam())\n"
        "    loaded.append('numba' in sys.modules)\n"
        "print(json.dumps(loaded))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    # not by import lasersim; by the first pulse (the profile's compiled projections, lasersim.projection_kernel,
    # whichever carving kernel: a numpy state's carving geometry stays numpy)
    assert json.loads(done.stdout.strip().splitlines()[-1]) == [False, True, True]


def test_nodes_landing_on_query_nodes_resample_the_same_heights():
    """Moves of exactly 0 or half a cell along one axis, the query grid on the nodes or halfway between: moved nodes
    exactly on a query column or row, where the near path's flags (f_x <= j, f_x >= j) decide by their equality."""
    rng = np.random.default_rng(1)
    for trial in range(400):
        m, n = rng.integers(2, 8, 2)
        v = np.array([0.6, 0.0, -0.8]) if trial % 2 else np.array([0.0, 0.6, -0.8])
        lit = rng.normal(size=(m, n)) * 0.1
        halves = rng.integers(0, 2, (m, n)) * (0.5 / 0.6)  # half a cell along the tilt, or none
        depth = np.where(rng.random((m, n)) < 0.5, halves, rng.uniform(0.0, 0.9, (m, n)))
        offset = (float(rng.choice([0.0, 0.5])), float(rng.choice([0.0, 0.5])))
        args = (np.arange(n) * 1.0, np.arange(m) * 1.0, lit, depth, v, lit + 0.05, 1.0, 1.0, offset)
        assert image_offsets(*args).max() < 1.0  # the near path
        np.testing.assert_array_equal(carving_kernel.image_heights(*args).view(np.int64),
                                      _image_heights(*args).view(np.int64))
