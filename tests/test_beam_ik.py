"""Tests of lasersim.planners.beam_ik: mink IK for a laser beam pose, on the UR5 and the Panda."""

import copy

import mink
import mujoco
import numpy as np
import pytest

from lasersim.errors import NonFiniteError, ParameterError, ShapeError, UnreachablePoseError
from lasersim.planners.beam_ik import BeamIK
from lasersim.rotation import incident_vector


@pytest.fixture(scope="module")
def ik(scene):
    return scene.beam_ik()


@pytest.fixture(scope="module")
def arm_ik(arm):
    return arm.beam_ik()


@pytest.fixture(scope="module")
def fast_ik(arm):
    return arm.beam_ik(gauss_newton=True)


def _site_pose(model, q):
    """Forward kinematics on a fresh MjData (independent of the solver's own data)."""
    data = mujoco.MjData(model)
    data.qpos[:] = q
    mujoco.mj_kinematics(model, data)
    site = model.site("laser").id
    return data.site_xpos[site].copy(), data.site_xmat[site].reshape(3, 3)[:, 2].copy()


def _poses(scene):
    center = np.asarray(scene.config.tissue_center)
    half = 0.4 * np.asarray(scene.config.tissue_size)
    for sx, sy in [(0, 0), (1, 1), (-1, 1), (1, -1), (-1, -1)]:
        dx, dy = sx * half[0], sy * half[1]
        for theta in [(0.0, 0.0, 0.0), (0.3, 0.0, 0.0), (0.0, -0.3, 0.0), (-0.2, 0.25, 0.0)]:
            yield center + [dx, dy, -0.001], incident_vector(np.array(theta))


def test_reaches_beam_poses_over_the_tissue(arm, arm_ik):
    scene, ik = arm, arm_ik
    q = scene.home_qpos
    lower, upper = scene.model.jnt_range.T
    for center, direction in _poses(scene):
        result = ik.solve(center, direction, q)
        assert result.converged, (center, direction, result)
        position, axis = _site_pose(scene.model, result.q)
        position_error = np.linalg.norm(position - (center - ik.standoff * direction))
        angle_error = np.degrees(np.arctan2(np.linalg.norm(np.cross(axis, direction)), axis @ direction))
        assert position_error < 5e-5 and angle_error < 0.02  # the required check: 0.05 mm, 0.02 deg
        assert position_error <= ik.position_tol + 1e-12  # and the solver's own, far tighter, tolerance
        assert result.position_error_m == pytest.approx(position_error, abs=1e-12)
        assert np.all(result.q >= lower) and np.all(result.q <= upper)
        q = result.q  # warm start, as along a raster


def test_warm_started_raster_steps_need_few_iterations(arm, arm_ik):
    scene, ik = arm, arm_ik
    q = scene.home_qpos
    center = np.asarray(scene.config.tissue_center)
    iterations = []
    for step in range(10):
        direction = incident_vector(np.array([0.01 * step, 0.0, 0.0]))
        result = ik.solve(center + [0.0005 * step, 0.0, 0.0], direction, q)
        assert result.converged
        iterations.append(result.iterations)
        q = result.q
    assert max(iterations[1:]) <= 5


def test_roll_about_the_beam_is_free(arm, arm_ik):
    """Rolling the flange (the last joint turns about the beam axis) keeps a solved pose solved."""
    scene, ik = arm, arm_ik
    center = np.asarray(scene.config.tissue_center)
    rolled = scene.home_qpos.copy()
    rolled[-1] += 0.5
    result = ik.solve(center, [0.0, 0.0, -1.0], rolled)
    assert result.converged and result.iterations == 0
    np.testing.assert_array_equal(result.q, rolled)
    # once the beam tasks move, the roll goes wherever the posture task asks
    nearby = (center + [0.001, 0.0, 0.0], incident_vector(np.array([0.05, 0.0, 0.0])))
    to_home = ik.solve(*nearby, rolled)
    to_rolled = scene.beam_ik(posture=rolled).solve(*nearby, scene.home_qpos)
    assert to_home.converged and to_rolled.converged
    assert to_home.q[-1] == pytest.approx(scene.home_qpos[-1], abs=0.05)
    assert to_rolled.q[-1] == pytest.approx(rolled[-1], abs=0.05)


def test_posture_task_picks_the_pandas_elbow_in_the_null_space(panda):
    """Seven joints for a five-dimensional beam pose: besides the roll, the elbow can swivel
    (joint 3 with its neighbours) without moving the beam. The posture task decides where
    it goes while the beam tasks converge: a posture with joint 3 turned either way drags the
    solution's joint 3 that way (from the same start), and every solution delivers the beam."""
    scene = panda
    center = np.asarray(scene.config.tissue_center) + [0.002, -0.001, 0.0]
    direction = incident_vector(np.array([0.1, -0.2, 0.0]))
    at_home = scene.beam_ik().solve(center, direction, scene.home_qpos)
    solutions = [at_home.q]
    for turn in (0.3, -0.3):
        swivelled = scene.home_qpos.copy()
        swivelled[2] += turn
        turned = scene.beam_ik(posture=swivelled).solve(center, direction, scene.home_qpos)
        assert turned.converged
        assert (turned.q[2] - at_home.q[2]) * np.sign(turn) > 0.08
        solutions.append(turned.q)
    assert at_home.converged and abs(at_home.q[2] - scene.home_qpos[2]) < 0.1
    for q in solutions:
        position, axis = _site_pose(scene.model, q)
        np.testing.assert_allclose(position, center - scene.config.standoff * direction, atol=2e-6)
        assert np.degrees(np.arccos(min(1.0, axis @ direction))) < 1e-3


def test_unreachable_pose_is_reported_not_accepted(arm, arm_ik):
    scene, ik = arm, arm_ik
    far = np.array([2.0, 0.0, 0.8])
    result = ik.solve(far, [0.0, 0.0, -1.0], scene.home_qpos)
    assert not result.converged
    position, axis = _site_pose(scene.model, result.q)
    expected = np.linalg.norm(position - (far + [0.0, 0.0, ik.standoff]))
    assert result.position_error_m == pytest.approx(expected)
    assert result.position_error_m > 0.5
    assert result.iterations < ik.max_iterations  # the stall test ends it early
    with pytest.raises(UnreachablePoseError, match="out of reach") as info:
        ik.solve_or_raise(far, [0.0, 0.0, -1.0], scene.home_qpos)
    assert info.value.position_error_m == pytest.approx(result.position_error_m)
    assert info.value.angle_error_rad == pytest.approx(result.angle_error_rad)


def test_collision_avoidance_keeps_the_tool_out_of_the_tissue(arm, arm_ik):
    """A beam pointing up would need the laser inside the block: refused, tool kept clear."""
    scene, ik = arm, arm_ik
    center = np.asarray(scene.config.tissue_center)
    result = ik.solve(center, [0.0, 0.0, 1.0], scene.home_qpos)
    assert not result.converged
    data = mujoco.MjData(scene.model)
    data.qpos[:] = result.q
    mujoco.mj_forward(scene.model, data)
    proxy = scene.model.geom("tissue_proxy").id
    for name in ("laser_nozzle", "laser_housing", "laser_flange"):
        distance = mujoco.mj_geomDistance(scene.model, data, scene.model.geom(name).id, proxy, 0.1, None)
        assert distance > 0.0, name


def test_a_large_reorientation_blocked_on_the_way_still_reaches_a_clear_pose(scene, ik):
    """From a pose tilted one way to one tilted ~60 deg the other way, the collision-limited
    path stalls against the block; the goal itself is clear, so it is solved and accepted."""
    center = np.asarray(scene.config.tissue_center) + [0.0012, -0.0006, -0.0003]
    start = ik.solve(center, incident_vector(np.array([0.386, -0.385, 0.0])), scene.home_qpos)
    assert start.converged
    direction = incident_vector(np.array([-0.280, 0.523, 0.0]))
    result = ik.solve(center, direction, start.q)
    assert result.converged
    assert ik.clearance(result.q) >= ik.minimum_distance
    position, axis = _site_pose(scene.model, result.q)
    np.testing.assert_allclose(position, center - ik.standoff * direction, atol=2e-6)
    assert np.degrees(np.arccos(min(1.0, axis @ direction))) < 1e-3


def test_same_inputs_same_answer(arm, arm_ik):
    scene, ik = arm, arm_ik
    center = np.asarray(scene.config.tissue_center) + [0.003, 0.002, 0.0]
    direction = incident_vector(np.array([0.1, -0.2, 0.0]))
    first = ik.solve(center, direction, scene.home_qpos)
    second = ik.solve(center, direction, scene.home_qpos)
    np.testing.assert_array_equal(first.q, second.q)


def test_bad_input(scene, ik):
    center = np.asarray(scene.config.tissue_center)
    with pytest.raises(ParameterError, match="zero length"):
        ik.solve(center, [0.0, 0.0, 0.0], scene.home_qpos)
    with pytest.raises(NonFiniteError):
        ik.solve([np.nan, 0.0, 0.0], [0.0, 0.0, -1.0], scene.home_qpos)
    with pytest.raises(ShapeError):
        ik.solve(center, [0.0, 0.0, -1.0], scene.home_qpos[:5])
    with pytest.raises(ParameterError, match="no site"):
        BeamIK(scene.model, site="scalpel")
    with pytest.raises(ParameterError):
        BeamIK(scene.model, standoff=0.0)


def test_beam_axis_jacobian_matches_finite_differences(arm, arm_ik):
    """The roll-free axis task's analytic Jacobian on each arm agrees with central differences."""
    scene, ik = arm, arm_ik
    configuration = mink.Configuration(scene.model)
    task = ik.axis_task
    task.set_target(incident_vector(np.array([0.2, -0.1, 0.0])))
    q = scene.home_qpos + np.resize([0.05, -0.03, 0.04, 0.02, -0.05], scene.model.nq)
    q[-1] += 0.3
    configuration.update(q)
    jacobian = task.compute_jacobian(configuration)
    step = 1e-6
    numeric = np.empty_like(jacobian)
    for j in range(scene.model.nv):
        offset = np.zeros(scene.model.nv)
        offset[j] = step
        configuration.update(q + offset)
        plus = task.compute_error(configuration)
        configuration.update(q - offset)
        minus = task.compute_error(configuration)
        numeric[:, j] = (plus - minus) / (2 * step)
    np.testing.assert_allclose(jacobian, numeric, atol=1e-8)
    assert np.linalg.matrix_rank(jacobian, tol=1e-9) == 2
    # roll free: turning the last joint (on the beam axis) leaves the misalignment |e| unchanged
    configuration.update(q)
    assert task.compute_error(configuration) @ jacobian[:, -1] == pytest.approx(0.0, abs=1e-10)


def _raster_steps(scene, tilt=0.01):
    """Warm-started raster-like poses: 1.2 mm steps along x with a slowly growing tilt."""
    center = np.asarray(scene.config.tissue_center)
    for step in range(8):
        yield center + [0.0012 * step, 0.0004 * step, 0.0], incident_vector(np.array([tilt * step, -tilt * step, 0.0]))


def test_gauss_newton_fast_path_agrees_with_the_qp(arm, fast_ik):
    """Along a raster, solve (Gauss-Newton first) and solve_qp (mink's QP alone) deliver the same
    beam pose from the same warm start, both to the solver's tolerance, at nearly the same joints."""
    scene, ik = arm, fast_ik
    q = scene.home_qpos
    for center, direction in _raster_steps(scene):
        fast, reference = ik.solve(center, direction, q), ik.solve_qp(center, direction, q)
        assert fast.converged and reference.converged
        for result in (fast, reference):
            position, axis = _site_pose(scene.model, result.q)
            assert np.linalg.norm(position - (center - ik.standoff * direction)) <= ik.position_tol
            assert np.arctan2(np.linalg.norm(np.cross(axis, direction)), axis @ direction) <= ik.angle_tol
        np.testing.assert_allclose(fast.q, reference.q, atol=1e-3)
        assert fast.iterations <= 3
        q = fast.q


def _pose_errors(scene, ik, result, center, direction):
    """Position (m) and angle (rad) error of ``result``'s beam pose, by forward kinematics on a fresh MjData."""
    position, axis = _site_pose(scene.model, result.q)
    return (np.linalg.norm(position - (center - ik.standoff * direction)),
            np.arctan2(np.linalg.norm(np.cross(axis, direction)), axis @ direction))


def test_the_fast_path_is_at_least_as_accurate_as_the_qp_over_many_pulses(arm, fast_ik):
    """60 pulses with centres over the raster's area and tilts anywhere in the episodes' box, each solved by both
    from the same warm start (the QP's last converged solution): every pose the QP reaches, the fast
    path reaches too, within the tolerances, and its median and largest position and angle errors are no larger
    than the QP's."""
    scene, ik = arm, fast_ik
    rng = np.random.default_rng(7)
    q = scene.home_qpos
    errors = {"fast": [], "qp": []}
    for _ in range(60):
        center = np.asarray(scene.config.tissue_center) + [*rng.uniform(-0.004, 0.004, 2), -0.001]
        direction = incident_vector(np.array([*rng.uniform(-0.7, 0.7, 2), 0.0]))
        fast, reference = ik.solve(center, direction, q), ik.solve_qp(center, direction, q)
        if not reference.converged:  # out of the Panda's reach from here (a third of its poses)
            continue
        for name, result in (("fast", fast), ("qp", reference)):
            position_error, angle_error = _pose_errors(scene, ik, result, center, direction)
            assert result.converged and position_error <= ik.position_tol and angle_error <= ik.angle_tol
            errors[name].append((position_error, angle_error))
        q = reference.q
    fast, reference = np.array(errors["fast"]), np.array(errors["qp"])
    assert len(fast) >= 35
    assert np.all(np.median(fast, axis=0) <= np.median(reference, axis=0))
    assert np.all(fast.max(axis=0) <= reference.max(axis=0))


def test_raster_steps_need_no_qp_with_the_fast_path(arm, arm_ik, fast_ik, monkeypatch):
    """The fast path solves warm-started raster steps without one call of mink's QP; the default solver is the QP."""
    scene, ik = arm, fast_ik
    center, direction = next(_raster_steps(scene))
    np.testing.assert_array_equal(arm_ik.solve(center, direction, scene.home_qpos).q,
                                  arm_ik.solve_qp(center, direction, scene.home_qpos).q)

    def refuse(*args, **kwargs):
        raise AssertionError("mink.solve_ik called")

    monkeypatch.setattr(mink, "solve_ik", refuse)
    q = scene.home_qpos
    for center, direction in _raster_steps(scene):
        q = ik.solve(center, direction, q).q
    with pytest.raises(AssertionError, match="solve_ik called"):
        ik.solve_qp(center, direction, scene.home_qpos)


def test_fast_path_hands_a_step_out_of_the_joint_box_to_the_qp(scene):
    """With the base joint's range narrowed around home, a pose that needs the base to turn is the
    QP's: the result stays in the box (the Gauss-Newton step alone would leave it)."""
    model = copy.deepcopy(scene.model)
    home = scene.home_qpos
    model.jnt_range[0] = home[0] - 1e-4, home[0] + 1e-4
    ik = BeamIK(model, standoff=scene.config.standoff, posture=home, gauss_newton=True)
    center = np.asarray(scene.config.tissue_center) + [0.0, 0.02, 0.0]
    result = ik.solve(center, [0.0, 0.0, -1.0], home)
    assert model.jnt_range[0, 0] <= result.q[0] <= model.jnt_range[0, 1]
    unbounded = scene.beam_ik(gauss_newton=True).solve(center, [0.0, 0.0, -1.0], home)
    assert unbounded.converged and abs(unbounded.q[0] - home[0]) > 1e-3  # the step the box refuses


def test_fast_path_hands_colliding_and_unreachable_poses_to_the_qp(scene):
    """A beam pointing up (the laser would sit in the block: Gauss-Newton's end pose is not clear)
    and a pose out of reach get exactly the QP's answer."""
    fast, reference = scene.beam_ik(gauss_newton=True), scene.beam_ik()
    center = np.asarray(scene.config.tissue_center)
    for goal, direction in ((center, [0.0, 0.0, 1.0]), (np.array([2.0, 0.0, 0.8]), [0.0, 0.0, -1.0])):
        result, expected = fast.solve(goal, direction, scene.home_qpos), reference.solve(goal, direction, scene.home_qpos)
        assert not result.converged
        np.testing.assert_array_equal(result.q, expected.q)
    with pytest.raises(ParameterError, match="gauss_newton"):
        BeamIK(scene.model, gauss_newton=1)
