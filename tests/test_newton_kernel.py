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


def _step(p, rotation, goal, v, anchors, axes, motion, q, posture, bound, weight=1e-3):
    """:func:`newton_step` on one site, without joint limits; returns (status, new q, errors)."""
    nv = q.size
    q_out, errors = q.copy(), np.zeros(2)
    status = newton_kernel.newton_step(p[None], rotation.reshape(1, 9), 0, goal, v, anchors, axes, motion, q_out,
                                       posture, weight, bound, np.full(nv, -np.inf), np.full(nv, np.inf),
                                       np.zeros(nv, bool), 1e-6, 1e-5, errors)
    return status, q_out, errors


@pytest.mark.parametrize("nv", [6, 7])
def test_the_step_is_the_normal_equations_solution_with_its_trust_region(nv):
    """Random hinge and slide chains: the kernel's step is numpy's solution of the normal equations built from
    the Jacobian columns a x (p - anchor), a (hinge), a, 0 (slide), 0 (a joint off the chain)."""
    rng = np.random.default_rng(nv)  # posture weight 1e-3: the roll row is well-conditioned for both solves
    for trial in range(50):
        rotation, p = _frame(rng)
        anchors, axes = rng.normal(size=(nv, 3)) * 0.3, rng.normal(size=(nv, 3))
        axes /= np.linalg.norm(axes, axis=1)[:, None]
        motion = np.full(nv, newton_kernel.HINGE)
        motion[1], motion[-1] = newton_kernel.SLIDE, newton_kernel.FIXED
        jacp = np.array([np.cross(a, p - x) if kind == newton_kernel.HINGE else a * (kind == newton_kernel.SLIDE)
                         for a, x, kind in zip(axes, anchors, motion)]).T
        jacr = (axes * (motion == newton_kernel.HINGE)[:, None]).T
        v = rng.normal(size=3)
        v /= np.linalg.norm(v)
        goal, q, posture = p + rng.normal(size=3) * 0.01, rng.normal(size=nv), rng.normal(size=nv)
        bound = np.full(nv, 0.15 if trial % 2 else 10.0)  # odd trials: most steps shortened
        expected = _reference_step(jacp, jacr, rotation[:, 2], p, goal, v, q, posture, 1e-3, bound)
        status, q_out, errors = _step(p, rotation, goal, v, anchors, axes, motion, q, posture, bound)
        assert status == newton_kernel.STEPPED
        np.testing.assert_allclose(q_out, expected, rtol=0, atol=1e-11)
        assert errors[0] == pytest.approx(np.linalg.norm(goal - p), rel=1e-14)
        assert errors[1] == pytest.approx(angle_between(rotation[:, 2], v), rel=1e-12)


def test_the_steps_jacobian_is_mujocos_on_both_arms(scene, panda):
    """On the UR5 and the Panda at random configurations: the same step as numpy's with mj_jacSite's Jacobians."""
    rng = np.random.default_rng(1)
    for arm in (scene, panda):
        ik = arm.beam_ik(gauss_newton=True)
        model, data, site = arm.model, mujoco.MjData(arm.model), ik.site_id
        for _ in range(20):
            data.qpos[:] = arm.home_qpos + rng.uniform(-0.5, 0.5, model.nq)
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
            mujoco.mj_jacSite(model, data, jacp, jacr, site)
            p, rotation = data.site_xpos[site].copy(), data.site_xmat[site].reshape(3, 3).copy()
            goal, v = p + rng.normal(size=3) * 0.005, -rotation[:, 2] + rng.normal(size=3) * 0.1
            v /= np.linalg.norm(v)
            bound = np.full(model.nv, 10.0)
            expected = _reference_step(jacp, jacr, rotation[:, 2], p, goal, v, data.qpos, arm.home_qpos, 1e-3, bound)
            _, q_out, _ = _step(p, rotation, goal, v, data.xanchor, data.xaxis, ik._motion, data.qpos.copy(),
                                arm.home_qpos, bound)
            np.testing.assert_allclose(q_out, expected, rtol=0, atol=1e-10)


def test_a_pose_within_tolerance_takes_no_step_and_a_step_out_of_range_fails():
    rotation, p = _frame(np.random.default_rng(0))
    anchors, axes = np.zeros((6, 3)), np.vstack((np.eye(3), np.eye(3)))
    motion = np.array([newton_kernel.SLIDE] * 3 + [newton_kernel.HINGE] * 3)
    kernel, errors = newton_kernel.newton_step, np.zeros(2)

    def step(goal, q, weight, limited):
        return kernel(p[None], rotation.reshape(1, 9), 0, goal, rotation[:, 2], anchors, axes, motion, q, np.zeros(6),
                      weight, np.full(6, 1.0), np.full(6, -1e-3), np.full(6, 1e-3), np.full(6, limited), 1e-6, 1e-5,
                      errors)

    q = np.zeros(6)
    assert step(p + 1e-7, q, 1e-8, True) == newton_kernel.CONVERGED and not q.any()
    assert step(p + 0.1, q, 1e-8, True) == newton_kernel.FAILED  # a 0.1 m step leaves the +-1 mrad box
    assert step(p + 0.1, np.zeros(6), 1e-8, False) == newton_kernel.STEPPED
    # no posture weight: the roll about the site's axis makes A^T A singular
    assert step(p + 0.1, np.zeros(6), 0.0, False) == newton_kernel.FAILED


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
