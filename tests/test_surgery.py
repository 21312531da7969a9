"""Tests of lasersim.envs.surgery: configuration, the per-pulse pipeline, reset, determinism, the default episode."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lasersim.envs.episode import run_episode
from lasersim.envs.heightfield import read_heights, visual_twin, write_heights
from lasersim.envs.rendering import project
from lasersim.envs.surgery import EpisodeConfig, LaserSurgery
from lasersim.errors import ConfigError, NonFiniteError, ParameterError, ShapeError
from lasersim.objective import ContourObjective
from lasersim.parameters import laser_parameters
from lasersim.rotation import incident_vector
from lasersim.sdf import SignedDistanceField
from lasersim.super_gaussian import SuperGaussianBeam
from lasersim.tissue import PulseVolumes, TissueState

SMALL = {"raster_size": [0.0024, 0.0012], "raster_spacing": 0.0012}  # 3 x 2 pulses


@pytest.fixture(scope="module")
def filmed():
    surgery = LaserSurgery(EpisodeConfig.from_dict(SMALL), render=(320, 240))
    yield surgery
    surgery.close()


def test_a_pulse_changes_physics_and_picture_and_reset_restores_both(filmed, ray_down):
    surgery = filmed
    surgery.reset()
    target = surgery.next_center()
    before_z = ray_down(surgery.scene, *target[:2])
    before = surgery.render("closeup")
    record = surgery.fire(np.zeros(3))
    after_z = ray_down(surgery.scene, *record.delivered_center[:2])
    after = surgery.render("closeup")
    # the ray sees the crater: lower by the carved depth at its centre (float32 heightfield, ~nm)
    carved = surgery.tissue.height_at(record.delivered_center[:2])
    assert after_z < before_z - 1e-3
    assert after_z == pytest.approx(carved, abs=2e-6)
    # the picture changes, and where the crater is
    changed = np.abs(after.astype(int) - before.astype(int)).sum(axis=2) > 12
    assert changed.any()
    rows, cols = np.nonzero(changed)
    pixel = project(surgery.model, surgery.data, "closeup", record.delivered_center[None], 320, 240)[0]
    assert np.hypot(np.median(cols) - pixel[0], np.median(rows) - pixel[1]) < 15
    surgery.reset()
    assert ray_down(surgery.scene, *target[:2]) == pytest.approx(before_z, abs=1e-9)
    assert np.array_equal(surgery.render("closeup"), before)
    assert np.array_equal(surgery.tissue.heights, surgery.tissue.pristine) and surgery.pulse_index == 0


def test_the_model_heightfield_is_the_tissue_after_tilted_pulses(filmed):
    """Each pulse writes only the window it changed; the model must still hold the whole surface."""
    filmed.reset()
    for theta in ([0.3, -0.2, 0.0], [-0.4, 0.1, 0.0], [0.0, 0.5, 0.0]):
        filmed.fire(np.array(theta))
    hfield, twin = filmed.scene.hfield_id, visual_twin(filmed.model, filmed.scene.hfield_id)
    windowed = read_heights(filmed.model, hfield), read_heights(filmed.model, twin)
    write_heights(filmed.model, hfield, filmed.tissue.heights)
    np.testing.assert_array_equal(windowed[0], read_heights(filmed.model, hfield))
    np.testing.assert_array_equal(windowed[1], read_heights(filmed.model, twin))
    assert not np.array_equal(windowed[0], filmed.scene.pristine_heights)


def test_side_by_side_frames_and_the_drawn_beam(filmed):
    filmed.reset()
    frame = filmed.render("side_by_side")
    assert frame.shape == (240, 640, 3) and frame.dtype == np.uint8
    assert not np.array_equal(filmed.render("wide", firing=True), filmed.render("wide"))
    depth = filmed.render("closeup", depth=True)
    assert depth.shape == (240, 320) and np.isfinite(depth).all() and depth.min() > 0


def test_delivered_beam_follows_a_tilted_plan_and_volumes_are_booked():
    surgery = LaserSurgery(EpisodeConfig.from_dict(SMALL))
    theta = np.array([0.3, -0.4, 0.0])
    record = surgery.fire(theta)
    assert record.ik.converged
    np.testing.assert_allclose(record.planned_direction, incident_vector(theta))
    assert np.degrees(record.beam_angle_error_rad) < 0.01 and record.center_error_m < 1e-5
    totals = surgery.tissue.totals
    assert record.volumes.removed == totals.removed and record.volumes.overcut == totals.overcut
    assert record.volumes.removed_target == pytest.approx(record.volumes.removed - record.volumes.overcut)
    timings = record.timings
    assert set(timings) == {"plan_s", "contour_s", "ik_s", "settle_s", "ablate_s", "ray_s", "carve_s", "write_s"}
    assert timings["ablate_s"] == pytest.approx(timings["ray_s"] + timings["carve_s"] + timings["write_s"])
    assert min(timings.values()) >= 0.0 and record.settle_steps > 0
    assert record.contour_cost_m >= 0.0 and surgery.pulse_index == 1


def test_same_seed_is_bit_identical_and_the_seed_drives_the_jitter():
    config = EpisodeConfig.from_dict({**SMALL, "raster_jitter": 2e-4})
    surgery = LaserSurgery(config, arm="kinematic")
    runs = []
    for seed in (7, 7, 8):
        result = run_episode(surgery, "perpendicular", seed)
        runs.append((surgery.raster.copy(), result.heights, [r.volumes.overcut for r in result.records],
                     [r.delivered_center.tolist() for r in result.records]))
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][1], runs[1][1])
    assert runs[0][2] == runs[1][2] and runs[0][3] == runs[1][3]
    assert not np.array_equal(runs[0][0], runs[2][0])
    assert np.abs(runs[0][0] - runs[2][0]).max() <= 4e-4  # each centre moves at most 0.2 mm per axis


def test_kinematic_and_physics_arms_carve_the_same_tissue():
    config = EpisodeConfig.from_dict(SMALL)
    heights = [run_episode(LaserSurgery(config, arm=arm), "perpendicular").heights for arm in ("physics", "kinematic")]
    assert np.abs(heights[0] - heights[1]).max() < 1e-6


def test_the_point_robot_never_touches_the_arm_and_carves_as_the_kinematic_arm(monkeypatch):
    config = EpisodeConfig.from_dict(SMALL)
    surgery = LaserSurgery(config, arm="none")
    monkeypatch.setattr(surgery.ik, "solve", lambda *args: pytest.fail("arm='none' ran the IK"))
    thetas = np.random.default_rng(3).uniform(-0.5, 0.5, (surgery.n_pulses, 3)) * [1.0, 1.0, 0.0]
    surgery.reset()
    state = surgery._arm_state(), surgery.data.qpos.copy(), surgery.data.ctrl.copy()
    records = [surgery.fire(theta) for theta in thetas]
    np.testing.assert_array_equal(surgery._arm_state(), state[0])
    np.testing.assert_array_equal(surgery.data.qpos, state[1])
    np.testing.assert_array_equal(surgery.data.ctrl, state[2])
    for record in records:
        np.testing.assert_array_equal(record.delivered_direction, record.planned_direction)
        assert record.center_error_m < 1e-6 and record.ik.converged and record.settle_steps == 0
    np.testing.assert_array_equal(surgery.laser_axis(), records[-1].planned_direction)
    kinematic = LaserSurgery(config, arm="kinematic")
    for theta in thetas:
        assert kinematic.fire(theta).ik.converged
    difference = np.abs(surgery.tissue.heights - kinematic.tissue.heights).max()
    assert difference < 1e-5 and np.abs(surgery.tissue.heights - surgery.tissue.pristine).max() > 1e-3


def test_episode_state_and_policy_errors():
    surgery = LaserSurgery(EpisodeConfig.from_dict({"raster_size": [0.0, 0.0]}), arm="kinematic")
    assert surgery.n_pulses == 1
    with pytest.raises(ConfigError, match="unknown policy"):
        surgery.plan("greedy")
    np.testing.assert_array_equal(surgery.plan("perpendicular"), np.zeros(3))
    surgery.fire(np.zeros(3))
    assert surgery.done
    with pytest.raises(ConfigError, match="episode is over"):
        surgery.next_center()
    with pytest.raises(ConfigError, match="arm"):
        LaserSurgery(arm="teleport")


def test_config_round_trip_and_bad_configs(tmp_path):
    default = EpisodeConfig.default()
    assert EpisodeConfig() == default  # the dataclass defaults are assets/default_episode.json
    assert EpisodeConfig.from_dict(default.to_dict()) == default
    path = tmp_path / "episode.json"
    path.write_text(json.dumps({"raster_spacing": 0.0015}))
    assert EpisodeConfig.from_json(path).raster_spacing == 0.0015
    assert EpisodeConfig.from_json(path).boundary == default.boundary  # missing keys from the default
    with pytest.raises(ConfigError, match="unknown episode config key"):
        EpisodeConfig.from_dict({"raster_spacin": 0.001})
    with pytest.raises(ConfigError, match="unknown scene key"):
        EpisodeConfig.from_dict({"scene": {"tissue_centre": [0, 0, 0]}})
    with pytest.raises(ConfigError, match="boundary"):
        EpisodeConfig.from_dict({"boundary": {"kind": "gaussian_bowl", "depth": 0.003}})
    with pytest.raises(ConfigError, match="raster_spacing"):
        EpisodeConfig.from_dict({"raster_spacing": -1.0})
    with pytest.raises(ConfigError, match="theta_lower"):
        EpisodeConfig.from_dict({"theta_lower": [0.1, 0.0, 0.0], "theta_upper": [0.0, 0.0, 0.0]})
    with pytest.raises(ConfigError, match="unknown planner 'newton'"):
        EpisodeConfig.from_dict({"planner": {"method": "newton"}})
    with pytest.raises(ConfigError, match="no option stepsize"):
        EpisodeConfig.from_dict({"planner": {"method": "proj_gd_selection", "stepsize": 10.0}})
    path.write_text("{not json")
    with pytest.raises(ConfigError, match="not valid JSON"):
        EpisodeConfig.from_json(path)
    with pytest.raises(ConfigError, match="cannot read"):
        EpisodeConfig.from_json(tmp_path / "missing.json")
    with pytest.raises(ConfigError, match="target outside the tissue"):
        LaserSurgery(EpisodeConfig.from_dict({"raster_center": [0.02, 0.0]}))
    bowl_aside = {"kind": "tilted_plane", "slope": 0.5, "azimuth": 0.0, "offset": 0.002}
    with pytest.raises(ConfigError, match="over healthy tissue"):
        LaserSurgery(EpisodeConfig.from_dict({"boundary": bowl_aside}))


# -- the default episode, one run per policy ---------------------------------------------------
@pytest.fixture(scope="module")
def default_runs():
    surgery = LaserSurgery()
    runs = {policy: run_episode(surgery, policy) for policy in ("perpendicular", "planner")}
    runs["planner_again"] = run_episode(surgery, "planner")
    return surgery, runs


def _totals(result):
    return (sum(r.volumes.removed_target for r in result.records), sum(r.volumes.overcut for r in result.records))


def test_default_episode_perpendicular_pulses_damage_healthy_tissue(default_runs):
    _, runs = default_runs
    target, overcut = _totals(runs["perpendicular"])
    assert overcut > 0.02 * target  # the comparison means something


def test_default_episode_planner_cuts_at_most_a_tenth_of_the_overcut(default_runs):
    _, runs = default_runs
    perpendicular_target, perpendicular_overcut = _totals(runs["perpendicular"])
    planner_target, planner_overcut = _totals(runs["planner"])
    assert planner_overcut <= 0.10 * perpendicular_overcut
    assert planner_target >= 0.90 * perpendicular_target


def test_default_episode_delivers_the_planned_beams(default_runs):
    _, runs = default_runs
    for result in (runs["planner"], runs["perpendicular"]):
        assert np.median([np.degrees(r.beam_angle_error_rad) for r in result.records]) <= 0.1
        assert np.median([r.center_error_m for r in result.records]) <= 1e-4
        assert all(r.ik.converged and r.settled for r in result.records)
    assert max(np.degrees(np.arccos(-r.planned_direction[2])) for r in runs["planner"].records) > 5.0


def test_default_episode_same_seed_same_result_bit_for_bit(default_runs):
    _, runs = default_runs
    first, again = runs["planner"], runs["planner_again"]
    assert np.array_equal(first.heights, again.heights)
    assert [r.volumes.overcut for r in first.records] == [r.volumes.overcut for r in again.records]
    assert [r.planned_theta.tolist() for r in first.records] == [r.planned_theta.tolist() for r in again.records]


def test_a_cavity_deeper_than_the_heightfield_is_a_clear_error():
    surgery = LaserSurgery(EpisodeConfig.from_dict({"raster_size": [0.0, 0.0], "raster_passes": 8}), arm="kinematic")
    with pytest.raises(ConfigError, match="deeper than the heightfield"):
        run_episode(surgery, "perpendicular")


def test_fire_is_a_transaction_and_takes_a_commanded_centre():
    surgery = LaserSurgery(EpisodeConfig.from_dict(SMALL), arm="kinematic")
    surgery.fire(np.zeros(3))
    heights, qpos, totals = np.array(surgery.tissue.heights), surgery.data.qpos.copy(), surgery.tissue.totals
    for kwargs, error in (
        ({"theta": [0.0, 0.0]}, ShapeError),
        ({"theta": np.zeros(3), "amplitude": -1e-3}, ParameterError),
        ({"theta": np.zeros(3), "center": [1.0, 0.0]}, ParameterError),
        ({"theta": np.zeros(3), "plan_s": np.nan}, NonFiniteError),
        ({"theta": [1.5707, 0.0, 0.0]}, ParameterError),  # the arm moves, the carve refuses the grazing beam
    ):
        hfield = np.array(surgery.model.hfield_data)
        with pytest.raises(error):
            surgery.fire(**kwargs)
        assert surgery.pulse_index == 1 and surgery.tissue.totals == totals and surgery.tissue.n_pulses == 1
        np.testing.assert_array_equal(surgery.tissue.heights, heights)
        np.testing.assert_array_equal(surgery.data.qpos, qpos)
        np.testing.assert_array_equal(surgery.model.hfield_data, hfield)
    xy = surgery.raster[3, :2] + [2e-4, -1e-4]  # off the raster's next centre
    record = surgery.fire(np.zeros(3), center=xy, plan_s=0.25)
    np.testing.assert_allclose(record.delivered_center[:2], xy, atol=1e-6)
    assert record.timings["plan_s"] == 0.25 and record.index == 1 and surgery.pulse_index == 2


# -- model mismatch: the tissue's true profile versus the nominal one ---------------------------
FLAT_TOPPED = {"kind": "super_gaussian", "amplitude_mm": 1.2, "sigma_mm": 0.8, "shape_exponent": 2.0}


def test_an_explicit_tissue_profile_equal_to_the_nominal_one_is_bit_identical(default_runs):
    surgery, runs = default_runs
    assert surgery.tissue_beam is surgery.beam  # no tissue_profile: the nominal profile itself
    same = LaserSurgery({"tissue_profile": "co2_paper"})
    assert same.tissue_beam is not same.beam
    result = run_episode(same, "planner")
    np.testing.assert_array_equal(result.heights, runs["planner"].heights)
    assert [r.volumes for r in result.records] == [r.volumes for r in runs["planner"].records]
    assert [r.contour_cost_m for r in result.records] == [r.contour_cost_m for r in runs["planner"].records]


def test_a_commanded_amplitude_scales_an_equal_tissue_profile_bit_identically():
    surgeries = [LaserSurgery(EpisodeConfig.from_dict({**SMALL, **extra}), arm="kinematic")
                 for extra in ({}, {"tissue_profile": "co2_paper"})]
    records = [s.fire([0.2, -0.1, 0.0], amplitude=0.7 * s.beam.amplitude) for s in surgeries]
    assert records[0].volumes == records[1].volumes
    np.testing.assert_array_equal(surgeries[0].tissue.heights, surgeries[1].tissue.heights)


def test_the_tissue_is_carved_by_its_true_profile_and_the_planner_sees_the_nominal_one():
    surgery = LaserSurgery(EpisodeConfig.from_dict({**SMALL, "tissue_profile": FLAT_TOPPED}), arm="kinematic")
    true, nominal = surgery.tissue_beam, surgery.beam
    assert true == SuperGaussianBeam(1.2e-3, 0.8e-3, 2.0) and nominal == laser_parameters("co2_paper").beam
    assert surgery.view().beam is nominal and surgery.objective().beam is nominal
    assert true.plane_integral() > 1.1 * nominal.plane_integral()
    # A perpendicular pulse moves every surface point straight down by d(s): it removes the plane integral.
    record = surgery.fire(np.zeros(3))  # on the flat pristine surface
    assert record.volumes.removed == pytest.approx(true.plane_integral(), rel=1e-4)
    record = surgery.fire(np.zeros(3), amplitude=0.5 * nominal.amplitude)  # the true profile at half its peak
    assert record.volumes.removed == pytest.approx(0.5 * true.plane_integral(), rel=1e-4)
    # The recorded contour cost is the nominal (Gaussian) model's, not the true one's.
    xy = surgery.raster[2, :2] + [-2e-3, 0.0]  # 0.8 mm left of the raster's centre: near the sloped margin
    theta = np.array([0.3, 0.0, 0.0])
    points, center = surgery.contour_points(xy), surgery.pulse_center(xy)
    costs = [ContourObjective(beam, surgery.field, points, center, eps=surgery.config.eps).value(theta)
             for beam in (laser_parameters("co2_paper").beam, true)]
    record = surgery.fire(theta, center=xy)
    assert record.contour_cost_m == costs[0] and costs[0] > 1.1 * costs[1] > 0.0


def test_use_profiles_swaps_either_profile_between_episodes_and_checks_it():
    surgery = LaserSurgery(EpisodeConfig.from_dict(SMALL), arm="kinematic")
    nominal, true = surgery.beam, SuperGaussianBeam(1.2e-3, 0.8e-3, 2.0)
    surgery.use_profiles(tissue_beam=true)
    assert surgery.beam is nominal and surgery.tissue_beam is true
    assert run_episode(surgery, "perpendicular").records[0].volumes.removed == pytest.approx(true.plane_integral(),
                                                                                              rel=1e-4)
    surgery.use_profiles(beam=true)
    surgery.reset()
    assert surgery.view().beam is true and surgery.objective().beam is true
    for bad, error in (({"tissue_beam": "co2_paper"}, ParameterError),
                       ({"beam": SuperGaussianBeam(1.2e-3, 0.02, 2.0)}, ConfigError)):  # a 10 cm wide footprint
        with pytest.raises(error):
            surgery.use_profiles(**bad)
        assert surgery.beam is true and surgery.tissue_beam is true


def test_a_reset_restores_the_heightfield_whatever_happened_to_the_tissue():
    """MuJoCo's heightfield keeps its own box of written windows: a caller's tissue.reset() before the surgery's
    reset, a replaced tissue (set_target, or assigned) leave cuts in it that the reset must still remove; a moved arm
    of the point robot's surgery (moved by the caller) goes home."""
    surgery = LaserSurgery(EpisodeConfig.from_dict(SMALL), arm="none")
    pristine, home = np.array(surgery.model.hfield_data), surgery.data.qpos.copy()

    def carve() -> None:
        for theta in ([0.0, 0.0, 0.0], [0.3, -0.2, 0.0]):
            surgery.fire(np.array(theta))
        assert not np.array_equal(surgery.model.hfield_data, pristine)

    for spoil in (lambda: surgery.tissue.reset(),
                  lambda: surgery.set_target(surgery.lesion, SignedDistanceField(
                      surgery.field.values, surgery.field.origin, surgery.field.spacing), surgery._base_raster),
                  lambda: setattr(surgery, "tissue", TissueState(*(getattr(surgery.tissue, name) for name in
                                                                  ("x", "y", "pristine", "field"))))):
        surgery.reset()
        carve()
        spoil()
        assert surgery.tissue.changed_window is None
        surgery.reset()
        np.testing.assert_array_equal(surgery.model.hfield_data, pristine)
    surgery.fire(np.zeros(3))
    surgery.data.qpos[0] += 0.1
    surgery.reset()
    np.testing.assert_array_equal(surgery.data.qpos, home)
    np.testing.assert_array_equal(surgery.model.hfield_data, pristine)


def test_set_target_with_the_tissues_field_keeps_the_tissue_and_the_next_episode_is_a_fresh_ones():
    """The field the surgery's own tissue carves against already keeps that tissue (its compiled field arrays too),
    pristine at once: its pulses are a fresh tissue's, bit for bit (another field object, even equal, gets a fresh
    tissue)."""
    surgery, fresh = (LaserSurgery(EpisodeConfig.from_dict(SMALL), arm="none") for _ in range(2))
    thetas = [np.array([0.3, -0.2, 0.0]), np.array([-0.1, 0.25, 0.0]), np.zeros(3)]
    for theta in thetas:
        surgery.fire(theta)
    tissue, arrays = surgery.tissue, surgery.tissue._field_arrays
    assert arrays is not None  # built by the pulses
    surgery.set_target(surgery.lesion, surgery.field, surgery._base_raster)
    assert surgery.tissue is tissue and tissue._field_arrays is arrays
    assert tissue.changed_window is None and tissue.n_pulses == 0 and tissue.totals == PulseVolumes(0.0, 0.0, 0.0)
    np.testing.assert_array_equal(tissue.heights, tissue.pristine)
    fresh.set_target(fresh.lesion, SignedDistanceField(fresh.field.values, fresh.field.origin, fresh.field.spacing),
                     fresh._base_raster)
    assert fresh.tissue._field_arrays is None
    surgery.reset()
    fresh.reset()
    for theta in thetas:
        a, b = surgery.fire(theta), fresh.fire(theta)
        assert (a.volumes, a.window) == (b.volumes, b.window)
    for name in ("heights", "overcut_depth"):
        np.testing.assert_array_equal(getattr(surgery.tissue, name), getattr(fresh.tissue, name))
    assert surgery.tissue.totals == fresh.tissue.totals
    np.testing.assert_array_equal(surgery.model.hfield_data, fresh.model.hfield_data)


def test_set_target_replaces_a_tissue_assigned_from_outside_or_whose_settings_changed():
    """Only the tissue the surgery built, its settings unchanged, is kept: a tissue assigned from outside on the same
    field, or the own tissue after its cutoff or damage threshold changed, gives way to a fresh default one."""
    surgery = LaserSurgery(EpisodeConfig.from_dict(SMALL), arm="none")
    default = TissueState(*(getattr(surgery.tissue, name) for name in ("x", "y", "pristine", "field")))
    assigned = TissueState(*(getattr(surgery.tissue, name) for name in ("x", "y", "pristine", "field")),
                           depth_samples=7, damage_threshold=1e-3, kernel="numpy")
    surgery.tissue = assigned
    surgery.set_target(surgery.lesion, surgery.field, surgery._base_raster)
    assert surgery.tissue is not assigned
    for name, value in (("cutoff", 1e-4), ("damage_threshold", 1e-3)):
        own = surgery.tissue
        surgery.set_target(surgery.lesion, surgery.field, surgery._base_raster)
        assert surgery.tissue is own  # unchanged settings: kept
        setattr(own, name, value)
        surgery.set_target(surgery.lesion, surgery.field, surgery._base_raster)
        assert surgery.tissue is not own
        for setting in ("cutoff", "depth_samples", "damage_threshold", "kernel"):
            assert getattr(surgery.tissue, setting) == getattr(default, setting)


def test_use_profiles_after_set_target_checks_the_profiles_not_the_raster():
    """After set_target (a resection's lattice, whose target checks its own fit) use_profiles checks the
    profiles' types; the ablation raster's footprint test no longer applies."""
    surgery = LaserSurgery(EpisodeConfig.from_dict(SMALL), arm="none")
    wide = SuperGaussianBeam(1.2e-3, 0.02, 2.0)  # a 10 cm footprint: refused over the ablation raster
    with pytest.raises(ConfigError, match="outside the tissue"):
        surgery.use_profiles(tissue_beam=wide)
    surgery.set_target(surgery.lesion, surgery.field, surgery.raster[:2, :2])
    surgery.use_profiles(tissue_beam=wide)
    assert surgery.tissue_beam is wide
    with pytest.raises(ParameterError, match="tissue_beam"):
        surgery.use_profiles(tissue_beam="co2_paper")
    assert surgery.tissue_beam is wide


def test_the_gauss_newton_ik_delivers_the_qps_beam_to_its_tolerances():
    """ik_solver="gauss_newton" fires the same raster as the QP to within the IK's tolerances (not to the bit)."""
    runs = {}
    for solver in ("qp", "gauss_newton"):
        surgery = LaserSurgery(EpisodeConfig.from_dict({**SMALL, "ik_solver": solver}), arm="kinematic")
        surgery.reset()
        runs[solver] = [surgery.fire(np.array([0.1 * k, -0.05 * k, 0.0])) for k in range(surgery.n_pulses)]
        assert surgery.ik._newton == (solver == "gauss_newton")
    for qp, fast in zip(runs["qp"], runs["gauss_newton"]):
        assert qp.ik.converged and fast.ik.converged
        np.testing.assert_allclose(fast.delivered_center, qp.delivered_center, atol=5e-6)
        np.testing.assert_allclose(fast.delivered_direction, qp.delivered_direction, atol=5e-5)
        assert fast.volumes.removed == pytest.approx(qp.volumes.removed, rel=1e-3)
