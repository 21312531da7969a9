"""near_critical: a 0.3-1 mm tube 0.2-1.5 mm from the margin, measured on the generated geometry."""

import numpy as np
import pytest

from lasersim.critical_lesion import NearCritical
from lasersim.errors import ConfigError, ParameterError
from lasersim.lesion import Lesion, lesion_from_config
from lasersim.lesion_generators import generate
from lasersim.resection_metrics import ResectionGrid
from lasersim.scan import save_scan
from lasersim.sdf import SignedDistanceField

MM = 1e-3


def clearance(lesion):
    """Tube wall to target: the boundary's zero crossings found from phi on fine columns, against the tube axis."""
    pitch = 0.2 * MM
    axis = np.arange(-8 * MM, 8 * MM + 0.5 * pitch, pitch)
    coarse = ResectionGrid(axis, axis, np.zeros((len(axis),) * 2), lesion.base)
    gx, gy = np.meshgrid(axis, axis)
    bottom = np.column_stack((gx.ravel(), gy.ravel(), -coarse.reach.ravel()))[coarse.footprint.ravel()]
    nearest = bottom[np.argmin(lesion.axis_distance(bottom))]
    fine_pitch = 0.02 * MM
    fx = nearest[0] + np.arange(-1 * MM, 1 * MM + 1e-9, fine_pitch)
    fy = nearest[1] + np.arange(-1 * MM, 1 * MM + 1e-9, fine_pitch)
    fine = ResectionGrid(fx, fy, np.zeros((len(fy), len(fx))), lesion.base, step=0.01 * MM)
    hx, hy = np.meshgrid(fx, fy)
    points = np.column_stack((hx.ravel(), hy.ravel(), -fine.reach.ravel()))[fine.footprint.ravel()]
    return float(lesion.axis_distance(np.vstack((points, bottom))).min()) - 0.5 * lesion.diameter


@pytest.mark.parametrize("seed", range(4))
def test_tube_diameter_and_clearance_are_in_range(seed):
    lesion = generate("near_critical", seed)
    assert 0.3 * MM <= lesion.diameter <= 1.0 * MM
    gap = clearance(lesion)
    assert 0.2 * MM <= gap <= 1.5 * MM
    assert max(lesion.start[2], lesion.end[2]) + 0.5 * lesion.diameter < 0.0  # under the surface
    rng = np.random.default_rng(seed)
    inside = np.array(lesion.start) + rng.uniform(0, 1, (500, 1)) * (np.array(lesion.end) - lesion.start)
    inside += rng.normal(0, 1, (500, 3)) * 0.1 * lesion.diameter
    in_tube = lesion.critical_distance(inside) > 0
    assert in_tube.any() and (lesion.signed_distance(inside[in_tube]) < 0).all()  # the tube spares the target


def test_critical_distance_is_radius_minus_axis_distance():
    lesion = NearCritical({"kind": "gaussian_bowl", "depth": 1 * MM, "width": 1 * MM},
                          (-5 * MM, 0.0, -2 * MM), (5 * MM, 0.0, -2 * MM), 0.6 * MM)
    points = np.array([[0.0, 0.0, -2 * MM], [1 * MM, 0.3 * MM, -2 * MM], [7 * MM, 0.0, -2 * MM]])
    np.testing.assert_allclose(lesion.critical_distance(points), [0.3 * MM, 0.0, -1.7 * MM], atol=1e-15)
    np.testing.assert_array_equal(lesion.signed_distance(points), lesion.base.signed_distance(points))


def test_bad_tubes_are_named_errors():
    base = {"kind": "gaussian_bowl", "depth": 1 * MM, "width": 1 * MM}
    with pytest.raises(ParameterError, match="start and end"):
        NearCritical(base, (0, 0, -1), (0, 0, -1), 0.5 * MM)
    with pytest.raises(ConfigError, match="diameter"):
        lesion_from_config({"kind": "near_critical", "lesion": base, "start": [0, 0, -1], "end": [1, 0, -1],
                            "diameter": -1.0})


def test_equal_draws_are_equal_and_hash_alike():
    first, second = generate("near_critical", 1), generate("near_critical", 1)
    assert first == second and hash(first) == hash(second) and first != generate("near_critical", 2)


def test_the_bounded_clearance_test_answers_as_the_unbounded_distance():
    """``_closer`` asks the tree only for neighbours near ``gap + radius``: the same answer as the least distance of
    every axis sample, also for clearances within rounding of the gap."""
    from scipy.spatial import cKDTree

    from lasersim.critical_lesion import CLEARANCE_PITCH, _closer

    rng = np.random.default_rng(4)
    surface = rng.uniform(-3 * MM, 3 * MM, (4000, 3))
    tree = cKDTree(surface)
    answers = []
    for _ in range(200):
        start, end = rng.uniform(-5 * MM, 5 * MM, (2, 3))
        radius = rng.uniform(0.1, 0.5) * MM
        count = int(np.ceil(np.linalg.norm(end - start) / CLEARANCE_PITCH)) + 1
        axis = start + np.linspace(0.0, 1.0, count)[:, None] * (end - start)
        exact = float(tree.query(axis)[0].min()) - radius
        for gap in (rng.uniform(0.0, 2.0) * MM, exact, np.nextafter(exact, np.inf), np.nextafter(exact, -np.inf)):
            if gap >= 0.0:
                answers.append(_closer(tree, start, end, radius, gap))
                assert answers[-1] == (exact < gap)
    assert 0 < sum(answers) < len(answers)  # both answers met


@pytest.mark.parametrize("seed", [3, 5, 8])  # terraced, blob, blob bases
def test_the_field_is_the_wrapped_depth_lesions_field_bit_for_bit(seed, monkeypatch):
    lesion = generate("near_critical", seed)
    args = ([-7e-3, -6e-3, -5e-3], [6e-3, 7e-3, 2e-4], 2e-4)
    offset = [1e-4, 2e-4, 0.0]
    points_field = Lesion.field(lesion, *args, offset=offset)
    monkeypatch.setattr(SignedDistanceField, "from_function", None)  # from the columns: no points sampled
    field = lesion.field(*args, offset=offset)
    np.testing.assert_array_equal(field.values.view(np.int64), points_field.values.view(np.int64))


def test_a_wrapped_scan_is_sampled_on_the_grid_asked_for(tmp_path):
    axis = (np.arange(20) - 9.5) * 0.25e-3
    x, y, z = np.meshgrid(axis, axis, -np.arange(12) * 0.25e-3, indexing="ij")
    save_scan(tmp_path / "scan.npz", (x**2 + y**2 < 1.5e-3**2) & (z > -1.5e-3) | (z > 0), [0.25e-3] * 3,
              [axis[0], axis[0], -11 * 0.25e-3])
    lesion = lesion_from_config({"kind": "near_critical", "lesion": {"kind": "scan", "path": str(tmp_path / "scan.npz")},
                                 "start": [-3e-3, 0.0, -2.5e-3], "end": [3e-3, 0.0, -2.5e-3], "diameter": 0.5e-3})
    args = ([-4e-3, -4e-3, -4e-3], [4e-3, 4e-3, 0.5e-3], 0.2e-3)
    field, points_field = lesion.field(*args), Lesion.field(lesion, *args)
    assert field.values.shape == points_field.values.shape == (41, 41, 24)
    np.testing.assert_array_equal(field.values, points_field.values)
