r"""The beam IK's Gauss-Newton step compiled with numba (:meth:`lasersim.planners.BeamIK.solve`'s fast path).

One call does what a step of the fast path needs after ``mj_kinematics`` has put the site's frame
and the joints' anchors and axes in place: the pose errors, the convergence test, the site
Jacobians (a hinge's column is :math:`(a\times(p - x_a),\ a)`, a slide's :math:`(a, 0)`, the
columns ``mj_jacSite`` computes, without ``mj_comPos``), the damped normal equations, their
Cholesky solve, the trust region and the joint-box test. For the site at :math:`p` with axis
:math:`z`, the stand-off point :math:`p^*` and the beam :math:`v`:

.. math::

    e_p = \lVert p^* - p\rVert,\qquad e_a = \operatorname{atan2}(\lVert z\times v\rVert, z\cdot v),

and, unless both are within tolerance, with :math:`\omega^* = e_a\,(z\times v)/\lVert z\times v\rVert`,
:math:`A = [J_p;\ [z]_\times J_r]` and :math:`r = [p^* - p;\ z\times\omega^*]`, the step solves

.. math::

    (A^T A + w^2 I)\,\Delta q = A^T r + w^2 (q_h - q),

is shortened to :math:`\Delta q / \max_j(|\Delta q_j| / b_j)` when a joint would move more than its
bound :math:`b_j`, and is added to :math:`q` in place. A Cholesky pivot that is not positive or a
limited joint leaving its range fails the step (the caller hands the pose to the QP).

The numpy formulation of the same step costs about 25 us per iteration in NumPy's per-call
overhead for a (6, 6) system; compiled, the step is about a microsecond, so a warm-started raster
pose (two steps) is bound by MuJoCo's kinematics. Compiled on first use and cached on disk
(``cache=True``); importing this module imports numba.
"""

from __future__ import annotations

import math

import numba
import numpy as np

CONVERGED, STEPPED, FAILED = 0, 1, 2
"""What :func:`newton_step` did: the pose is within tolerance (no step), a step was taken, or it failed."""
FIXED, HINGE, SLIDE = 0, 1, 2
"""How a joint moves the site (:func:`newton_step`'s ``motion``)."""


@numba.njit(cache=True)
def newton_step(
    site_xpos: np.ndarray,
    site_xmat: np.ndarray,
    site: int,
    goal: np.ndarray,
    v: np.ndarray,
    xanchor: np.ndarray,
    xaxis: np.ndarray,
    motion: np.ndarray,
    q: np.ndarray,
    posture: np.ndarray,
    weight: float,
    bound: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    limited: np.ndarray,
    position_tol: float,
    angle_tol: float,
    errors: np.ndarray,
) -> int:
    """Test the pose and, unless converged, take one Gauss-Newton step on ``q`` in place (module docstring).

    Args:
        site_xpos, site_xmat: MuJoCo's ``data.site_xpos`` (nsite, 3) and ``data.site_xmat`` (nsite, 9).
        site: The laser site's id.
        goal: (3,) stand-off point, m; ``v``: (3,) unit beam direction.
        xanchor, xaxis: MuJoCo's ``data.xanchor`` and ``data.xaxis`` (njnt, 3) at ``q`` (``mj_kinematics``).
        motion: (nv,) per joint (joint j moves dof j): :data:`FIXED` (not between the site and the world),
            :data:`HINGE` or :data:`SLIDE`.
        q: (nv,) configuration, rad, updated in place by a step.
        posture: (nv,) posture target; ``weight``: its squared cost :math:`w^2`.
        bound: (nv,) largest move per step of each joint, rad.
        lower, upper, limited: (nv,) joint range and whether it applies.
        position_tol, angle_tol: Convergence tolerances, m and rad.
        errors: (2,) out: position and angle errors at ``q`` before the step, m and rad.

    Returns:
        :data:`CONVERGED`, :data:`STEPPED` or :data:`FAILED`.
    """
    nv = q.size
    zx, zy, zz = site_xmat[site, 2], site_xmat[site, 5], site_xmat[site, 8]
    vx, vy, vz = v[0], v[1], v[2]
    ox, oy, oz = goal[0] - site_xpos[site, 0], goal[1] - site_xpos[site, 1], goal[2] - site_xpos[site, 2]
    cx, cy, cz = zy * vz - zz * vy, zz * vx - zx * vz, zx * vy - zy * vx  # z x v
    sine = math.sqrt(cx * cx + cy * cy + cz * cz)
    position_error = math.sqrt(ox * ox + oy * oy + oz * oz)
    angle_error = math.atan2(sine, zx * vx + zy * vy + zz * vz)
    errors[0], errors[1] = position_error, angle_error
    if position_error <= position_tol and angle_error <= angle_tol:
        return CONVERGED
    scale = angle_error / sine if sine > 0.0 else 0.0  # omega* = scale * (z x v); the rows want z x omega*
    residual = np.array((ox, oy, oz, scale * (zy * cz - zz * cy), scale * (zz * cx - zx * cz),
                         scale * (zx * cy - zy * cx)))
    rows = np.zeros((6, nv))
    px, py, pz = site_xpos[site, 0], site_xpos[site, 1], site_xpos[site, 2]
    for j in range(nv):  # the site Jacobians' columns, as mj_jacSite's: hinge (a x (p - anchor), a), slide (a, 0)
        ax, ay, az = xaxis[j, 0], xaxis[j, 1], xaxis[j, 2]
        if motion[j] == HINGE:
            dx, dy, dz = px - xanchor[j, 0], py - xanchor[j, 1], pz - xanchor[j, 2]
            rows[0, j], rows[1, j], rows[2, j] = ay * dz - az * dy, az * dx - ax * dz, ax * dy - ay * dx
            rows[3, j], rows[4, j], rows[5, j] = zy * az - zz * ay, zz * ax - zx * az, zx * ay - zy * ax  # z x a
        elif motion[j] == SLIDE:
            rows[0, j], rows[1, j], rows[2, j] = ax, ay, az
    factor = np.empty((nv, nv))  # the Cholesky factor L of A^T A + w^2 I, lower triangle
    step = np.empty(nv)
    for i in range(nv):
        gradient = weight * (posture[i] - q[i])
        for k in range(6):
            gradient += rows[k, i] * residual[k]
        step[i] = gradient
        for j in range(i + 1):
            entry = weight if i == j else 0.0
            for k in range(6):
                entry += rows[k, i] * rows[k, j]
            for k in range(j):
                entry -= factor[i, k] * factor[j, k]
            if i == j:
                if entry <= 0.0:
                    return FAILED
                factor[i, i] = math.sqrt(entry)
            else:
                factor[i, j] = entry / factor[j, j]
    for i in range(nv):  # L y = g
        for k in range(i):
            step[i] -= factor[i, k] * step[k]
        step[i] /= factor[i, i]
    for i in range(nv - 1, -1, -1):  # L^T dq = y
        for k in range(i + 1, nv):
            step[i] -= factor[k, i] * step[k]
        step[i] /= factor[i, i]
    longest = 0.0
    for j in range(nv):
        longest = max(longest, abs(step[j]) / bound[j])
    for j in range(nv):
        q[j] += step[j] / longest if longest > 1.0 else step[j]
        if limited[j] and not lower[j] <= q[j] <= upper[j]:
            return FAILED
    return STEPPED


@numba.njit(cache=True)
def uncertain_pairs(
    geom_xpos: np.ndarray,
    geom_xmat: np.ndarray,
    first: np.ndarray,
    second: np.ndarray,
    radius: np.ndarray,
    half_size: np.ndarray,
    boxed: np.ndarray,
    bound: float,
    out: np.ndarray,
) -> int:
    r"""Write into ``out`` the pairs whose clearance a sphere-box bound cannot prove; return their number.

    Geom ``first[k]`` lies inside the sphere of radius ``radius[k]`` (MuJoCo's ``geom_rbound``) about its
    centre :math:`c`; when ``second[k]`` is a box (``boxed[k]``) of half sizes :math:`h` at :math:`x_b` with
    frame :math:`R_b`, the pair is at least

    .. math::

        \lVert \max(|R_b^T (c - x_b)| - h,\ 0)\rVert - r

    apart, and clear when that is ``bound`` or more. Any other pair is uncertain (the caller measures it).
    """
    count = 0
    for k in range(first.size):
        if boxed[k]:
            a, b = first[k], second[k]
            squared = 0.0
            for i in range(3):
                local = 0.0
                for j in range(3):
                    local += geom_xmat[b, 3 * j + i] * (geom_xpos[a, j] - geom_xpos[b, j])
                excess = abs(local) - half_size[k, i]
                if excess > 0.0:
                    squared += excess * excess
            if math.sqrt(squared) - radius[k] >= bound:
                continue
        out[count] = k
        count += 1
    return count
