"""Tests of lasersim.envs.arm: physics drive to an IK target, kinematic placement (UR5 and Panda)."""

import mujoco
import numpy as np
import pytest

from lasersim.envs.arm import arm_addresses, drive_to, set_kinematic
from lasersim.envs.firing import delivered_beam
from lasersim.errors import ParameterError, ShapeError
from lasersim.rotation import incident_vector


@pytest.fixture
def fresh_arm(arm):
    """Each built-in arm's work cell, reset to pristine before and after the test."""
    arm.reset()
    yield arm
    arm.reset()


def _angle_deg(a, b):
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b)), a @ b))


@pytest.mark.parametrize(
    ("offset", "theta"),
    [
        ((0.0005, 0.0, -0.0002), (0.0, 0.0, 0.0)),
        ((0.004, -0.003, 0.0), (0.2, -0.15, 0.0)),
        ((-0.01, 0.01, 0.0), (-0.3, 0.3, 0.0)),
    ],
)
def test_physics_settles_on_the_ik_target_and_delivers_the_planned_beam(fresh_arm, offset, theta):
    fresh = fresh_arm
    center = np.asarray(fresh.config.tissue_center) + offset
    direction = incident_vector(np.array(theta))
    target = fresh.beam_ik().solve_or_raise(center, direction, fresh.home_qpos)
    result = drive_to(fresh.model, fresh.data, target.q)
    assert result.settled and result.steps <= 300
    assert result.time_s == pytest.approx(result.steps * fresh.model.opt.timestep)
    assert np.abs(fresh.data.qpos - target.q).max() <= 1e-6
    assert np.abs(fresh.data.qvel).max() <= 1e-4
    # the flat surface is 1 mm above some of these centres: compare with the line's plane hit
    hit, delivered = delivered_beam(fresh.model, fresh.data, fresh.laser_site_id, fresh.tissue_geom_id)
    assert _angle_deg(delivered, direction) < 0.1
    planned_hit = center + direction * (fresh.config.tissue_center[2] - center[2]) / direction[2]
    assert np.linalg.norm(hit - planned_hit) < 1e-4


def test_physics_and_kinematic_modes_agree(fresh_arm):
    fresh = fresh_arm
    center = np.asarray(fresh.config.tissue_center) + [0.002, 0.002, 0.0]
    direction = incident_vector(np.array([0.1, 0.1, 0.0]))
    target = fresh.beam_ik().solve_or_raise(center, direction, fresh.home_qpos)
    drive_to(fresh.model, fresh.data, target.q)
    physics = delivered_beam(fresh.model, fresh.data, fresh.laser_site_id, fresh.tissue_geom_id)
    set_kinematic(fresh.model, fresh.data, target.q)
    kinematic = delivered_beam(fresh.model, fresh.data, fresh.laser_site_id, fresh.tissue_geom_id)
    # settled within 1e-6 rad per joint: at most 6e-6 rad of beam angle, 6 um at a 1 m lever
    np.testing.assert_allclose(physics[0], kinematic[0], atol=6e-6)
    assert _angle_deg(physics[1], kinematic[1]) < np.degrees(6e-6)


def test_on_frame_is_called_every_k_steps_and_after_the_last(fresh):
    q = fresh.home_qpos + [0.01, -0.01, 0.01, 0.0, 0.0, 0.0]
    times = []
    result = drive_to(fresh.model, fresh.data, q, on_frame=lambda d: times.append(d.time), frame_every=10)
    expected = result.steps // 10 + (1 if result.steps % 10 else 0)
    assert len(times) == expected
    assert times[-1] == pytest.approx(fresh.data.time)
    np.testing.assert_allclose(np.diff(times[: result.steps // 10]), 10 * fresh.model.opt.timestep)


def test_step_bound_reports_not_settled(fresh):
    q = fresh.home_qpos + 0.05
    result = drive_to(fresh.model, fresh.data, q, max_steps=5)
    assert not result.settled and result.steps == 5
    assert result.position_error_rad > 1e-3


def test_set_kinematic_places_the_arm_at_rest(fresh):
    q = fresh.home_qpos + 0.02
    fresh.data.qvel[:] = 1.0
    set_kinematic(fresh.model, fresh.data, q)
    np.testing.assert_array_equal(fresh.data.qpos, q)
    np.testing.assert_array_equal(fresh.data.qvel, 0.0)
    np.testing.assert_array_equal(fresh.data.ctrl, q)
    check = mujoco.MjData(fresh.model)
    check.qpos[:] = q
    mujoco.mj_kinematics(fresh.model, check)
    np.testing.assert_array_equal(fresh.data.site_xpos, check.site_xpos)


def test_addresses_follow_the_actuators(fresh_arm):
    fresh = fresh_arm
    qpos_adr, dof_adr = arm_addresses(fresh.model)
    np.testing.assert_array_equal(qpos_adr, fresh.qpos_adr)
    np.testing.assert_array_equal(dof_adr, fresh.dof_adr)


def test_bad_input(fresh):
    with pytest.raises(ShapeError):
        drive_to(fresh.model, fresh.data, fresh.home_qpos[:5])
    with pytest.raises(ParameterError):
        drive_to(fresh.model, fresh.data, fresh.home_qpos, max_steps=-1)
    with pytest.raises(ParameterError):
        drive_to(fresh.model, fresh.data, fresh.home_qpos, frame_every=0)
    with pytest.raises(ParameterError):
        drive_to(fresh.model, fresh.data, fresh.home_qpos, position_tol=0.0)
