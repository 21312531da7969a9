"""Tests of lasersim.envs.pulse_batch and its kernels: each batched step is the single env's arithmetic, bit for bit."""

from __future__ import annotations

import gymnasium
import numba
import numpy as np
import pytest

import lasersim.envs  # noqa: F401  (registers the env)
from lasersim.beam import GaussianBeam
from lasersim.envs import pulse_batch_kernel as kernel
from lasersim.envs.gym_env import ENV_ID
from lasersim.envs.pulse_batch import PulseBatch
from lasersim.envs.surgery import LaserSurgery
from lasersim.rotation import incident_vector
from lasersim.tissue import _QUERY_OFFSET
from lasersim.validation import as_direction

SHORT = {"raster_size": [1.2e-3, 1.2e-3]}


def test_numpy_exp_gives_each_element_one_float_whatever_the_array():
    """The batch's premise: one np.exp over the concatenated envs equals each env's own np.exp."""
    rng = np.random.default_rng(0)
    values = rng.uniform(-40.0, 0.0, 20_011)
    whole = np.exp(values)
    for offset in range(17):
        for length in (1, 3, 7, 8, 9, 15, 16, 17, 100, 341, 3249):
            assert np.array_equal(np.exp(values[offset:offset + length]), whole[offset:offset + length])


@pytest.mark.parametrize("shape", [(0,), (1,), (7,), (8,), (129,), (341,), (1000,), (3249,), (57, 57), (20001,)])
def test_pairwise_total_is_numpys_sum(shape):
    rng = np.random.default_rng(sum(shape))
    values = rng.normal(size=shape) * 10.0 ** rng.uniform(-6, 6, size=shape)
    assert kernel.pairwise_total(values) == values.sum()


def test_any_nonzero_finds_one_value_anywhere_and_a_nan():
    # the over-cut sum is skipped where no length is nonzero: each single nonzero (or NaN) found, at any position
    for shape in [(1, 1), (3, 5), (57, 57), (4, 9)]:
        zeros = np.zeros(shape)
        assert not kernel._any_nonzero(zeros) and not kernel._any_nonzero(-zeros)
        for k in range(zeros.size):
            for value in (5e-324, 1e-3, np.nan):
                values = zeros.copy()
                values.flat[k] = value
                assert kernel._any_nonzero(values)


def test_the_planned_beam_and_centre_are_incident_vector_and_height_at():
    env = gymnasium.make(ENV_ID, config=SHORT, arm="none").unwrapped
    env.reset(seed=0)
    tissue = env.surgery.tissue
    rng = np.random.default_rng(1)
    out = np.empty(6)
    for _ in range(500):
        theta = rng.uniform(-0.8, 0.8, 3)
        xy = rng.uniform(-2e-3, 2e-3, 2) + env.surgery.raster[0, :2]
        kernel.beam_of(tissue._heights, tissue.x[0], tissue.y[0], tissue._dx, tissue._dy, xy[0], xy[1], *theta, out)
        assert np.array_equal(out[3:], incident_vector(theta))
        assert out[2] == tissue.height_at(xy) and np.array_equal(out[:2], xy)


def test_the_exponents_times_the_peak_are_the_gaussian_depths():
    """The exponents of points and of a window's nodes (given alone, or as a window of a larger grid) against the
    Gaussian profile's depths."""
    rng = np.random.default_rng(2)
    beam = GaussianBeam(4e-4, 3e-4)
    points = rng.normal(size=(300, 3)) * 5e-4
    xs, ys = np.linspace(-1e-3, 1e-3, 11), np.linspace(-2e-3, 1e-3, 9)
    zs = rng.normal(size=(9, 11)) * 1e-4
    nodes = np.column_stack((np.tile(xs, 9), np.repeat(ys, 11), zs.ravel()))
    for theta in (np.zeros(3), np.array([0.4, -0.3, 0.0]), np.array([-0.7, 0.1, 0.2])):
        v, center = incident_vector(theta), rng.normal(size=3) * 1e-4
        out = np.empty(400)
        unit = as_direction(v, "v")  # the profile normalises its beam first
        end = kernel.point_arguments(points, center, unit, -0.5 / beam.sigma**2, out, 1)
        end = kernel.node_arguments(xs, ys, zs, 0, 0, center, unit, -0.5 / beam.sigma**2, out, end)
        assert end == 1 + 300 + 99
        depths = np.exp(out[1:end]) * beam.amplitude
        assert np.array_equal(depths, beam.depth(np.concatenate((points, nodes)), center, v))
        grid = rng.normal(size=(15, 20)) * 1e-4  # the nodes as a window of a larger grid (the batch's vertical path)
        grid[4:13, 6:17] = zs
        window = np.empty(99)
        assert kernel.node_arguments(xs, ys, grid, 4, 6, center, unit, -0.5 / beam.sigma**2, window, 0) == 99
        assert np.array_equal(window.view(np.int64), out[301:end].view(np.int64))


def test_the_batched_contour_cost_is_the_surgerys():
    env = gymnasium.make(ENV_ID, config=SHORT, arm="none").unwrapped
    env.reset(seed=0)
    surgery = env.surgery
    env.step(np.array([0.3, -0.2], np.float32))  # a crater under the contour
    field, _ = surgery.tissue._compiled_field_arrays()
    rng = np.random.default_rng(3)
    for theta in rng.uniform(-0.7, 0.7, (20, 3)):
        center, direction = surgery.next_center(), incident_vector(theta)
        points, unit = surgery.contour_points(), as_direction(direction, "v")
        out = np.empty(len(points))
        kernel.point_arguments(points, center, unit, -0.5 / surgery.beam.sigma**2, out, 0)
        cost = kernel.contour_cost(points, np.exp(out), 0, surgery.beam.amplitude, unit, surgery._obstacle_cost.eps,
                                   *field)
        assert cost == surgery._contour_cost(center, direction)


@pytest.mark.parametrize("arm", ["none", "kinematic", "physics"])
def test_which_envs_take_the_batched_path(arm):
    plain = gymnasium.make(ENV_ID, config=SHORT, arm=arm).unwrapped
    flat = gymnasium.make(ENV_ID, config={**SHORT, "tissue_profile": {
        "kind": "super_gaussian", "amplitude_mm": 0.4, "sigma_mm": 0.3, "shape_exponent": 2.0}}, arm=arm).unwrapped
    assert PulseBatch.supports(plain) == (arm != "physics")
    assert not PulseBatch.supports(flat)  # a profile other than the Gaussian: the env's own path


def test_the_vertical_window_is_the_tissues_window():
    env = gymnasium.make(ENV_ID, config=SHORT, arm="none").unwrapped
    env.reset(seed=0)
    env.step(np.array([0.3, -0.2], np.float32))  # a crater: the surface's lowest node below its top
    tissue = env.surgery.tissue
    rng = np.random.default_rng(4)
    v = np.array([0.0, 0.0, -1.0])
    lowest, highest = tissue._extremes()
    for amplitude in rng.uniform(1e-5, 3e-3, 50):
        beam = GaussianBeam(amplitude, rng.uniform(1e-4, 6e-4))
        q = np.array([*rng.uniform(-0.02, 0.02, 2), rng.uniform(lowest, highest)])
        rows, cols = tissue._window(q, v, beam, tissue._extremes())
        s_max = beam.support_radius(tissue.cutoff)
        assert kernel.vertical_window(q, v, amplitude, lowest, highest, s_max, tissue.x, tissue.y, tissue._dx,
                                      tissue._dy) == (rows.start, rows.stop, cols.start, cols.stop, True)


def test_a_rows_new_top_is_its_maximum():
    rng = np.random.default_rng(5)
    for _ in range(300):
        row = np.round(rng.uniform(0.0, 1.0, 40), 1)  # ties at the top
        top = row.max()
        c0 = int(rng.integers(0, 40))
        c1 = int(rng.integers(c0, 41))
        row[c0:c1] -= rng.uniform(0.0, 0.3, c1 - c0) * (rng.uniform(size=c1 - c0) < 0.7)  # the window's nodes fall
        assert kernel._row_top(row, c0, c1, top) == row.max()
    zeros = np.array([0.0, -0.0, -1.0])
    assert kernel._row_top(zeros, 2, 3, 0.0) == zeros.max()


def _commit_arguments(surgery, heights, overcut, row_top, r0, c0, new, healthy):
    writer = surgery._heightfield
    lowest = kernel.first_least(new) if new.size else np.inf
    return (heights, overcut, row_top, r0, c0, new, healthy, lowest, writer._block, writer._z_frame, writer._scale,
            writer._tolerance, *writer._twin, *writer._patch)


def test_a_commit_is_the_tissues_arrays_and_the_heightfields_write():
    """On a rough surface with some ties (each row's highest node anywhere), windows cut down: heights, each
    row's highest node, the over-cut record (bit for bit, some columns without over-cut) and MuJoCo's heightfield
    (and twin) as TissueState.commit's formulas (the row's maximum recomputed) and HeightfieldWriter.write give
    them."""
    surgery = LaserSurgery(arm="none")
    rng = np.random.default_rng(3)
    tissue, writer = surgery.tissue, surgery._heightfield
    heights = tissue.pristine - np.round(rng.uniform(5e-4, 2e-3, tissue.pristine.shape), 6)  # some ties
    writer.write(heights)
    expected = {"heights": heights.copy(), "overcut": np.zeros_like(heights)}
    row_top, overcut = heights.max(axis=1), np.zeros_like(heights)
    kept = moved = 0
    for _ in range(60):
        r0, c0 = rng.integers(0, heights.shape[0] - 40), rng.integers(0, heights.shape[1] - 40)
        m, n = rng.integers(1, 40, 2)
        old = expected["heights"][r0:r0 + m, c0:c0 + n]
        new = old - rng.uniform(0.0, 1e-4, (m, n)) * (rng.uniform(size=(m, n)) < 0.8)  # heights only fall
        healthy = rng.uniform(0.0, 1e-5, (m, n)) * (rng.uniform(size=(m, n)) < 0.5)  # zeros are not added
        reference = np.array(surgery.model.hfield_data)
        expected["heights"][r0:r0 + m, c0:c0 + n] = new
        expected["overcut"][r0:r0 + m, c0:c0 + n] += healthy
        writer.write(expected["heights"], (slice(r0, r0 + m), slice(c0, c0 + n)))
        written = np.array(surgery.model.hfield_data)
        surgery.model.hfield_data[:] = reference
        before = row_top.copy()
        assert kernel.commit_window(*_commit_arguments(surgery, heights, overcut, row_top, r0, c0, new, healthy))
        assert np.array_equal(heights, expected["heights"])
        assert np.array_equal(row_top, heights.max(axis=1))
        assert np.array_equal(overcut.view(np.int64), expected["overcut"].view(np.int64))
        assert np.array_equal(np.array(surgery.model.hfield_data), written)
        kept += int((before[r0:r0 + m] == row_top[r0:r0 + m]).sum())
        moved += int((before[r0:r0 + m] != row_top[r0:r0 + m]).sum())
    assert kept and moved  # rows whose highest node stayed, and rows whose highest node fell


def test_the_window_check_answers_as_the_range_check_of_every_new_height():
    from lasersim.envs.heightfield_kernel import in_range

    rng = np.random.default_rng(8)
    z_frame, scale, tolerance = -0.01, 0.02, 1e-6  # the range [-0.01, 0.01] m
    answers = set()
    for _ in range(400):
        m, n = rng.integers(1, 12, 2)
        old = rng.uniform(-0.011, 0.0105, (m, n))  # a few above the range, a few below it
        new = old - rng.uniform(0.0, 0.002, (m, n)) * (rng.uniform(size=(m, n)) < 0.7)  # heights only fall
        if rng.uniform() < 0.1:
            new[rng.integers(m), rng.integers(n)] = np.nan
        tops = old.max(axis=1) + rng.choice([0.0, 1e-3], m)  # each row's highest node, in the window or not
        expected = in_range(new, z_frame, scale, tolerance)
        assert kernel.window_holds(new, kernel.first_least(new), tops, z_frame, scale, tolerance) == expected
        answers.add((expected, bool(tops.max() <= 0.01)))
    assert answers == {(True, True), (False, True), (True, False), (False, False)}  # both checks decided each way


def test_a_height_outside_the_heightfields_range_changes_nothing():
    surgery = LaserSurgery(arm="none")
    heights = surgery.tissue.pristine.copy()
    overcut, row_top = np.zeros_like(heights), heights.max(axis=1)
    new = heights[10:14, 20:25] - 1e-4
    new[2, 3] = surgery._heightfield._z_frame - 1.0  # far below the heightfield's floor
    before = [heights.copy(), overcut.copy(), row_top.copy(), np.array(surgery.model.hfield_data)]
    assert not kernel.commit_window(*_commit_arguments(surgery, heights, overcut, row_top, 10, 20, new,
                                                       np.ones_like(new)))
    after = [heights, overcut, row_top, np.array(surgery.model.hfield_data)]
    assert all(np.array_equal(a, b) for a, b in zip(before, after))
    for shape in ((0, 4), (3, 0)):  # an empty window writes nothing
        assert kernel.commit_window(*_commit_arguments(surgery, heights, overcut, row_top, 5, 5, np.empty(shape),
                                                       np.empty(shape)))
    after = [heights, overcut, row_top, np.array(surgery.model.hfield_data)]
    assert all(np.array_equal(a, b) for a, b in zip(before, after))


def _assert_same_record(a, b) -> None:
    for field in ("index", "volumes", "contour_cost_m", "settle_steps", "settled", "window"):
        assert getattr(a, field) == getattr(b, field), field
    for field in ("planned_theta", "planned_direction", "delivered_direction", "planned_center", "delivered_center"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
    np.testing.assert_array_equal(a.ik.q, b.ik.q)
    assert (a.ik.converged, a.ik.position_error_m, a.ik.angle_error_rad) == (
        b.ik.converged, b.ik.position_error_m, b.ik.angle_error_rad)


@pytest.mark.parametrize("arm", ["none", "kinematic"])
def test_a_batched_pulses_record_is_the_own_paths(arm):
    """The record a batched step leaves (built when read) against the task's own path, field by field: read at
    once, and read only after more pulses and a reset (the pending record holds its own pulse's values)."""
    config = {"raster_size": [3.6e-3, 3.6e-3], "raster_jitter": 1e-4}  # more pulses than the test fires
    envs = [gymnasium.make(ENV_ID, config=config, arm=arm, control_amplitude=True).unwrapped for _ in range(2)]
    envs[1].batched = False
    for env in envs:
        env.reset(seed=3)
    pending, own, read = [], [], False
    for action in np.random.default_rng(6).uniform(-0.7, 0.7, (8, 3)).astype(np.float32):
        action[2] = abs(action[2])
        mine, theirs = (env.step(action) for env in envs)
        assert mine[1:4] == theirs[1:4] and mine[4] == theirs[4] and list(mine[4]) == list(theirs[4])
        pending.append(envs[0]._record)
        own.append(envs[1].last_record)
        if len(own) == 4 and not read:  # the first half read at once, the second only after a reset
            for record, theirs_record in zip(pending, own):
                a = envs[0].last_record if record is envs[0]._record else record.build()
                _assert_same_record(a, theirs_record)
            assert envs[0].last_record is envs[0].last_record  # built once
            pending, own, read = [], [], True
        assert not mine[2]
    for env in envs:
        env.reset(seed=11)
        env.step(np.zeros(3, np.float32))
    assert pending and all(type(record).__name__ == "PendingRecord" for record in pending)
    for record, theirs_record in zip(pending, own):
        _assert_same_record(record.build(), theirs_record)
    for env in envs:
        env.close()


def test_a_deep_copy_fires_into_its_own_arrays():
    """The batch reaches its envs' arrays by address: a copied vector env's batch must find the copy's arrays."""
    import copy

    from lasersim.envs.vector_env import TaskVectorEnv

    env = TaskVectorEnv(2, config=SHORT, arm="none")
    env.reset(seed=1)
    env.step(np.full((2, 2), 0.2, np.float32))
    twin = copy.deepcopy(env)
    assert twin._pulses._table is None  # rebuilt from the copy's own arrays on its first pulse
    heights = [e.surgery.tissue.heights.copy() for e in env.envs]
    first, second = twin.reset(seed=4), env.reset(seed=4)
    after = [e.surgery.tissue.heights.copy() for e in env.envs]
    for action in np.random.default_rng(8).uniform(-0.5, 0.5, (3, 2, 2)).astype(np.float32):
        mine = twin.step(action)
        for e, before in zip(env.envs, after):
            np.testing.assert_array_equal(e.surgery.tissue.heights, before)  # the original untouched
        theirs = env.step(action)
        after = [e.surgery.tissue.heights.copy() for e in env.envs]
        for x, y in zip(mine[1:4], theirs[1:4]):
            np.testing.assert_array_equal(x, y)
        for key in mine[0]:
            np.testing.assert_array_equal(mine[0][key], theirs[0][key])
    assert not np.array_equal(heights[0], after[0])
    env.close()
    twin.close()


def _first_least(values: np.ndarray) -> float:
    """numba's ``ndarray.min``, in Python: the first NaN met, else the first least value (its signed zero)."""
    lowest = values.flat[0]
    for value in values.flat:
        if value != value:
            return value
        if value < lowest:
            lowest = value
    return lowest


def _bits(value: float) -> int:
    return int(np.array(value).view(np.int64))


@pytest.mark.parametrize("case", ["random", "nan", "signed zeros", "zeros signed", "least in the last column"])
def test_a_vertical_carves_heights_and_lowest_node(case):
    """vertical_heights, written over its own exponents as the batch writes them, against numpy's formula, and
    first_least of them against numba's ``min`` rule in Python, bit for bit: a NaN inside is returned, of equal
    signed zeros the first (the window's either first or later), a least value in the columns past the last multiple
    of 4 found (``tests/test_numpy_minmax.py`` tests first_least against numba's ``min`` itself)."""
    rng = np.random.default_rng(4)
    heights, exps = rng.normal(size=(20, 30)) * 1e-4, rng.uniform(0.0, 1.0, 600)
    r0, r1, c0, c1, start, amplitude, vz = 3, 11, 5, 22, 7, 2e-4, -0.9
    if case == "nan":
        heights[r0 + 4, c0 + 6] = np.nan
    if case in ("signed zeros", "zeros signed"):  # new = h + v_z (0 * amplitude): +0 stays +0, -0 stays -0
        exps[:] = 0.0
        heights[r0:r1, c0:c1] = 0.0 if case == "signed zeros" else -0.0
        heights[r0 + 2, c0 + 3] = -0.0 if case == "signed zeros" else 0.0
    if case == "least in the last column":
        heights[r0 + 5, c1 - 1] = -1.0
    m, n = r1 - r0, c1 - c0
    expected = heights[r0:r1, c0:c1] + vz * (exps[start:start + m * n].reshape(m, n) * amplitude)
    new = exps[start:start + m * n].reshape(m, n)  # in place
    kernel.vertical_heights(heights, r0, r1, c0, c1, exps, start, amplitude, vz, new)
    assert np.array_equal(new.view(np.int64), expected.view(np.int64))
    lowest = kernel.first_least(new)
    assert _bits(lowest) == _bits(_first_least(expected))
    assert (lowest != lowest) == (case == "nan")


@pytest.mark.parametrize("theta", [np.zeros(3), np.array([0.3, -0.2, 0.0])])
def test_a_pulse_below_the_floor_stops_at_its_lowest_node(theta):
    """carve_pulse with a floor: above the lowest new node the same outputs as without one; below it, its lowest
    node alone (the contour cost, over-cut and sums not computed)."""
    surgery = LaserSurgery(arm="none")
    tissue, beam = surgery.tissue, surgery.carving_beam()
    field, (k_pos, k_neg) = tissue._compiled_field_arrays()
    center = surgery.raster[0]
    _, v, (rows, cols), old, lit = tissue.carve_nodes(center, incident_vector(theta), beam)
    rng = np.random.default_rng(6)
    exps = rng.uniform(0.2, 1.0, old.size)
    points = np.column_stack((rng.normal(size=(5, 2)) * 3e-4 + center[:2], np.full(5, center[2])))
    arguments = (points, exps, 0, beam.amplitude, v, surgery._obstacle_cost.eps, tissue._heights, rows.start,
                 rows.stop, cols.start, cols.stop, tissue.x[cols], tissue.y[rows], lit, 0, beam.amplitude, v,
                 tissue._dx, tissue._dy, _QUERY_OFFSET, tissue._fractions, k_pos, k_neg, *field)
    whole = kernel.carve_pulse(*arguments, -np.inf)
    cost, new, healthy, cut, overcut, lowest = whole
    assert lowest == new.min() < old.min() and cut == (old - new).sum() > 0.0 and np.isfinite(cost)
    same = kernel.carve_pulse(*arguments, lowest)  # not below: carved whole
    assert all(np.array_equal(a, b) for a, b in zip(whole, same))
    stopped = kernel.carve_pulse(*arguments, np.nextafter(lowest, np.inf))
    assert stopped[5] == lowest and stopped[1].size == stopped[2].size == 0
    assert all(np.isnan(stopped[k]) for k in (0, 3, 4))
