"""Tests of lasersim.planners.newton_kernel: the fast path's compiled Gauss-Newton step and clearance bound."""

import mujoco
import numpy as np
import pytest

from lasersim.planners import newton_kernel
from lasersim.rotation import angle_between


def _reference_step(jacp, jacr, z, p, goal, v, q, posture, weight, bound):
    """The step of the module docstring in numpy: normal equations by ``np.linalg.solve``, then the trust region."""
    angle = angle_between(z, v)
    cross = np.cross(z, v)
    omega = angle * cross / np.linalg.norm(cross)
    skew = np.array([[0.0, -z[2], z[1]], [z[2], 0.0, -z[0]], [-z[1], z[0], 0.0]])
    rows = np.vstack((jacp, skew @ jacr))
    residual = np.concatenate((goal - p, np.cross(z, omega)))
    step = np.linalg.solve(rows.T @ rows + weight * np.eye(q.size), rows.T @ residual + weight * (posture - q))
    longest = np.max(np.abs(step) / bound)
    return q + (step / longest if longest > 1.0 else step)


def _frame(rng):
    """A random site frame (row-major rotation, MuJoCo's ``site_xmat`` row) and position."""
    rotation, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return rotation * np.sign(np.linalg.det(rotation)), rng.normal(size=3) * 0.1


@pytest.mark.parametrize("nv", [6, 7])
def test_the_step_is_the_normal_equations_solution_with_its_trust_region(nv):
    rng = np.random.default_rng(nv)  # posture weight 1e-3: the roll row is well-conditioned for both solves
    for trial in range(50):
        rotation, p = _frame(rng)
        jacp, jacr = rng.normal(size=(3, nv)) * 0.3, rng.normal(size=(3, nv))
        v = rng.normal(size=3)
        v /= np.linalg.norm(v)
        goal, q, posture = p + rng.normal(size=3) * 0.01, rng.normal(size=nv), rng.normal(size=nv)
        bound = np.full(nv, 0.15 if trial % 2 else 10.0)  # odd trials: most steps shortened
        expected = _reference_step(jacp, jacr, rotation[:, 2], p, goal, v, q, posture, 1e-3, bound)
        q_out, errors = q.copy(), np.zeros(2)
        status = newton_kernel.newton_step(p[None], rotation.reshape(1, 9), 0, goal, v, jacp, jacr, q_out, posture,
                                           1e-3, bound, np.full(nv, -np.inf), np.full(nv, np.inf),
                                           np.zeros(nv, bool), 1e-6, 1e-5, errors)
        assert status == newton_kernel.STEPPED
        np.testing.assert_allclose(q_out, expected, rtol=0, atol=1e-11)
        assert errors[0] == pytest.approx(np.linalg.norm(goal - p), rel=1e-14)
        assert errors[1] == pytest.approx(angle_between(rotation[:, 2], v), rel=1e-12)


def test_a_pose_within_tolerance_takes_no_step_and_a_step_out_of_range_fails():
    rotation, p = _frame(np.random.default_rng(0))
    jacp, jacr = np.eye(3, 6), np.eye(3, 6, 3)
    q, errors = np.zeros(6), np.zeros(2)
    args = (np.zeros(6), 1e-8, np.full(6, 1.0), np.full(6, -1e-3), np.full(6, 1e-3))
    kernel = newton_kernel.newton_step
    at_goal = kernel(p[None], rotation.reshape(1, 9), 0, p + 1e-7, rotation[:, 2], jacp, jacr, q, *args,
                     np.ones(6, bool), 1e-6, 1e-5, errors)
    assert at_goal == newton_kernel.CONVERGED and not q.any()
    far = kernel(p[None], rotation.reshape(1, 9), 0, p + 0.1, rotation[:, 2], jacp, jacr, q, *args,
                 np.ones(6, bool), 1e-6, 1e-5, errors)
    assert far == newton_kernel.FAILED  # a 0.1 m step leaves the +-1 mrad box
    unlimited = kernel(p[None], rotation.reshape(1, 9), 0, p + 0.1, rotation[:, 2], jacp, jacr, np.zeros(6), *args,
                       np.zeros(6, bool), 1e-6, 1e-5, errors)
    assert unlimited == newton_kernel.STEPPED
    singular = kernel(p[None], rotation.reshape(1, 9), 0, p + 0.1, rotation[:, 2], jacp, jacr, np.zeros(6),
                      np.zeros(6), 0.0, *args[2:], np.zeros(6, bool), 1e-6, 1e-5, errors)
    assert singular == newton_kernel.FAILED  # no posture weight: the roll column makes A^T A singular


def test_the_sphere_box_bound_never_claims_a_pair_closer_than_it_is(scene):
    """Over random arm configurations, every pair the bound proves clear is clear by mj_geomDistance;
    the bound proves all but at most two pairs clear at the home pose, and leaves some to measure elsewhere."""
    ik = scene.beam_ik(gauss_newton=True)
    model, data = scene.model, mujoco.MjData(scene.model)
    bound = ik.minimum_distance
    first, second, radius, half_size, boxed, out = ik._pair_bounds
    rng = np.random.default_rng(3)
    proven_clear, checked = 0, 0
    for trial in range(300):
        data.qpos[:] = scene.home_qpos if trial == 0 else scene.home_qpos + rng.uniform(-1.5, 1.5, model.nq)
        mujoco.mj_kinematics(model, data)
        count = newton_kernel.uncertain_pairs(data.geom_xpos, data.geom_xmat, first, second, radius, half_size,
                                              boxed, bound, out)
        uncertain = set(out[:count].tolist())
        if trial == 0:
            assert len(uncertain) <= 2
        for k, (a, b) in enumerate(ik.geom_pairs):
            if k not in uncertain:
                proven_clear += 1
                assert mujoco.mj_geomDistance(model, data, a, b, 1.0, None) >= bound
            checked += 1
    assert 0 < proven_clear < checked
