"""The compiled over-cut integral (lasersim.overcut_kernel) books the numpy reference's volumes, bit for bit.

Random signed fields (a tilted plane plus noise on an anisotropic grid, so that columns cross the boundary,
lie wholly in the target or wholly in healthy tissue, and reach outside the field's box) and random cuts:
the kernel's healthy lengths equal the reference's ``_overcut_columns``; the sign table it skips columns
with agrees with a brute-force sampling of each column; and two tissue states, ``kernel="numpy"`` and
``kernel="numba"``, carving the same pulses book the same volumes and damage.
"""

from __future__ import annotations

import numpy as np
import pytest

from lasersim import overcut_kernel
from lasersim.errors import ParameterError
from lasersim.field_kernel import field_arrays, sdf_value
from lasersim.parameters import default_beam
from lasersim.sdf import SignedDistanceField
from lasersim.tissue import TissueState

AXIS = np.linspace(-3e-3, 3e-3, 61)


def noisy_field(seed: int, tilt: float = 0.2) -> SignedDistanceField:
    """phi = -(z + 0.5 mm + tilt x) plus noise on a grid smaller than the tissue (columns outside its box)."""
    rng = np.random.default_rng(seed)
    spacing = np.array([2e-4, 3e-4, 1.5e-4])
    origin = np.array([-2.4e-3, -2.1e-3, -2e-3])
    shape = (25, 15, 16)
    x, y, z = (origin[k] + spacing[k] * np.arange(shape[k]) for k in range(3))
    gx, _, gz = np.meshgrid(x, y, z, indexing="ij")
    values = -(gz + 5e-4 + tilt * gx) + rng.normal(0.0, 3e-5, shape)
    return SignedDistanceField(values, origin, spacing)


def reference(state: TissueState, rows: slice, cols: slice, old: np.ndarray, new: np.ndarray) -> np.ndarray:
    gx, gy = np.meshgrid(state.x[cols], state.y[rows])
    changed = old - new > 0.0
    healthy = np.zeros_like(old)
    healthy[changed] = state._overcut_columns(gx[changed], gy[changed], old[changed], new[changed])
    return healthy


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("samples", [1, 2, 5])
def test_the_kernel_gives_the_reference_lengths_bit_for_bit(seed, samples):
    field = noisy_field(seed)
    state = TissueState(AXIS, AXIS, np.zeros((61, 61)), field, depth_samples=samples, kernel="numba")
    rng = np.random.default_rng(seed)
    old = rng.uniform(-1.5e-3, 3e-4, (61, 61))  # some tops above the box, most inside
    new = old - np.where(rng.random((61, 61)) < 0.1, 0.0, rng.uniform(0.0, 6e-4, (61, 61)))  # some columns uncut
    (k_pos, k_neg) = overcut_kernel.column_signs(state.x, state.y, *field_arrays(field))
    window = (slice(0, 61), slice(0, 61))
    healthy = overcut_kernel.overcut_depths(state.x, state.y, old, new, state._fractions, k_pos, k_neg,
                                            *field_arrays(field))
    expected = reference(state, *window, old, new)
    np.testing.assert_array_equal(healthy, expected)
    scratch = np.full_like(old, np.nan)  # a reused scratch: every element written
    overcut_kernel.overcut_depths_into(state.x, state.y, old, new, state._fractions, k_pos, k_neg,
                                       *field_arrays(field), scratch)
    np.testing.assert_array_equal(scratch, expected)
    cut = old - new
    assert ((expected == 0.0) & (cut > 0)).any() and ((expected == cut) & (cut > 0)).any()  # both shortcuts met
    assert ((expected > 0.0) & (expected < cut)).any()  # and columns across the boundary


def test_cuts_below_the_box_over_a_healthy_lowest_node_are_wholly_healthy():
    # the field flipped (healthy below z = -0.5 mm, as under a lesion): cuts below the box, beside it and across its
    # bottom take the whole length where the box's lowest node is healthy, the reference's lengths
    base = noisy_field(1)
    field = SignedDistanceField(-base.values, base.origin, base.spacing)
    state = TissueState(AXIS, AXIS, np.zeros((61, 61)), field, depth_samples=2, kernel="numba")
    rng = np.random.default_rng(5)
    old = rng.uniform(-2.8e-3, 0.0, (61, 61))  # the box spans z from -2 mm to 0.25 mm
    new = old - rng.uniform(1e-7, 6e-4, (61, 61))
    arrays = field_arrays(field)
    healthy = overcut_kernel.overcut_depths(state.x, state.y, old, new, state._fractions,
                                            *overcut_kernel.column_signs(state.x, state.y, *arrays), *arrays)
    expected = reference(state, slice(0, 61), slice(0, 61), old, new)
    np.testing.assert_array_equal(healthy, expected)
    below = old < base.origin[2]
    assert below.sum() > 500 and (expected[below] == (old - new)[below]).all()  # wholly healthy
    assert ((expected > 0.0) & (expected < old - new)).any()  # columns across the boundary sampled


def test_the_sign_table_agrees_with_each_column_sampled_at_its_nodes():
    field = noisy_field(7)
    values, origin, inverse, spacing = field_arrays(field)
    k_pos, k_neg = overcut_kernel.column_signs(AXIS, AXIS, values, origin, inverse, spacing)
    nz = values.shape[2]
    for r, c in np.random.default_rng(0).integers(0, 61, (200, 2)):
        profile = np.array([sdf_value(values, origin, inverse, spacing, AXIS[c], AXIS[r], origin[2] + m * spacing[2])
                            for m in range(nz)])
        above = profile > overcut_kernel.SIGN_MARGIN
        below = profile < -overcut_kernel.SIGN_MARGIN
        expect_pos = nz - np.argmin(above[::-1]) if not above.all() else 0
        expect_neg = np.argmin(below) - 1 if not below.all() else nz - 1
        assert k_pos[r, c] == expect_pos and k_neg[r, c] == expect_neg


def test_states_with_either_kernel_book_the_same_volumes_and_damage():
    field = noisy_field(3, tilt=0.4)
    states = {kernel: TissueState(AXIS, AXIS, np.zeros((61, 61)), field, kernel=kernel)
              for kernel in ("numpy", "numba")}
    beam = default_beam()
    rng = np.random.default_rng(2)
    for _ in range(25):
        xy = rng.uniform(-2e-3, 2e-3, 2)
        tilt, azimuth = rng.uniform(0.0, 0.6), rng.uniform(0.0, 2.0 * np.pi)
        v = [np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth), -np.cos(tilt)]
        results = [s.apply_pulse([*xy, s.height_at(xy)], v, beam) for s in states.values()]
        assert results[0].volumes == results[1].volumes
        np.testing.assert_array_equal(results[0].overcut_depth, results[1].overcut_depth)
    reference_state, kernel_state = states["numpy"], states["numba"]
    assert kernel_state.totals == reference_state.totals and reference_state.totals.overcut > 0.0
    np.testing.assert_array_equal(kernel_state.heights, reference_state.heights)
    np.testing.assert_array_equal(kernel_state.overcut_depth, reference_state.overcut_depth)


def test_a_window_of_the_grids_gives_the_window_views_lengths():
    # overcut_window reads the window (rows 7.., cols 11..) of whole grids in place: the lengths of the views
    field = noisy_field(2)
    state = TissueState(AXIS, AXIS, np.zeros((61, 61)), field, depth_samples=2, kernel="numba")
    rng = np.random.default_rng(4)
    arrays = field_arrays(field)
    k_pos, k_neg = overcut_kernel.column_signs(state.x, state.y, *arrays)
    old = rng.uniform(-1.5e-3, 3e-4, (61, 61))
    rows, cols = slice(7, 50), slice(11, 40)
    new = old[rows, cols] - rng.uniform(0.0, 6e-4, (43, 29))
    healthy = np.full((43, 29), np.nan)
    overcut_kernel.overcut_window(state.x[cols], state.y[rows], old, 7, 11, new, state._fractions, k_pos, k_neg,
                                  *arrays, healthy)
    np.testing.assert_array_equal(healthy, reference(state, rows, cols, old[rows, cols], new))


@pytest.mark.parametrize("samples", [1, 2, 4])
def test_cuts_ending_at_the_nodes_next_to_a_sign_change_give_the_reference_lengths(samples):
    # a field whose sign flips between two z nodes in every column (target above, healthy below): cuts whose ends
    # lie on, an ulp either side of and between the nodes around the flip, where the samples' own cells decide
    spacing = np.array([2e-4, 3e-4, 1e-4])
    origin = np.array([-3.2e-3, -3.2e-3, -1.6e-3])
    shape = (33, 23, 17)
    z = origin[2] + spacing[2] * np.arange(shape[2])
    values = np.broadcast_to(z - z[8] - 0.5e-4, shape).copy()  # healthy (negative) below the flip at z[8] + 0.05 mm
    field = SignedDistanceField(values, origin, spacing)
    state = TissueState(AXIS, AXIS, np.zeros((61, 61)), field, depth_samples=samples, kernel="numba")
    arrays = field_arrays(field)
    k_pos, k_neg = overcut_kernel.column_signs(state.x, state.y, *arrays)
    rng = np.random.default_rng(samples)
    nodes = z[5:12]
    ends = np.concatenate([nodes, np.nextafter(nodes, -1.0), np.nextafter(nodes, 1.0), nodes[:-1] + 0.37 * spacing[2]])
    old = rng.choice(ends, (61, 61))
    new = np.minimum(old, rng.choice(ends, (61, 61)))
    healthy = overcut_kernel.overcut_depths(state.x, state.y, old, new, state._fractions, k_pos, k_neg, *arrays)
    expected = reference(state, slice(0, 61), slice(0, 61), old, new)
    np.testing.assert_array_equal(healthy, expected)
    cut = old - new
    assert ((expected == 0.0) & (cut > 0)).any() and ((expected == cut) & (cut > 0)).any()
    assert ((expected > 0.0) & (expected < cut)).any()
    # the shortcuts decide the cuts whose first (last) sample's cell is the first wholly target (last wholly healthy)
    # one: the tightest they may take
    z0, scale, nz = arrays[1][2], arrays[2][2], shape[2]
    t = state._fractions
    decided = {"target": 0, "whole": 0}
    for top, bottom, pos, neg in zip(old.ravel(), new.ravel(), k_pos.ravel(), k_neg.ravel()):
        is_cut, target, whole = overcut_kernel._shortcuts(top, bottom, pos, neg, z0, scale, nz - 1.0 - 1e-9, nz,
                                                         t[0], t[-1])
        first = overcut_kernel._cell(bottom + (top - bottom) * t[0], z0, scale, nz)
        last = overcut_kernel._cell(bottom + (top - bottom) * t[-1], z0, scale, nz)
        assert not (target and whole)
        decided["target"] += bool(target and first == pos)
        decided["whole"] += bool(whole and last + 1 == neg)
        if is_cut and first >= pos:
            assert target
        if is_cut and last + 1 <= neg:
            assert whole or target
    assert decided["target"] > 0 and decided["whole"] > 0


def test_the_sign_table_is_int16_and_refuses_a_field_beyond_its_range():
    values, origin, inverse, spacing = field_arrays(noisy_field(0))
    k_pos, k_neg = overcut_kernel.column_signs(AXIS, AXIS, values, origin, inverse, spacing)
    assert k_pos.dtype == k_neg.dtype == np.int16
    tall = np.zeros((2, 2, 32768))
    with pytest.raises(ParameterError, match="32767 nodes along z"):
        overcut_kernel.column_signs(AXIS[:3], AXIS[:3], tall, origin, inverse, spacing)
    assert overcut_kernel.column_signs(AXIS[:3], AXIS[:3], tall[:, :, :32767], origin, inverse, spacing)[0].max() == 32767


def test_a_field_beyond_the_sign_tables_range_takes_the_numpy_over_cut():
    # 32768 z nodes: the compiled tissue books its over-cut with the numpy integral, the same volumes as the numpy
    # kernel's state (no error, as before the tables were int16); 32767 nodes still take the compiled over-cut
    spacing = np.array([3e-3, 3e-3, 1e-7])
    origin = np.array([-3e-3, -3e-3, -3.2767e-3])

    def field(nz: int) -> SignedDistanceField:
        z = origin[2] + spacing[2] * np.arange(nz)
        return SignedDistanceField(np.broadcast_to(-(z + 5e-4), (3, 3, nz)).copy(), origin, spacing)

    assert TissueState(AXIS, AXIS, np.zeros((61, 61)), field(32767), kernel="numba")._compiled_field
    tall = field(32768)
    states = [TissueState(AXIS, AXIS, np.zeros((61, 61)), tall, kernel=kernel) for kernel in ("numba", "numpy")]
    assert not states[0]._compiled_field
    results = [s.apply_pulse([0.0, 0.0, 0.0], [0.2, 0.0, -np.sqrt(0.96)], default_beam()) for s in states]
    assert results[0].volumes == results[1].volumes and results[0].volumes.overcut > 0.0
