"""Tests of lasersim.tissue against closed forms and an independent scattered re-sampling."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from scipy.interpolate import griddata
from scipy.optimize import fsolve

from lasersim.beam import GaussianBeam
from lasersim.errors import NonFiniteError, ParameterError, ShapeError
from lasersim.parameters import default_beam
from lasersim.rotation import incident_vector
from lasersim.tissue import PulseResult, PulseVolumes, TargetEverywhere, TissueState, _winding_heights

BEAM = default_beam()
PULSE_VOLUME = 2.0 * np.pi * BEAM.amplitude * BEAM.sigma**2  # integral of d over a flat surface


class Constant:
    def __init__(self, phi: float) -> None:
        self.phi = phi

    def value(self, points):
        return np.full(len(points), self.phi)


class Plane:
    """Healthy below z = -depth: phi = z + depth (a signed distance)."""

    def __init__(self, depth: float) -> None:
        self.depth = depth

    def value(self, points):
        return np.asarray(points)[:, 2] + self.depth


def flat(field, n: int = 201, half: float = 0.01, **kwargs) -> TissueState:
    axis = np.linspace(-half, half, n)
    return TissueState(axis, axis, np.zeros((n, n)), field, **kwargs)


def test_perpendicular_pulse_on_flat_surface_removes_the_gaussian_volume():
    tissue = flat(Constant(1.0))
    volumes = tissue.apply_pulse([0.0, 0.0, 0.0], [0.0, 0.0, -1.0], BEAM).volumes
    assert volumes.removed == pytest.approx(PULSE_VOLUME, rel=1e-4)
    assert volumes.removed_mm3 == pytest.approx(volumes.removed * 1e9)
    centre = tissue.heights[100, 100]
    assert centre == pytest.approx(-BEAM.amplitude, abs=1e-12)


@pytest.mark.parametrize("theta", [(0.3, 0.0, 0.0), (0.5, -0.3, 0.0), (0.0, 0.75, 0.2)])
def test_tilted_pulse_conserves_volume(theta):
    # On a flat surface the image volume is |v_z| * integral(d) = 2 pi L sigma^2 at any tilt.
    tissue = flat(Constant(1.0))
    volumes = tissue.apply_pulse([0.001, -0.0005, 0.0], incident_vector(theta), BEAM).volumes
    assert volumes.removed == pytest.approx(PULSE_VOLUME, rel=1e-4)


def test_tilted_pulse_matches_scattered_image_resampling():
    # second formulation: move every node by the kinematic model, then interpolate the scattered image
    tissue = flat(Constant(1.0), n=121, half=0.006)
    v = incident_vector([0.45, 0.3, 0.0])
    center = np.array([0.0005, 0.0, 0.0])
    gx, gy = np.meshgrid(tissue.x, tissue.y)
    nodes = np.column_stack((gx.ravel(), gy.ravel(), np.zeros(gx.size)))
    image = BEAM.ablate(nodes, center, v)
    expected = griddata(image[:, :2], image[:, 2], nodes[:, :2], method="linear").reshape(gx.shape)
    tissue.apply_pulse(center, v, BEAM)
    inner = np.s_[10:-10, 10:-10]
    np.testing.assert_allclose(tissue.heights[inner], np.minimum(expected[inner], 0.0), atol=1e-5)


def _triangle_height(tissue: TissueState, heights: np.ndarray, p) -> float:
    """Height of the grid's triangle mesh (cells split along (i, j)-(i+1, j+1)) at p, written out here."""
    fx = (p[0] - tissue.x[0]) / (tissue.x[1] - tissue.x[0])
    fy = (p[1] - tissue.y[0]) / (tissue.y[1] - tissue.y[0])
    j, i = int(np.floor(fx)), int(np.floor(fy))
    tx, ty = fx - j, fy - i
    h00, h01, h10, h11 = heights[i, j], heights[i, j + 1], heights[i + 1, j], heights[i + 1, j + 1]
    if tx >= ty:  # lower triangle (i, j), (i, j+1), (i+1, j+1)
        return h00 + tx * (h01 - h00) + ty * (h11 - h01)
    return h00 + ty * (h10 - h00) + tx * (h11 - h10)


def test_pulse_on_a_crater_wall_solves_the_image_equation():
    # on a curved surface each new height is h(p) + v_z d(p) where p + v_xy d(p) = X, h the triangle mesh:
    # checked node by node with scipy's root finder (no fold at this tilt)
    tissue = flat(Constant(1.0), n=121, half=0.006)
    tissue.apply_pulse([-0.0008, 0.0, 0.0], [0.0, 0.0, -1.0], BEAM)
    heights = tissue.heights.copy()
    v = incident_vector([0.35, 0.25, 0.0])
    center = np.array([0.0005, 0.0, tissue.height_at([0.0005, 0.0])])
    (rows, cols), new = tissue.carve(center, v, BEAM)
    rng = np.random.default_rng(1)
    for i, j in zip(rng.integers(rows.start + 5, rows.stop - 5, 40), rng.integers(cols.start + 5, cols.stop - 5, 40)):
        node = np.array([tissue.x[j], tissue.y[i]])

        def residual(p, node=node):
            depth = BEAM.depth([[p[0], p[1], _triangle_height(tissue, heights, p)]], center, v)[0]
            return p + v[:2] * depth - node

        source = fsolve(residual, node, xtol=1e-12)
        assert np.abs(residual(source)).max() < 1e-10
        z = _triangle_height(tissue, heights, source)
        want = min(heights[i, j], z + v[2] * BEAM.depth([[*source, z]], center, v)[0])
        # the moved mesh is re-sampled linearly: exact up to the map's curvature over a cell (~dx^2 L / 8 sigma^2)
        assert new[i - rows.start, j - cols.start] == pytest.approx(want, abs=1e-5)


def test_a_folded_image_keeps_the_column_volume():
    # a 1D fold: x' = x - 3 (x - 20) exp(-(x - 20)^2 / 18) runs backwards near x = 20, so nodes there
    # have three preimages; the winding-weighted height is z1 - z2 + z3 (signs of dx'/dx)
    x = np.arange(41.0)
    image_x = x - 3.0 * (x - 20) * np.exp(-((x - 20) ** 2) / 18)
    image_z = 0.1 * x + 0.02 * (x - 20) ** 2
    ix, iy = np.tile(image_x, (3, 1)), np.tile([0.0, 1.0, 2.0], (41, 1)).T
    heights, winding = _winding_heights(ix, iy, np.tile(image_z, (3, 1)), 0.0, 0.0, 1.0, 1.0)
    for node in range(5, 36):
        expected = 0.0
        for k in range(40):  # segments of the piecewise-linear image
            lo, hi = image_x[k], image_x[k + 1]
            if min(lo, hi) <= node < max(lo, hi):
                t = (node - lo) / (hi - lo)
                expected += np.sign(hi - lo) * (image_z[k] + t * (image_z[k + 1] - image_z[k]))
        assert winding[1, node] == pytest.approx(1.0)
        assert heights[1, node] == pytest.approx(expected, abs=1e-6)
    folded = [node for node in range(41) if np.sum((image_x[:-1] - node) * (image_x[1:] - node) < 0) == 3]
    assert folded  # the test does exercise a fold


def test_all_target_has_no_overcut_and_all_healthy_is_all_overcut():
    target = flat(Constant(1.0))
    target_volumes = target.apply_pulse([0.0, 0.0, 0.0], incident_vector([0.4, 0.2, 0.0]), BEAM).volumes
    assert target_volumes.overcut == 0.0
    assert target_volumes.removed_target == target_volumes.removed
    assert not target.damage_mask.any()
    healthy = flat(Constant(-1.0))
    healthy_volumes = healthy.apply_pulse([0.0, 0.0, 0.0], incident_vector([0.4, 0.2, 0.0]), BEAM).volumes
    assert healthy_volumes.overcut == pytest.approx(healthy_volumes.removed, rel=1e-12)
    assert healthy_volumes.removed_target == pytest.approx(0.0, abs=1e-20)
    assert healthy_volumes.removed == pytest.approx(target_volumes.removed, rel=1e-12)


def test_target_everywhere_is_a_field_of_all_target():
    """TargetEverywhere: 1 m at every point; a state over it carves as over any all-target field, no over-cut."""
    points = np.random.default_rng(0).normal(size=(7, 3))
    np.testing.assert_array_equal(TargetEverywhere.value(points), np.ones(7))
    assert TargetEverywhere().value(np.empty((0, 3))).shape == (0,)
    everywhere, constant = flat(TargetEverywhere()), flat(Constant(0.5))
    for state in (everywhere, constant):
        for theta in ([0.4, 0.2, 0.0], [0.0, 0.0, 0.0]):
            state.apply_pulse([0.001, 0.0, 0.0], incident_vector(theta), BEAM)
    np.testing.assert_array_equal(everywhere.heights, constant.heights)
    assert everywhere.totals == constant.totals and everywhere.totals.overcut == 0.0
    assert everywhere.totals.removed_target == everywhere.totals.removed > 0.0


@pytest.mark.parametrize("depth", [0.3e-3, 0.9e-3])
def test_overcut_below_a_plane_boundary_matches_closed_form(depth):
    # integral of max(0, d - a) over the plane = 2 pi sigma^2 ((L - a) - a ln(L / a))
    amplitude, sigma = BEAM.amplitude, BEAM.sigma
    expected = 2.0 * np.pi * sigma**2 * ((amplitude - depth) - depth * np.log(amplitude / depth))
    tissue = flat(Plane(depth), n=401)
    volumes = tissue.apply_pulse([0.0, 0.0, 0.0], [0.0, 0.0, -1.0], BEAM).volumes
    assert volumes.overcut == pytest.approx(expected, rel=2e-3)
    assert volumes.removed_target == pytest.approx(volumes.removed - volumes.overcut)
    radius = sigma * np.sqrt(2.0 * np.log(amplitude / (depth + tissue.damage_threshold)))
    damaged_area = tissue.damage_mask.sum() * tissue.cell_area
    assert damaged_area == pytest.approx(np.pi * radius**2, rel=0.03)


def test_pulses_only_remove_tissue_and_totals_add_up():
    tissue = flat(Plane(1.0e-3))
    rng = np.random.default_rng(0)
    total = PulseVolumes(0.0, 0.0, 0.0)
    for _ in range(12):
        xy = rng.uniform(-0.002, 0.002, 2)
        before = tissue.heights.copy()
        center = np.array([*xy, tissue.height_at(xy)])
        total = total + tissue.apply_pulse(center, incident_vector([*rng.uniform(-0.5, 0.5, 2), 0.0]), BEAM).volumes
        assert (tissue.heights <= before).all()
    removed = float((tissue.pristine - tissue.heights).sum()) * tissue.cell_area
    assert tissue.totals.removed == pytest.approx(removed, rel=1e-12)
    assert tissue.totals.overcut == pytest.approx(total.overcut, rel=1e-12)
    assert tissue.totals.overcut == pytest.approx(tissue.overcut_depth.sum() * tissue.cell_area, rel=1e-12)
    assert tissue.n_pulses == 12


def test_reset_restores_the_pristine_surface_bit_for_bit():
    axis = np.linspace(-0.005, 0.005, 101)
    pristine = 1e-4 * np.sin(300.0 * axis)[None, :] * np.cos(200.0 * axis)[:, None]
    tissue = TissueState(axis, axis, pristine, Plane(0.5e-3))
    tissue.apply_pulse([0.0, 0.0, tissue.height_at([0.0, 0.0])], [0.1, 0.0, -1.0], BEAM)
    assert not np.array_equal(tissue.heights, pristine)
    tissue.reset()
    assert np.array_equal(tissue.heights, pristine)
    assert tissue.totals == PulseVolumes(0.0, 0.0, 0.0) and tissue.n_pulses == 0
    assert not tissue.damage_mask.any()
    with pytest.raises(ValueError):
        tissue.heights[0, 0] = 1.0  # read-only view: only pulses change the surface


def test_a_reset_restores_the_changed_window_in_place_as_a_fresh_state():
    """Tilted and vertical pulses, a pulse booked by count_pulse with its window and one without (anywhere), a
    direct write noted by mark_changed: each reset brings back a fresh state's arrays bit for bit, in the same
    objects, and the next pulse's window and heights are a fresh state's."""
    axis = np.linspace(-0.005, 0.005, 101)
    pristine = 1e-4 * np.sin(300.0 * axis)[None, :] * np.cos(200.0 * axis)[:, None]
    tissue, fresh = (TissueState(axis, axis, pristine, Plane(0.2e-3)) for _ in range(2))
    arrays = tissue._heights, tissue._overcut_depth, tissue._row_top
    assert tissue.changed_window is None
    first = tissue.apply_pulse([1e-3, -1e-3, tissue.height_at([1e-3, -1e-3])], [0.2, 0.1, -1.0], BEAM)
    second = tissue.apply_pulse([-2e-3, 0.0, tissue.height_at([-2e-3, 0.0])], [0.0, 0.0, -1.0], BEAM)
    (r0, r1), (c0, c1) = ((min(a.start, b.start), max(a.stop, b.stop)) for a, b in zip(first.window, second.window))
    assert tissue.changed_window == (slice(r0, r1), slice(c0, c1))
    changed = np.argwhere(tissue.heights != pristine)
    assert (changed.min(axis=0) >= (r0, c0)).all() and (changed.max(axis=0) < (r1, c1)).all()

    def same_as_fresh() -> None:
        assert tissue.changed_window is None and tissue.totals == fresh.totals and tissue.n_pulses == 0
        for mine, theirs in ((tissue.heights, fresh.heights), (tissue.overcut_depth, fresh.overcut_depth),
                             (tissue._row_top, fresh._row_top), (tissue._extremes(), fresh._extremes())):
            np.testing.assert_array_equal(mine, theirs)
        assert all(now is then for now, then in zip((tissue._heights, tissue._overcut_depth, tissue._row_top), arrays))
        center = [0.5e-3, 0.5e-3, fresh.height_at([0.5e-3, 0.5e-3])]
        mine, theirs = (state.predict_pulse(center, [-0.3, 0.2, -1.0], BEAM) for state in (tissue, fresh))
        assert mine.window == theirs.window and mine.volumes == theirs.volumes
        np.testing.assert_array_equal(mine.heights, theirs.heights)

    tissue.reset()
    same_as_fresh()
    tissue._heights[3, 90:] -= 1e-5  # written another way, e.g. a compiled commit, then booked
    tissue._row_top[3] = tissue._heights[3].max()
    tissue.count_pulse(PulseVolumes(0.0, 0.0, 0.0), tissue._heights[3].min(), (slice(3, 4), slice(90, 101)))
    tissue._overcut_depth[90, 2] = 1e-6
    tissue.mark_changed((slice(90, 91), slice(2, 3)))
    assert tissue.changed_window == (slice(3, 91), slice(2, 101))
    tissue.reset()
    same_as_fresh()
    with pytest.raises(ParameterError, match="window"):
        tissue.mark_changed((slice(0, 10, 2), slice(0, 3)))
    tissue._heights[-2:, :4] -= 1e-5
    tissue.mark_changed((slice(-2, None), slice(None, 4)))  # clipped to the grid: rows 99:101, columns 0:4
    assert tissue.changed_window == (slice(99, 101), slice(0, 4))
    tissue.reset()
    same_as_fresh()
    tissue._heights[50, 50] -= 1e-5
    tissue.count_pulse(PulseVolumes(0.0, 0.0, 0.0), tissue._heights[50, 50])  # no window: anywhere
    assert tissue.changed_window == (slice(0, 101), slice(0, 101))
    tissue.reset()
    same_as_fresh()


def test_same_pulses_give_identical_heights():
    runs = []
    for _ in range(2):
        tissue = flat(Plane(0.8e-3))
        for k in range(5):
            tissue.apply_pulse([k * 3e-4, 0.0, tissue.height_at([k * 3e-4, 0.0])], [0.3, 0.1, -1.0], BEAM)
        runs.append((tissue.heights.copy(), tissue.totals))
    assert np.array_equal(runs[0][0], runs[1][0]) and runs[0][1] == runs[1][1]


def test_height_at_is_exact_on_a_plane_and_surface_points_follow_the_surface():
    axis = np.linspace(0.0, 0.01, 101)
    gx, gy = np.meshgrid(axis, axis)
    tissue = TissueState(axis, axis, 0.1 * gx - 0.2 * gy + 0.003, Constant(1.0))
    xy = np.array([[0.00123, 0.00456], [0.0099, 0.0001]])
    np.testing.assert_allclose(tissue.height_at(xy), 0.1 * xy[:, 0] - 0.2 * xy[:, 1] + 0.003, atol=1e-15)
    assert isinstance(tissue.height_at([0.005, 0.005]), float)
    nodes = tissue.surface_points([0.005, 0.005], 0.0004)
    assert len(nodes) == 49  # grid nodes of pitch 0.1 mm in a 0.4 mm disc (Gauss circle number, r = 4)
    np.testing.assert_allclose(nodes[:, 2], 0.1 * nodes[:, 0] - 0.2 * nodes[:, 1] + 0.003, atol=1e-15)
    lattice = tissue.surface_points([0.00512, 0.005], 0.001, spacing=0.0005)
    assert len(lattice) == 13 and np.isclose(lattice[:, 0].mean(), 0.00512)
    np.testing.assert_allclose(lattice[:, 2], 0.1 * lattice[:, 0] - 0.2 * lattice[:, 1] + 0.003, atol=1e-15)


def test_bad_input_is_rejected_with_named_errors():
    axis = np.linspace(0.0, 0.01, 11)
    with pytest.raises(ShapeError, match="heights"):
        TissueState(axis, axis, np.zeros((10, 11)), Constant(1.0))
    with pytest.raises(ParameterError, match="evenly spaced"):
        TissueState(axis**2, axis, np.zeros((11, 11)), Constant(1.0))
    with pytest.raises(ParameterError, match="value"):
        TissueState(axis, axis, np.zeros((11, 11)), object())
    tissue = TissueState(axis, axis, np.zeros((11, 11)), Constant(1.0))
    with pytest.raises(ParameterError, match="into the tissue"):
        tissue.apply_pulse([0.005, 0.005, 0.0], [0.0, 0.0, 1.0], BEAM)
    with pytest.raises(ValueError, match="NaN"):
        tissue.apply_pulse([np.nan, 0.005, 0.0], [0.0, 0.0, -1.0], BEAM)
    with pytest.raises(ParameterError, match="no finite window"):  # its reach overflows: no NaN index
        tissue.apply_pulse([0.005, 0.005, 0.0], [0.3, 0.0, -1.0], BEAM.with_amplitude(1e308))
    assert tissue.n_pulses == 0 and not tissue.heights.any()


def test_the_kernel_is_chosen_by_name_and_falls_back_to_numpy_without_numba(monkeypatch):
    axis = np.linspace(0.0, 0.01, 11)

    def make(kernel: str) -> TissueState:
        return TissueState(axis, axis, np.zeros((11, 11)), Constant(1.0), kernel=kernel)

    assert make("auto").kernel == "numba" and make("numpy").kernel == "numpy"
    with pytest.raises(ParameterError, match="kernel must be one of"):
        make("fortran")
    real_find_spec = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name: None if name == "numba" else real_find_spec(name))
    assert make("auto").kernel == "numpy"  # the documented fallback: the reference, the same heights
    with pytest.raises(ParameterError, match="kernel 'numba' needs the numba package"):
        make("numba")


def test_a_beam_weaker_than_the_cutoff_changes_nothing():
    tissue = flat(Constant(1.0), cutoff=1e-6)
    assert tissue.apply_pulse([0.0, 0.0, 0.0], [0.0, 0.0, -1.0], GaussianBeam(5e-7, 6e-4)).volumes.removed == 0.0
    assert not tissue.heights.any()


@pytest.mark.parametrize("theta", [(0.0, 0.0, 0.0), (0.3, 0.2, 0.0)])
def test_a_beam_whose_support_reaches_no_node_changes_nothing(theta):
    # just above the cutoff the support radius is far below a cell: centred between nodes it covers none
    tissue = flat(Constant(1.0), cutoff=1e-7)
    beam = GaussianBeam(1.0000001e-7, 6e-4)
    assert beam.support_radius(1e-7) < 0.5 * 1e-4
    result = tissue.apply_pulse([5e-5, 5e-5, 0.0], incident_vector(theta), beam)
    assert result.volumes.removed == 0.0
    assert not tissue.heights.any()


def test_the_work_window_holds_every_node_a_tilted_pulse_reaches_from_a_deep_crater():
    # at the bottom of a 4 mm crater a 50 deg beam's axis crosses the pristine surface ~5 mm away
    tissue = flat(Constant(1.0), n=241, half=0.012, cutoff=1e-6)
    for _ in range(3):
        tissue.apply_pulse([0.0, 0.0, tissue.height_at([0.0, 0.0])], [0.0, 0.0, -1.0], GaussianBeam(1.5e-3, 1.2e-3))
    v = incident_vector([0.0, -np.radians(50.0), 0.0])
    center = np.array([0.0, 0.0, tissue.height_at([0.0, 0.0])])
    (rows, cols), _ = tissue.carve(center, v, BEAM)
    gx, gy = np.meshgrid(tissue.x, tissue.y)
    depth = BEAM.depth(np.column_stack((gx.ravel(), gy.ravel(), tissue.heights.ravel())), center, v)
    outside = np.ones(gx.shape, bool)
    outside[rows, cols] = False
    assert depth.reshape(gx.shape)[~outside].max() > 1e-3  # the window holds the cut ...
    assert depth.reshape(gx.shape)[outside].max() < tissue.cutoff  # ... and nothing the beam reaches is left out


def test_a_changed_cutoff_sizes_the_next_window_as_a_fresh_state_does():
    tissue = flat(Constant(1.0), cutoff=1e-6)
    center, v = np.zeros(3), incident_vector([0.2, -0.1, 0.0])
    wide = tissue.carve(center, v, BEAM)[0]
    tissue.cutoff = 1e-4  # the support radius is kept per profile and cutoff, so this must be seen
    narrow = tissue.carve(center, v, BEAM)[0]
    assert narrow == flat(Constant(1.0), cutoff=1e-4).carve(center, v, BEAM)[0]
    assert narrow[0].stop - narrow[0].start < wide[0].stop - wide[0].start


@pytest.mark.skipif(importlib.util.find_spec("numba") is None, reason="numba not installed")
def test_field_value_is_the_fields_own_under_either_kernel():
    from lasersim.sdf import SignedDistanceField

    field = SignedDistanceField(np.random.default_rng(1).normal(0.0, 1e-3, (9, 9, 5)), [-5e-3, -5e-3, -2e-3],
                                [1.25e-3, 1.25e-3, 1e-3])
    points = np.random.default_rng(2).uniform(-8e-3, 8e-3, (400, 3))  # some beyond the field's box
    for kernel in ("numba", "numpy"):
        np.testing.assert_array_equal(flat(field, kernel=kernel).field_value(points), field.value(points))
    np.testing.assert_array_equal(flat(Plane(1e-3), kernel="numba").field_value(points), points[:, 2] + 1e-3)
    tissue = flat(field, kernel="numba")
    with pytest.raises(ShapeError, match="points"):
        tissue.field_value(points[:, :2])  # the compiled lookup would read past the rows
    with pytest.raises(NonFiniteError, match="points"):
        tissue.field_value(np.array([[0.0, np.nan, 0.0]]))


def test_the_grid_is_an_own_read_only_copy():
    axis = np.linspace(0.0, 0.01, 11)
    heights = np.zeros((11, 11))
    tissue = TissueState(axis, axis, heights, Constant(1.0))
    axis[:] = 0.0  # the caller's arrays stay theirs: the grid and the surface do not follow
    heights[:] = 1.0
    np.testing.assert_array_equal(tissue.x, np.linspace(0.0, 0.01, 11))
    assert not tissue.pristine.any()
    for array in (tissue.x, tissue.y, tissue.pristine):
        with pytest.raises(ValueError):
            array[0] = 1.0


def test_a_pulse_is_predicted_without_changing_the_state_then_committed_once():
    tissue = flat(Plane(3e-4))
    tissue.apply_pulse([0.002, 0.0, 0.0], [0.0, 0.0, -1.0], BEAM)
    before = tissue.heights.copy(), tissue.overcut_depth.copy(), tissue.totals, tissue.n_pulses
    result = tissue.predict_pulse([0.0, 0.0, tissue.height_at([0.0, 0.0])], incident_vector([0.4, 0.1, 0.0]), BEAM)
    after = tissue.heights, tissue.overcut_depth, tissue.totals, tissue.n_pulses
    np.testing.assert_array_equal(after[0], before[0])
    np.testing.assert_array_equal(after[1], before[1])
    assert after[2:] == before[2:]
    assert not result.heights.flags.writeable and result.lowest == result.heights.min()
    tissue.commit(result)
    changed = tissue.heights != before[0]
    rows, cols = result.window
    assert changed.any() and not np.delete(np.delete(changed, np.r_[rows], 0), np.r_[cols], 1).any()
    cut = float((before[0] - tissue.heights).sum()) * tissue.cell_area  # an independent volume count
    assert result.volumes.removed == pytest.approx(cut, rel=1e-12)
    assert tissue.totals == before[2] + result.volumes and tissue.n_pulses == before[3] + 1
    with pytest.raises(ParameterError, match="earlier tissue state"):
        tissue.commit(result)  # stale: predicted before the commit
    stale = tissue.predict_pulse([0.0, 0.0, 0.0], [0.0, 0.0, -1.0], BEAM)
    tissue.reset()
    with pytest.raises(ParameterError, match="earlier tissue state"):
        tissue.commit(stale)


def test_the_kept_highest_node_is_the_rows_maximum_through_pulses_resets_and_falls():
    """_extremes' highest (kept between resets while its row holds it) is float(row_top.max()) after every pulse,
    a pulse carving that very row, a reset, and a state whose highest node is zero (searched each time)."""
    axis = np.linspace(-0.005, 0.005, 101)
    pristine = 1e-4 * np.sin(300.0 * axis)[None, :] * np.cos(200.0 * axis)[:, None]
    tissue = TissueState(axis, axis, pristine, Plane(0.2e-3))

    def check() -> None:
        lowest, highest = tissue._extremes()
        assert lowest == tissue._lowest and highest == float(tissue._row_top.max())
        assert np.float64(highest).tobytes() == tissue._row_top.max().tobytes()

    check()
    top_row = int(tissue._row_top.argmax())
    rows_hit = set()
    for k in range(6):  # pulses over the highest node's row: it falls, another row holds the highest
        row, col = divmod(int(tissue.heights.argmax()), axis.size)
        xy = [axis[col], axis[row]]
        rows_hit.add(row)
        tissue.apply_pulse([*xy, tissue.height_at(xy)], [0.1 * (k % 2), 0.0, -1.0], BEAM)
        check()
    assert top_row in rows_hit and int(tissue._row_top.argmax()) != top_row
    tissue.reset()  # the carved rows rise again
    check()
    assert tissue._extremes()[1] == float(pristine.max())
    narrow, long = np.linspace(-BEAM.sigma / 4, BEAM.sigma / 4, 5), np.linspace(-0.01, 0.01, 201)
    hills = np.exp(-((axis[None, :] - 3e-3) ** 2 + (axis[:, None] - 3e-3) ** 2) / 2e-7)
    hills = 1e-4 * hills + 0.6e-4 * hills[::-1, ::-1]  # a higher hill carved below the lower, far one, then a reset
    two = TissueState(axis, axis, hills, Plane(0.2e-3))
    for _ in range(3):
        two.apply_pulse([3e-3, 3e-3, two.height_at([3e-3, 3e-3])], [0.0, 0.0, -1.0], BEAM)
    assert two._extremes()[1] == float(two._row_top.max()) < 0.6e-4 + 1e-12
    two.reset()
    assert two._extremes()[1] == float(hills.max())
    raised = two._heights[5:8, 5:8] + 5e-3  # a committed result that raises a far row (made by hand)
    two.commit(PulseResult(PulseVolumes(0.0, 0.0, 0.0), (slice(5, 8), slice(5, 8)), raised, np.zeros_like(raised),
                           two._generation))
    assert two._extremes()[1] == float(two._row_top.max()) == float(raised.max())
    zero = TissueState(narrow, long, np.zeros((201, 5)), Constant(1.0))  # rows beyond the pulse at 0.0: not kept
    zero.apply_pulse([0.0, 0.0, 0.0], [0.0, 0.0, -1.0], BEAM)
    assert zero._row_top.min() < 0.0 == zero._row_top.max()
    assert zero._extremes() == (zero._lowest, 0.0) and zero._highest[0] == -1


def test_carve_nodes_without_old_heights_gives_the_same_window_and_floor():
    """old_heights=False: a tilted pulse's old is None, its window and lit floor as with it; a vertical pulse's old is
    its lit floor, as with it."""
    axis = np.linspace(-0.005, 0.005, 101)
    pristine = 1e-4 * np.sin(300.0 * axis)[None, :] * np.cos(200.0 * axis)[:, None]
    tissue = TissueState(axis, axis, pristine, Plane(0.2e-3))
    center = [0.5e-3, -0.5e-3, tissue.height_at([0.5e-3, -0.5e-3])]
    for direction in ([0.3, -0.2, -1.0], [0.0, 0.0, -1.0]):
        full = tissue.carve_nodes(center, direction, BEAM)
        lean = tissue.carve_nodes(center, direction, BEAM, old_heights=False)
        assert lean[2] == full[2] and np.array_equal(lean[0], full[0]) and np.array_equal(lean[1], full[1])
        np.testing.assert_array_equal(lean[4], full[4])
        if direction[0]:
            assert lean[3] is None and full[3] is not None
        else:
            assert lean[3] is lean[4] and np.array_equal(lean[3], full[3])
