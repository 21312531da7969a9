"""Resection metrics against closed forms (plane, bowl, tube) and independent voxel counts."""

import numpy as np
import pytest

from lasersim import GaussianBowl, NonFiniteError, ParameterError, ShapeError, SlopedMargin, save_scan
from lasersim.critical_lesion import NearCritical
from lasersim.lesion_generators import generate
from lasersim.resection_metrics import METRIC_KEYS, ResectionGrid, resection_metrics
from lasersim.scan import ScanLesion

MM = 1e-3
D, W = 1.5 * MM, 0.5 * MM


def grid(half, pitch):
    axis = np.arange(-half, half + 0.5 * pitch, pitch)
    return axis, np.meshgrid(axis, axis)


@pytest.fixture(scope="module")
def bowl():
    axis, _ = grid(3.5 * MM, 0.05 * MM)  # +-7 w: the Gaussian's tail beyond it is below 1e-10 of its volume
    lesion = GaussianBowl(D, W, (0.1 * MM, -0.05 * MM))
    return axis, lesion, ResectionGrid(axis, axis, np.zeros((len(axis), len(axis))), lesion, depth=3 * MM)


def check_identity(m):
    assert m["removed_mm3"] == pytest.approx(m["removed_target_mm3"] + m["overcut_mm3"] + m["critical_mm3"], abs=1e-9)


def test_bowl_target_volume_is_2_pi_d_w2(bowl):
    _, _, table = bowl
    assert table.target_mm3 == pytest.approx(2 * np.pi * D * W**2 * 1e9, rel=1e-6)
    assert table.unreachable_target_mm3 == pytest.approx(0.0, abs=1e-9)


def test_bowl_flat_cut_against_closed_form_and_exact_column_sum(bowl):
    # A flat cut at depth c removes min(c, d) per column: integral 2 pi w^2 c (1 + ln(D / c)) over the plane.
    axis, lesion, table = bowl
    c = 0.6 * MM
    gx, gy = np.meshgrid(axis, axis)
    m = table.metrics(np.full(gx.shape, -c))
    depth = -lesion.height(np.column_stack((gx.ravel(), gy.ravel()))).reshape(gx.shape)
    area = (axis[1] - axis[0]) ** 2 * 1e9
    exact = np.minimum(c, depth).sum() * area
    assert m["removed_target_mm3"] == pytest.approx(exact, rel=1e-7)
    assert m["removed_target_mm3"] == pytest.approx(2 * np.pi * W**2 * c * (1 + np.log(D / c)) * 1e9, rel=2e-3)
    assert m["overcut_mm3"] == pytest.approx(np.maximum(c - depth, 0).sum() * area, rel=1e-7)
    assert m["critical_mm3"] == 0.0
    check_identity(m)
    assert m["completeness"] == pytest.approx(exact / table.target_mm3)
    assert m["residual_target_mm3"] == pytest.approx(table.target_mm3 - exact)
    assert m["iou"] == pytest.approx(exact / (m["removed_mm3"] + table.target_mm3 - exact))
    error = (-c + depth)[depth > 1e-5] * 1e3  # footprint: boundary deeper than 0.01 mm
    assert m["surface_rmse_mm"] == pytest.approx(np.sqrt(np.mean(error**2)), rel=1e-6)
    assert m["surface_p95_mm"] == pytest.approx(np.percentile(np.abs(error), 95), rel=1e-5)


def test_untouched_surface_and_full_resection(bowl):
    axis, lesion, table = bowl
    gx, gy = np.meshgrid(axis, axis)
    untouched = table.metrics(np.zeros(gx.shape))
    assert untouched["removed_mm3"] == 0.0 and untouched["completeness"] == 0.0
    assert untouched["residual_target_mm3"] == pytest.approx(table.target_mm3)
    exact = lesion.height(np.column_stack((gx.ravel(), gy.ravel()))).reshape(gx.shape)
    done = table.metrics(exact)
    assert done["completeness"] == pytest.approx(1.0, abs=1e-6)
    assert done["overcut_fraction"] == pytest.approx(0.0, abs=1e-6)
    assert done["surface_rmse_mm"] < 1e-6 and done["iou"] == pytest.approx(1.0, abs=1e-6)


def test_plane_with_floor_against_closed_form():
    # d(x) = max(F, tan(a) (x - o)) along x; a flat cut to depth c removes min(c, d) per column.
    slope, offset, floor, c = np.deg2rad(30), -2 * MM, 0.4 * MM, 1.0 * MM
    lesion = SlopedMargin(slope, 0.0, offset, floor)
    axis, (gx, _) = grid(2 * MM, 0.04 * MM)
    table = ResectionGrid(axis, axis, np.zeros(gx.shape), lesion, depth=4 * MM)
    depth = np.maximum(floor, np.tan(slope) * (gx - offset))
    area = 0.04**2
    assert table.target_mm3 == pytest.approx(depth.sum() * 1e3 * area, rel=1e-9)
    m = table.metrics(np.full(gx.shape, -c))
    assert m["removed_target_mm3"] == pytest.approx(np.minimum(c, depth).sum() * 1e3 * area, rel=1e-9)
    assert m["overcut_mm3"] == pytest.approx(np.maximum(c - depth, 0).sum() * 1e3 * area, rel=1e-9)
    check_identity(m)


def test_critical_tube_segment_against_closed_form():
    # A tube along y of radius r centred at depth -z_c under a 0.3 mm layer; a cut to depth c, h below the centre,
    # removes per unit length the circle less the segment under the chord:
    # pi r^2 - (r^2 acos(h / r) - h sqrt(r^2 - h^2)).
    r, z_c, c = 0.4 * MM, -1.0 * MM, 1.2 * MM
    base = {"kind": "tilted_plane", "slope": 0.5, "offset": 50 * MM, "floor": 0.3 * MM}
    lesion = NearCritical(base, (0.0, -20 * MM, z_c), (0.0, 20 * MM, z_c), 2 * r)
    pitch = 0.01 * MM
    x = np.arange(-0.6 * MM, 0.6 * MM + 0.5 * pitch, pitch)
    y = np.arange(-1 * MM, 1 * MM + 0.5 * pitch, 0.1 * MM)
    heights = np.full((len(y), len(x)), -c)
    table = ResectionGrid(x, y, np.zeros(heights.shape), lesion, depth=2 * MM)
    m = table.metrics(heights)
    h = c + z_c
    segment = np.pi * r**2 - (r**2 * np.arccos(h / r) - h * np.sqrt(r**2 - h**2))
    length = len(y) * 0.1 * MM
    assert m["critical_mm3"] == pytest.approx(segment * length * 1e9, rel=2e-3)
    column = np.sqrt(np.maximum(r**2 - x**2, 0.0))  # exact per-column chord length inside the tube above -c
    exact = np.clip(np.minimum(-z_c + column, c) - np.maximum(-z_c - column, 0.0), 0.0, None)
    assert m["critical_mm3"] == pytest.approx(exact.sum() * pitch * length * 1e9, rel=1e-6)
    assert m["removed_target_mm3"] == pytest.approx(0.3 * MM * x.size * pitch * length * 1e9, rel=1e-9)
    check_identity(m)
    top = table.critical_depth()[0]
    inside = np.abs(x) < r - 1e-9
    assert np.isnan(top[np.abs(x) > r + 1e-9]).all()
    np.testing.assert_allclose(top[inside], -z_c - column[inside], atol=1e-9)


def craters(gx, gy, rng, count=40):
    """A random carved surface: overlapping Gaussian craters, some through the margin."""
    heights = np.zeros(gx.shape)
    for cx, cy, depth, sigma in zip(rng.uniform(-4 * MM, 4 * MM, (2, count)).T[:, 0],
                                   rng.uniform(-4 * MM, 4 * MM, count), rng.uniform(0.2, 1.8, count) * MM,
                                   rng.uniform(0.3, 1.0, count) * MM):
        heights -= depth * np.exp(-((gx - cx) ** 2 + (gy - cy) ** 2) / (2 * sigma**2))
    return heights


def voxel_volumes(lesion, axis, heights, count):
    """Independent count: ``count`` voxel centres between each column's surface and 0, classified by sign."""
    gx, gy = np.meshgrid(axis, axis)
    cut = -heights.ravel()
    z = -cut[:, None] * (np.arange(count) + 0.5) / count
    p = np.column_stack((np.repeat(gx.ravel(), count), np.repeat(gy.ravel(), count), z.ravel()))
    critical = lesion.critical_distance(p) > 0
    target = (lesion.signed_distance(p) > 0) & ~critical
    voxel = np.repeat(cut / count, count) * (axis[1] - axis[0]) ** 2 * 1e9
    return voxel[target].sum(), voxel[critical].sum(), voxel[~target & ~critical].sum()


@pytest.mark.parametrize("seed", [0, 1])
def test_voxel_count_of_a_near_critical_lesion(seed):
    lesion = generate("near_critical", (3, 6)[seed])
    axis, (gx, gy) = grid(5 * MM, 0.25 * MM)
    heights = craters(gx, gy, np.random.default_rng(seed)) - 0.3 * MM
    start, end = np.array(lesion.start), np.array(lesion.end)
    m = resection_metrics(axis, axis, np.zeros(gx.shape), heights, lesion)
    target, critical, healthy = voxel_volumes(lesion, axis, heights, 500)
    assert set(m) == set(METRIC_KEYS)
    assert critical > 0.1 and healthy > 1.0  # the craters reach both the tube and healthy tissue
    check_identity(m)
    assert m["removed_target_mm3"] == pytest.approx(target, rel=2e-3, abs=1e-3)
    assert m["critical_mm3"] == pytest.approx(critical, rel=1e-2, abs=1e-3)
    assert m["overcut_mm3"] == pytest.approx(healthy, rel=2e-3, abs=1e-3)
    assert start[2] < 0 and end[2] < 0


def test_cut_below_the_table_is_split_on_the_fly():
    lesion = generate("blob", 2)
    axis, (gx, gy) = grid(5 * MM, 0.2 * MM)
    heights = craters(gx, gy, np.random.default_rng(5)) * 3.0
    assert heights.min() < -2 * MM
    shallow = resection_metrics(axis, axis, np.zeros(gx.shape), heights, lesion, depth=1 * MM)
    deep = resection_metrics(axis, axis, np.zeros(gx.shape), heights, lesion, depth=8 * MM)
    for key in ("removed_target_mm3", "overcut_mm3", "removed_mm3"):
        assert shallow[key] == pytest.approx(deep[key], rel=1e-9, abs=1e-9)


def test_scan_lesion_counts_target_under_healthy_tissue_as_unreachable(tmp_path):
    # Voxels of 0.1 mm, centres at z = 0, -0.1, ...: a 0.5 mm layer at the surface over a 2 x 2 mm square,
    # healthy below it, then a pocket 0.6 mm thick deeper down, and a critical slab below that.
    h = 0.1 * MM
    nx, nz = 40, 30
    z = -h * np.arange(nz)[::-1]  # increasing, top voxel at z = 0
    target = np.zeros((nx, nx, nz), bool)
    square = slice(10, 30)
    target[square, square, (z > -0.45 * MM)] = True
    target[square, square, (z < -0.95 * MM) & (z > -1.55 * MM)] = True
    critical = np.zeros_like(target)
    critical[:, :, (z < -2.05 * MM) & (z > -2.45 * MM)] = True
    path = tmp_path / "scan.npz"
    save_scan(path, target, (h, h, h), (-2 * MM, -2 * MM, z[0]), critical)
    lesion = ScanLesion(str(path))
    assert lesion.critical_distance(np.array([[0.0, 0.0, -2.25 * MM]]))[0] > 0
    axis = -2 * MM + h * np.arange(nx)
    table = ResectionGrid(axis, axis, np.zeros((nx, nx)), lesion, depth=2.8 * MM, footprint_depth=0.0)
    area_mm2 = (20 * 0.1) ** 2
    # The field's boundary lies half a voxel beyond the last target centre: layer 0.45 mm below the pristine
    # surface z = 0 (the top centre), pocket 0.6 mm thick, critical slab 0.4 mm.
    assert table.target_mm3 == pytest.approx(0.45 * area_mm2, rel=0.02)
    assert table.unreachable_target_mm3 == pytest.approx(0.6 * area_mm2, rel=0.05)
    m = table.metrics(np.full((nx, nx), -2.6 * MM))
    check_identity(m)
    assert m["critical_mm3"] == pytest.approx(0.4 * nx * nx * 0.01, rel=0.05)
    assert m["completeness"] == pytest.approx(1.0)
    assert m["removed_target_mm3"] == pytest.approx(table.target_mm3 + table.unreachable_target_mm3, rel=1e-9)


def test_bad_heights_are_rejected_by_name(bowl):
    _, _, table = bowl
    with pytest.raises(ShapeError, match="heights"):
        table.metrics(np.zeros((3, 3)))


def test_window_updates_equal_a_full_split_after_each_pulse():
    from lasersim import TissueState, default_beam

    lesion = generate("near_critical", 3)
    axis, (gx, gy) = grid(4 * MM, 0.1 * MM)
    pristine = np.zeros(gx.shape)
    field = lesion.field([-5 * MM, -5 * MM, -5 * MM], [5 * MM, 5 * MM, 1 * MM], 0.1 * MM)
    tissue = TissueState(axis, axis, pristine, field)
    incremental, full = (ResectionGrid(axis, axis, pristine, lesion) for _ in range(2))
    incremental.metrics(tissue.heights)
    rng = np.random.default_rng(2)
    for _ in range(4):
        xy = rng.uniform(-2 * MM, 2 * MM, 2)
        pulse = tissue.apply_pulse(np.array([*xy, tissue.height_at(xy)]), np.array([0.0, 0.0, -1.0]), default_beam())
        assert incremental.metrics(tissue.heights, pulse.window) == full.metrics(tissue.heights)
    assert full.metrics(tissue.heights)["removed_mm3"] == pytest.approx(tissue.totals.removed_mm3, rel=1e-12)


def test_a_non_finite_height_in_the_window_is_rejected_and_changes_nothing(bowl):
    axis, lesion, _ = bowl
    table = ResectionGrid(axis, axis, np.zeros((len(axis), len(axis))), lesion, depth=3 * MM)
    heights = np.full((len(axis), len(axis)), -0.2 * MM)
    first = table.metrics(heights)
    bad = heights.copy()
    bad[10, 10] = np.nan
    with pytest.raises(NonFiniteError, match="heights"):
        table.metrics(bad, (slice(5, 15), slice(5, 15)))
    with pytest.raises(ShapeError, match="heights"):
        table.metrics(heights[1:], (slice(5, 15), slice(5, 15)))
    assert table.metrics(heights, (slice(5, 15), slice(5, 15))) == first


@pytest.mark.parametrize("window", [(3, 4), (slice(0, 3),), [slice(0, 3), slice(0, 3)], (slice(0, 9, 2), slice(0, 3))])
def test_a_malformed_window_is_rejected_by_name_and_changes_nothing(bowl, window):
    axis, lesion, _ = bowl
    table = ResectionGrid(axis, axis, np.zeros((len(axis), len(axis))), lesion, depth=3 * MM)
    heights = np.full((len(axis), len(axis)), -0.2 * MM)
    first = table.metrics(heights)
    with pytest.raises(ParameterError, match="window"):
        table.metrics(heights, window)
    assert table.metrics(heights, (slice(5, 15), slice(5, 15))) == first


def test_linear_percentile_is_np_percentile_bit_for_bit():
    from lasersim.resection_metrics import linear_percentile

    rng = np.random.default_rng(0)
    for n in [*range(1, 40), 1000, 10483, 10484]:
        for x in (rng.normal(size=n), rng.integers(0, 4, n).astype(float), np.abs(rng.normal(size=n)) * 1e-7):
            for q in (95.0, 50.0, 0.0, 100.0, 99.99, 12.5):
                assert linear_percentile(x, q) == float(np.percentile(x, q)), (n, q)


def pulses(tissue, rng, count, tilt):
    """Seeded pulses over the middle of the grid, perpendicular or tilted up to ``tilt`` rad, and their windows."""
    from lasersim import default_beam
    from lasersim.rotation import incident_vector

    beam = default_beam()
    for _ in range(count):
        xy = rng.uniform(-2 * MM, 2 * MM, 2)
        direction = incident_vector(np.array([*rng.uniform(-tilt, tilt, 2), 0.0]))
        amplitude = beam.amplitude * rng.uniform(0.2, 3.0)
        pulse = tissue.apply_pulse(np.array([*xy, tissue.height_at(xy)]), direction, beam.with_amplitude(amplitude))
        yield pulse.window


@pytest.mark.parametrize("kind, seed, depth", [("near_critical", 3, 6 * MM), ("near_critical", 8, 1 * MM),
                                               ("blob", 2, 0.6 * MM), ("terraced", 1, 6 * MM),
                                               ("sloped_margin", 4, 2 * MM)])
def test_incremental_metrics_equal_a_fresh_full_computation_over_random_pulses(kind, seed, depth):
    """The windowed update (only the window's columns split, only their blocks of each sum re-added) gives the floats
    of a new table scoring the surface once, pulse after pulse, cuts below a shallow table included."""
    from lasersim import TissueState

    lesion = generate(kind, seed)
    axis, (gx, gy) = grid(4 * MM, 0.1 * MM)
    pristine = np.zeros(gx.shape)
    field = lesion.field([-5 * MM, -5 * MM, -5 * MM], [5 * MM, 5 * MM, 1 * MM], 0.1 * MM)
    tissue = TissueState(axis, axis, pristine, field)
    incremental = ResectionGrid(axis, axis, pristine, lesion, depth=depth)
    incremental.metrics(tissue.heights)
    rng = np.random.default_rng(seed)
    deep = False
    for window in pulses(tissue, rng, 12, 0.5):
        full = ResectionGrid(axis, axis, pristine, lesion, depth=depth).metrics(tissue.heights)
        assert incremental.metrics(tissue.heights, window) == full
        deep |= bool((pristine - tissue.heights).max() > depth)
    assert deep or depth > 2 * MM  # the shallow tables were cut below


def test_a_copied_grid_goes_on_with_the_floats_of_the_original():
    """A grid deep-copied or pickled after windowed calls (its compiled state left behind, built again from the
    copy's arrays; its squared errors' sum on the copy's errors: main's copy kept a detached view, its RMSE frozen)
    scores the next pulses as the original and a fresh full computation do; the copy's calls leave the original."""
    import copy
    import pickle

    from lasersim import TissueState

    lesion = generate("near_critical", 3)
    axis, (gx, gy) = grid(4 * MM, 0.1 * MM)
    pristine = np.zeros(gx.shape)
    tissue = TissueState(axis, axis, pristine, lesion.field([-5 * MM, -5 * MM, -5 * MM], [5 * MM, 5 * MM, 1 * MM],
                                                            0.1 * MM))
    original = ResectionGrid(axis, axis, pristine, lesion)
    original.metrics(tissue.heights)
    for window in pulses(tissue, np.random.default_rng(6), 4, 0.3):
        original.metrics(tissue.heights, window)
    copies = copy.deepcopy(original), pickle.loads(pickle.dumps(original))
    for window in pulses(tissue, np.random.default_rng(7), 4, 0.3):
        full = ResectionGrid(axis, axis, pristine, lesion).metrics(tissue.heights)
        assert [grid_.metrics(tissue.heights, window) for grid_ in copies] == [full, full]
        assert original.metrics(tissue.heights, window) == full


def test_the_column_kernel_gives_the_numpy_split_of_each_column():
    from lasersim.resection_metrics import CRITICAL, TARGET, _lengths

    lesion = generate("near_critical", 5)
    axis, (gx, gy) = grid(4 * MM, 0.1 * MM)
    table = ResectionGrid(axis, axis, np.zeros(gx.shape), lesion, depth=6 * MM)
    heights = craters(gx, gy, np.random.default_rng(7))
    m = table.metrics(heights)
    lengths = _lengths(table._starts, table._classes, np.minimum(np.maximum(-heights.ravel(), 0.0), table.depth))
    area = table.cell_area * 1e9
    assert m["removed_target_mm3"] == float(lengths[:, TARGET].sum()) * area
    assert m["critical_mm3"] == float(lengths[:, CRITICAL].sum()) * area > 0.0
    assert m["removed_mm3"] == float(np.maximum(-heights, 0.0).sum()) * area


def test_healthy_below_books_cuts_below_the_table_as_the_split_does():
    from lasersim import TissueState
    from lasersim.envs.resection_target import sample_lesion

    lesion = generate("near_critical", 3)
    axis, (gx, gy) = grid(4 * MM, 0.1 * MM)
    pristine = np.zeros(gx.shape)
    sampled = sample_lesion(lesion, [-4.2 * MM, -4.2 * MM, -0.6 * MM], [4.2 * MM, 4.2 * MM, 0.2 * MM], np.zeros(3))
    floor = sampled.target.origin[2]
    below = sampled.healthy_below(np.column_stack((gx.ravel(), gy.ravel(), np.full(gx.size, floor)))).reshape(gx.shape)
    assert 0.5 < below.mean() < 1.0  # the lesion reaches the box's floor under some columns
    tissue = TissueState(axis, axis, pristine, sampled.target)
    known, split = (ResectionGrid(axis, axis, pristine, sampled, depth=-floor, healthy_below=flags)
                    for flags in (below, None))
    known.metrics(tissue.heights)
    for window in pulses(tissue, np.random.default_rng(1), 10, 0.3):
        assert known.metrics(tissue.heights, window) == split.metrics(tissue.heights)
    assert (pristine - tissue.heights).max() > -floor  # cut below the table
    with pytest.raises(ShapeError, match="healthy_below"):
        ResectionGrid(axis, axis, pristine, sampled, healthy_below=below[1:])


def test_a_column_of_many_layers_is_summed_as_numpy_sums_the_row():
    """Twelve target layers and a critical one below: rows of more than 8 segments take numpy's pairwise block sum."""
    from lasersim.lesion import Lesion
    from lasersim.resection_metrics import CRITICAL, TARGET, _lengths

    class Layers(Lesion):
        def signed_distance(self, points):
            z = np.asarray(points)[:, 2]
            return np.where(z > -3 * MM, 0.1 * MM * np.sin(z / (0.125 * MM) * np.pi + 0.3) + 1e-3 * points[:, 0], -1.0)

        def critical_distance(self, points):
            return -3.2 * MM - np.asarray(points)[:, 2]

    axis, (gx, gy) = grid(1 * MM, 0.1 * MM)
    table = ResectionGrid(axis, axis, np.zeros(gx.shape), Layers(), depth=4 * MM, footprint_depth=0.0)
    assert table._starts.shape[1] > 8
    heights = -np.random.default_rng(2).uniform(0.5 * MM, 3.9 * MM, gx.shape)
    m = table.metrics(heights)
    lengths = _lengths(table._starts, table._classes, np.minimum(-heights.ravel(), table.depth))
    area = table.cell_area * 1e9
    assert m["removed_target_mm3"] == float(lengths[:, TARGET].sum()) * area
    assert m["critical_mm3"] == float(lengths[:, CRITICAL].sum()) * area > 0.0


def test_the_windowed_percentile_selects_above_its_floor_as_np_partition_does():
    """Over errors that drift up, jump down past the floor (the fallback to all values) and tie, the order statistics
    the grid selects above its floor are np.partition's, and linear_percentile with them is np.percentile."""
    from lasersim.resection_kernel import order_pair
    from lasersim.resection_metrics import PERCENTILE_MARGIN, linear_percentile

    rng = np.random.default_rng(11)
    errors = np.abs(rng.normal(size=10484))
    k = int(np.floor((len(errors) - 1) * 0.95))
    floor, floors = -np.inf, []
    for step in range(40):
        changed = rng.integers(0, len(errors), rng.integers(1, 3000))
        errors[changed] = (np.abs(rng.normal(size=len(changed))) * rng.choice([0.01, 1.0, 3.0])).round(step % 3 + 1)
        if step % 10 == 9:
            errors[:] = errors * 0.1  # every value below the floor
        expected = np.partition(errors, (k, k + 1))
        low, high, floor = order_pair(errors, k, floor, PERCENTILE_MARGIN)
        assert (low, high) == (expected[k], expected[k + 1])
        assert linear_percentile(errors, 95.0, lambda values, i: (low, high)) == float(np.percentile(errors, 95.0))
        floors.append(floor)
        assert (errors < floor).sum() <= k  # at most the lower order statistic
        assert floor <= low  # at or under the lower order statistic
    assert len(set(floors)) > 15  # the floor follows the percentile


def _booked_inner_grid():
    """A grid on the inner window (rows 12:70, cols 20:61) of an 81 x 81 tissue over a near-critical lesion, its
    surface scored, and the book of the tissue's cut: (lesion, axis, pristine, tissue, rows, cols, inner, cut,
    inner_cut, sums, book)."""
    from lasersim import TissueState
    from lasersim.pairwise_sum import PairwiseSum, buffer_chunk
    from lasersim.resection_kernel import cut_book

    lesion = generate("near_critical", 3)
    axis, (gx, gy) = grid(4 * MM, 0.1 * MM)
    pristine = np.zeros(gx.shape)
    field = lesion.field([-5 * MM, -5 * MM, -5 * MM], [5 * MM, 5 * MM, 1 * MM], 0.1 * MM)
    tissue = TissueState(axis, axis, pristine, field)
    rows, cols = slice(12, 70), slice(20, 61)
    inner = ResectionGrid(axis[cols], axis[rows], pristine[rows, cols], lesion, depth=2 * MM)
    inner.metrics(tissue.heights[rows, cols])
    cut = pristine - tissue.heights
    inner_cut = cut[rows, cols].ravel().copy()
    sums = PairwiseSum(cut.reshape(-1)), PairwiseSum(inner_cut, buffer_chunk(cols.stop - cols.start))
    book = cut_book(cut, sums[0].arrays, (rows.start, rows.stop, cols.start, cols.stop), inner_cut, sums[1].arrays)
    return lesion, axis, pristine, tissue, rows, cols, inner, cut, inner_cut, sums, book


def _assert_booked(lesion, axis, pristine, heights, rows, cols, metrics, cut, inner_cut, sums) -> None:
    """``metrics`` are a fresh full computation's on the inner window; the book holds the cut and its np.sum's."""
    full = ResectionGrid(axis[cols], axis[rows], pristine[rows, cols], lesion, depth=2 * MM)
    assert metrics == full.metrics(heights[rows, cols])
    expected = pristine - heights
    assert np.array_equal(cut, expected) and np.array_equal(inner_cut, expected[rows, cols].ravel())
    assert sums[0].total == float(np.sum(expected)) and sums[1].total == float(np.sum(expected[rows, cols]))


def test_metrics_with_cut_is_metrics_of_the_inner_window_and_book_cut_in_one_call():
    """A grid on an inner window of a larger tissue: after each random pulse (inside, across and outside the window)
    the one call gives the floats of a fresh full computation on the window and books the cut (its sums np.sum's);
    bad input is refused by name with nothing written or booked."""
    from lasersim.pairwise_sum import PairwiseSum
    from lasersim.resection_kernel import cut_book

    lesion, axis, pristine, tissue, rows, cols, inner, cut, inner_cut, sums, book = _booked_inner_grid()
    with pytest.raises(ParameterError, match="whole surface"):
        ResectionGrid(axis[cols], axis[rows], pristine[rows, cols], lesion).metrics_with_cut(None, pristine,
                                                                                            tissue.heights, (0,) * 4)
    wide_cut = cut.copy()  # a book whose window is one column wider than the grid
    wide = cut_book(wide_cut, PairwiseSum(wide_cut.reshape(-1)).arrays, (rows.start, rows.stop, cols.start,
                                                                         cols.stop + 1),
                    wide_cut[rows, cols.start:cols.stop + 1].ravel().copy(), sums[1].arrays)
    rng = np.random.default_rng(4)
    for window in pulses(tissue, rng, 10, 0.5):
        heights = tissue.heights
        box = (window[0].start, window[0].stop, window[1].start, window[1].stop)
        for bad, error in ((heights[:-1], ShapeError), ((0, 10**6, 0, 1), ParameterError),
                           ((-1, 3, 0, 1), ParameterError), (np.nan, NonFiniteError),
                           (heights.astype(np.float32), ShapeError), (heights.tolist(), ShapeError), (wide, ShapeError)):
            state = inner._heights.copy(), inner._columns.copy(), cut.copy(), sums[0].totals.copy(), wide_cut.copy()
            spoilt = heights.copy()
            if isinstance(bad, float):  # a NaN in the window's part on the grid: nothing written, nothing booked
                spoilt[max(box[0], rows.start), max(box[2], cols.start)] = bad
            surface = bad if isinstance(bad, (np.ndarray, list)) else spoilt
            with pytest.raises(error):
                inner.metrics_with_cut(bad if bad is wide else book, pristine, surface,
                                       bad if isinstance(bad, tuple) else box)
            after = inner._heights, inner._columns, cut, sums[0].totals, wide_cut
            assert all(np.array_equal(a, b, equal_nan=True) for a, b in zip(state, after))
        metrics = inner.metrics_with_cut(book, pristine, heights, box)
        _assert_booked(lesion, axis, pristine, heights, rows, cols, metrics, cut, inner_cut, sums)


@pytest.mark.parametrize("box", [
    (0, 12, 0, 81), (70, 81, 0, 81), (0, 81, 0, 20), (0, 81, 61, 81),  # beside the grid, on each side
    (5, 20, 30, 40), (60, 75, 30, 40), (30, 40, 15, 25), (30, 40, 55, 66),  # across each edge
    (0, 81, 0, 81), (12, 70, 20, 61), (30, 30, 0, 81),  # the whole tissue, the grid's window, empty
])
def test_metrics_with_cut_books_windows_beside_across_and_over_the_grid_with_every_node_changed(box):
    """Windows whose every node is cut deeper: beside the grid (only the book changes), across each of its edges,
    over all of it; and a NaN in the window but beside the grid, booked as the two calls book it (no error)."""
    lesion, axis, pristine, tissue, rows, cols, inner, cut, inner_cut, sums, book = _booked_inner_grid()
    rng = np.random.default_rng(sum(box))
    r0, r1, c0, c1 = box
    for _ in range(2):
        tissue._heights[r0:r1, c0:c1] -= rng.uniform(1e-5, 3e-4, (r1 - r0, c1 - c0))
        metrics = inner.metrics_with_cut(book, pristine, tissue.heights, box)
        _assert_booked(lesion, axis, pristine, tissue.heights, rows, cols, metrics, cut, inner_cut, sums)
    if (r1 <= rows.start or r0 >= rows.stop or c1 <= cols.start or c0 >= cols.stop) and r0 < r1:
        tissue._heights[r0, c0] = np.nan
        inner.metrics_with_cut(book, pristine, tissue.heights, box)
        assert np.isnan(cut[r0, c0])


@pytest.mark.parametrize("sampled", [False, True])
def test_a_field_at_depth_is_the_fields_value_at_those_points(sampled):
    from lasersim.envs.resection_target import sample_lesion
    from lasersim.resection_metrics import _Fields

    lesion = generate("near_critical", 3)
    offset = np.array([1 * MM, -2 * MM, 0.5 * MM])
    if sampled:  # its grids, read by the compiled column kernel
        lesion = sample_lesion(lesion, [-8 * MM, -8 * MM, -5 * MM], [8 * MM, 8 * MM, 0.2 * MM], offset)
    fields = _Fields(lesion, offset)
    assert (fields.grids is not None) == sampled
    rng = np.random.default_rng(0)
    xy = rng.uniform(-9 * MM, 9 * MM, (500, 2))  # some off the grids' box
    top, depth = rng.uniform(-1 * MM, 1 * MM, 500), rng.uniform(0.0, 6 * MM, 500)
    expected = fields(np.column_stack((xy, top - depth)))
    for which in (0, 1):
        np.testing.assert_array_equal(fields.at_depth(xy, top, depth, which), expected[which])
    assert fields.at_depth(xy[:0], top[:0], depth[:0], 1).shape == (0,)
