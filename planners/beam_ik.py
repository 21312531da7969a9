r"""Inverse kinematics for a laser beam pose, with mink.

A beam pose is an ablation centre :math:`c` on the tissue and a unit direction
:math:`v` (from the laser into the tissue). The laser site (its +z is the beam) must
sit at the stand-off point :math:`p^* = c - s\,v` with its z-axis along :math:`v`;
the roll about the beam is free. Tasks, solved by mink's differential IK (a QP per
iteration, ``daqp``):

* position: a :class:`mink.FrameTask` on the site with zero orientation cost;
* beam axis: :class:`mink.AxisAlignTask` (error :math:`a - R^T v`, rank two: roll free);
* posture: a weak :class:`mink.PostureTask` that picks the roll and keeps the arm
  near its home configuration (weak enough that its pull on the beam pose is far
  below the tolerances: its steady-state bias scales with ``posture_cost**2``); on an
  arm with more than five joints the beam tasks leave a null space (the roll, and on
  a seven-joint arm such as the Panda also the elbow swivel), which only the posture
  task steers;

under :class:`mink.ConfigurationLimit`, :class:`mink.VelocityLimit` (the step per
iteration is at most ``velocity * dt``) and, when collision pairs are given,
:class:`mink.CollisionAvoidanceLimit` (e.g. arm and tool geoms against box proxies of
the tissue block and the table).

Iteration stops when both remaining errors are below tolerance,

.. math::

    \lVert p(q) - p^* \rVert \le \text{position\_tol},\qquad
    \angle\big(z(q), v\big) = \operatorname{atan2}(\lVert z \times v\rVert, z\cdot v)
    \le \text{angle\_tol},

or when ``max_iterations`` ran out, the errors stopped improving (1 % in 20
iterations) or a step's QP had no solution (an unreachable pose): then
:attr:`IKResult.converged` is ``False`` and the remaining errors are
reported.

Fast path (``gauss_newton=True``; off by default in this class, on in the episodes, whose
``EpisodeConfig.ik_solver`` defaults to ``"gauss_newton"``; :meth:`BeamIK.solve` then tries it first,
:meth:`BeamIK.solve_qp` is mink alone): from a warm start a few Gauss-Newton steps on the same three
tasks reach the pose without building a QP, each compiled
(:func:`lasersim.planners.newton_kernel.newton_step`). With the site Jacobians :math:`J_p, J_r`
(``mj_jacSite``'s columns, built in the kernel), the axis :math:`z`,
the rotation :math:`\omega^* = \angle(z, v)\,(z\times v)/\lVert z\times v\rVert` that turns
:math:`z` onto :math:`v`, the posture :math:`q_h` and :math:`w` = ``posture_cost``, a step solves

.. math::

    \min_{\Delta q}\ \lVert J_p\Delta q - (p^* - p)\rVert^2
    + \lVert [z]_\times (J_r\Delta q - \omega^*)\rVert^2
    + w^2 \lVert \Delta q - (q_h - q)\rVert^2

(:math:`[z]_\times` drops the roll, which the posture task alone steers, as in the QP). A
step longer than ``max_velocity * dt`` on a joint is shortened to that bound (a trust
region, as the QP's velocity limit). It iterates until both errors are within
:data:`NEWTON_MARGIN` of the tolerances (converging quadratically, at most a step more than the
tolerances themselves need; the floor is the posture task's bias, about 1e-8 m), so its poses are
more accurate than the QP's, which stops at the tolerances (``lasersim bench env``'s
``ik_{solver}_*_error_*`` figures over tilted pulses; a test over 60). A step that leaves the
joint box, no convergence within
:data:`NEWTON_ITERATIONS` steps (the tolerances suffice at the last), or an end configuration
closer than ``minimum_distance`` to a collision pair (pairs a sphere-box bound proves clear are not
measured, :func:`lasersim.planners.newton_kernel.uncertain_pairs`) hands the pose to the QP path
unchanged, so the fast path only ever returns a converged, in-limits, clear configuration.

The collision limit constrains the whole differential-IK path, not just its end:
a large re-orientation can stall against the tissue block although the goal itself
is clear. The arm is driven to the returned configuration by joint servos, not
along the IK path, so when the constrained solve stalls the pose is solved again
without the collision limit and accepted if its end configuration keeps every
collision pair at least ``minimum_distance`` apart (:meth:`BeamIK.clearance`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import lasersim.headless  # noqa: F401  (MUJOCO_GL before MuJoCo is first imported)
import mink
import mujoco
import numpy as np

from lasersim.errors import ParameterError, UnreachablePoseError
from lasersim.rotation import angle_between
from lasersim.validation import as_array, as_direction, as_positive, as_vector3

NEWTON_ITERATIONS = 20
"""Gauss-Newton steps the fast path of :meth:`BeamIK.solve` may take before it hands over to the QP."""
NEWTON_MARGIN = 0.1
"""The fast path iterates until both errors are within this share of the tolerances (the tolerances themselves
suffice at its last step): converging quadratically, the extra accuracy costs at most a step."""


@dataclass(frozen=True)
class IKResult:
    """Outcome of :meth:`BeamIK.solve`.

    Attributes:
        q: (nq,) joint configuration reached, rad.
        converged: Both errors within tolerance.
        position_error_m: Distance of the site from the stand-off point, m.
        angle_error_rad: Angle between the site's +z and the requested beam, rad.
        iterations: IK iterations run.
    """

    q: np.ndarray
    converged: bool
    position_error_m: float
    angle_error_rad: float
    iterations: int

    @property
    def position_error_mm(self) -> float:
        """Position error, mm."""
        return self.position_error_m * 1e3

    @property
    def angle_error_deg(self) -> float:
        """Angle error, degrees."""
        return float(np.degrees(self.angle_error_rad))


class BeamIK:
    """Joint configurations that put the laser site on a beam pose.

    Args:
        model: Compiled MuJoCo model holding the arm and the site (not modified).
        site: Name of the laser site (+z = beam).
        standoff: Nozzle-to-centre distance along the beam, m.
        collision_pairs: mink collision pairs ``[(geoms_a, geoms_b), ...]`` (names);
            empty for none.
        posture: (nq,) configuration the posture task pulls towards (default ``qpos0``).
        position_tol: Convergence tolerance on the site position, m (default 1 um).
        angle_tol: Convergence tolerance on the beam direction, rad (default 1e-5, 6e-4 deg).
        max_iterations: Iteration bound.
        dt: Integration step of the differential IK, s; the step per iteration is at
            most the joint velocity limit times ``dt``.
        max_velocity: Joint velocity limit, rad/s, scalar or (nv,).
        posture_cost: Weight of the posture task (the position and axis costs are 1,
            per metre and per unit of axis error).
        gauss_newton: Try the Gauss-Newton fast path of the module docstring before the QP.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        site: str = "laser",
        standoff: float = 0.05,
        *,
        collision_pairs: Sequence[tuple[Sequence[str], Sequence[str]]] = (),
        posture=None,
        position_tol: float = 1e-6,
        angle_tol: float = 1e-5,
        max_iterations: int = 200,
        dt: float = 0.05,
        max_velocity=3.0,
        posture_cost: float = 1e-4,
        gauss_newton: bool = False,
    ) -> None:
        try:
            self.site_id = model.site(site).id
        except KeyError as exc:
            raise ParameterError(f"the model has no site {site!r}") from exc
        self.model = model
        self.site = site
        self.standoff = as_positive(standoff, "standoff")
        self.position_tol = as_positive(position_tol, "position_tol")
        self.angle_tol = as_positive(angle_tol, "angle_tol")
        if int(max_iterations) != max_iterations or max_iterations < 1:
            raise ParameterError(f"max_iterations must be an integer >= 1, got {max_iterations}")
        self.max_iterations = int(max_iterations)
        self.dt = as_positive(dt, "dt")
        self.configuration = mink.Configuration(model)
        posture = model.qpos0 if posture is None else as_array(posture, "posture", (model.nq,))

        self.position_task = mink.FrameTask(site, "site", position_cost=1.0, orientation_cost=0.0)
        self.axis_task = mink.AxisAlignTask(site, "site", axis=(0.0, 0.0, 1.0), cost=1.0)
        self.posture_task = mink.PostureTask(model, cost=as_positive(posture_cost, "posture_cost"))
        self.posture_task.set_target(np.array(posture, dtype=float))
        self.tasks = [self.position_task, self.axis_task, self.posture_task]

        velocity = np.broadcast_to(np.asarray(max_velocity, dtype=float), (model.nv,))
        names = [model.joint(j).name for j in range(model.njnt)]
        self.limits: list[mink.Limit] = [
            mink.ConfigurationLimit(model),
            mink.VelocityLimit(model, {name: velocity[model.jnt_dofadr[j]] for j, name in enumerate(names)}),
        ]
        self.joint_limits = list(self.limits)
        pairs = [(list(a), list(b)) for a, b in collision_pairs]
        self.minimum_distance = 0.005
        self.geom_pairs = [
            (model.geom(a).id, model.geom(b).id) for names_a, names_b in pairs for a in names_a for b in names_b
        ]
        self._posture = np.array(posture, dtype=float)
        self._posture_weight = float(posture_cost) ** 2
        if not isinstance(gauss_newton, bool):
            raise ParameterError(f"gauss_newton must be True or False, got {gauss_newton!r}")
        self._lower, self._upper = model.jnt_range[:, 0].copy(), model.jnt_range[:, 1].copy()
        self._all_limited = bool(model.jnt_limited.all())
        self._newton = gauss_newton and model.nq == model.nv == model.njnt  # hinges and slides: q + dq integrates
        # (then joint j is qpos j and dof j)
        if self._newton:
            from lasersim.planners import newton_kernel  # numba, compiled on first use

            self._kernel = newton_kernel
            self._step_bound = velocity * self.dt
            self._is_limited = model.jnt_limited.astype(bool)
            chain, body = set(), model.site_bodyid[self.site_id]
            while body > 0:  # the bodies between the site and the world: their joints move it
                chain.add(int(body))
                body = model.body_parentid[body]
            kinds = {int(mujoco.mjtJoint.mjJNT_HINGE): newton_kernel.HINGE,
                     int(mujoco.mjtJoint.mjJNT_SLIDE): newton_kernel.SLIDE}
            self._motion = np.array([kinds[int(model.jnt_type[j])] if model.jnt_bodyid[j] in chain
                                     else newton_kernel.FIXED for j in range(model.njnt)], dtype=np.int64)
            self._pose_errors = np.zeros(2)
            first, second = (np.array([pair[k] for pair in self.geom_pairs], dtype=np.int64) for k in (0, 1))
            boxed = (model.geom_type[second] == mujoco.mjtGeom.mjGEOM_BOX) & (model.geom_rbound[first] > 0)
            self._pair_bounds = (first, second, model.geom_rbound[first], model.geom_size[second], boxed,
                                 np.empty(len(first), np.int64))  # rbound 0: a plane, unbounded
        if pairs:
            self.limits.append(
                mink.CollisionAvoidanceLimit(
                    model,
                    pairs,
                    minimum_distance_from_collisions=self.minimum_distance,
                    collision_detection_distance=0.02,
                )
            )

    def target(self, center, direction) -> tuple[np.ndarray, np.ndarray]:
        """Stand-off point ``c - standoff * v`` and unit beam direction ``v``."""
        center = as_vector3(center, "center")
        direction = as_direction(direction, "direction")
        return center - self.standoff * direction, direction

    def _errors(self, goal: np.ndarray, direction: np.ndarray) -> tuple[float, float]:
        data = self.configuration.data
        axis = data.site_xmat[self.site_id].reshape(3, 3)[:, 2]
        position_error = float(np.linalg.norm(data.site_xpos[self.site_id] - goal))
        angle_error = angle_between(axis, direction)
        return position_error, angle_error

    def solve(self, center, direction, q0) -> IKResult:
        """Solve for the beam pose ``(center, direction)`` starting from ``q0``.

        Args:
            center: (3,) ablation centre in the world, m.
            direction: (3,) beam direction (normalised here), into the tissue.
            q0: (nq,) warm start, rad (the current configuration: raster pulses are
                close together, so a few iterations suffice).

        Returns:
            :class:`IKResult`; ``converged=False`` with the remaining errors when the
            pose is out of reach.
        """
        goal, direction, q = self._start(center, direction, q0)
        if self._newton:
            result = self._gauss_newton(goal, direction, q)
            if result is not None:
                return result
        return self._solve_qp(goal, direction, q)

    def solve_qp(self, center, direction, q0) -> IKResult:
        """:meth:`solve` by mink's QP alone, without the Gauss-Newton fast path (the reference of ``lasersim bench env``)."""
        return self._solve_qp(*self._start(center, direction, q0))

    def _start(self, center, direction, q0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Checked goal, unit direction and warm start (clipped into the joint box when every joint is limited)."""
        goal, direction = self.target(center, direction)
        q0 = as_array(q0, "q0", (self.model.nq,))
        return goal, direction, np.clip(q0, self._lower, self._upper) if self._all_limited else q0

    def _solve_qp(self, goal: np.ndarray, direction: np.ndarray, q: np.ndarray) -> IKResult:
        self.position_task.set_target(mink.SE3.from_translation(goal))
        self.axis_task.set_target(direction)
        result = self._descend(goal, direction, q, self.limits)
        if not result.converged and self.geom_pairs:
            free = self._descend(goal, direction, q, self.joint_limits)
            if free.converged and self.clearance(free.q) >= self.minimum_distance:
                return free
        return result

    def _gauss_newton(self, goal: np.ndarray, direction: np.ndarray, q: np.ndarray) -> IKResult | None:
        """The fast path of the module docstring: a converged, in-limits, clear result, or None for the QP.

        ``mj_kinematics`` computes the site's frame and the joints' axes;
        :func:`~lasersim.planners.newton_kernel.newton_step` (compiled) tests the pose and takes the step.
        """
        model, data, site, kernel = self.model, self.configuration.data, self.site_id, self._kernel
        motion, errors = self._motion, self._pose_errors
        lower, upper, limited = self._lower, self._upper, self._is_limited
        q = q.copy()
        for iterations in range(NEWTON_ITERATIONS + 1):
            data.qpos[:] = q
            mujoco.mj_kinematics(model, data)
            margin = 1.0 if iterations == NEWTON_ITERATIONS else NEWTON_MARGIN
            status = kernel.newton_step(data.site_xpos, data.site_xmat, site, goal, direction, data.xanchor,
                                        data.xaxis, motion, q,
                                        self._posture, self._posture_weight, self._step_bound, lower, upper, limited,
                                        margin * self.position_tol, margin * self.angle_tol, errors)
            if status == kernel.CONVERGED:
                if self.geom_pairs and not self._clear():
                    return None
                position_error, angle_error = errors.tolist()
                return IKResult(q=q, converged=True, position_error_m=position_error, angle_error_rad=angle_error,
                                iterations=iterations)
            if status == kernel.FAILED:
                return None
        return None

    def _clear(self) -> bool:
        """Whether every collision pair is at least ``minimum_distance`` apart in the solver's current data.

        Pairs that :func:`~lasersim.planners.newton_kernel.uncertain_pairs`' sphere-box bound proves clear
        are not measured; the others are, by ``mj_geomDistance``.
        """
        data, bound, pairs = self.configuration.data, self.minimum_distance, self.geom_pairs
        first, second, radius, half_size, boxed, uncertain = self._pair_bounds
        count = self._kernel.uncertain_pairs(data.geom_xpos, data.geom_xmat, first, second, radius, half_size, boxed,
                                             bound, uncertain)
        return all(mujoco.mj_geomDistance(self.model, data, *pairs[k], bound, None) >= bound
                   for k in uncertain[:count].tolist())

    def clearance(self, q) -> float:
        """Smallest distance between the collision pairs at configuration ``q``, m (inf without pairs)."""
        configuration = self.configuration
        configuration.update(as_array(q, "q", (self.model.nq,)))
        return min(
            (
                mujoco.mj_geomDistance(self.model, configuration.data, a, b, 1.0, None)
                for a, b in self.geom_pairs
            ),
            default=np.inf,
        )

    def _descend(self, goal: np.ndarray, direction: np.ndarray, q: np.ndarray, limits) -> IKResult:
        """Differential IK from ``q`` under ``limits`` until converged or stalled."""
        configuration = self.configuration
        configuration.update(q)

        best = np.inf
        stalled = 0
        position_error, angle_error = self._errors(goal, direction)
        iterations = 0
        while iterations < self.max_iterations:
            if position_error <= self.position_tol and angle_error <= self.angle_tol:
                break
            try:
                velocity = mink.solve_ik(
                    configuration, self.tasks, self.dt, "daqp", damping=1e-9, limits=limits
                )
            except mink.NoSolutionFound:
                break  # infeasible step (limits): report the remaining errors
            configuration.integrate_inplace(velocity, self.dt)
            iterations += 1
            position_error, angle_error = self._errors(goal, direction)
            # Stop when the combined error has not improved by 1 % in 20 iterations.
            score = position_error / self.position_tol + angle_error / self.angle_tol
            if score < 0.99 * best:
                best, stalled = score, 0
            else:
                stalled += 1
                if stalled >= 20:
                    break
        return IKResult(
            q=configuration.q.copy(),
            converged=position_error <= self.position_tol and angle_error <= self.angle_tol,
            position_error_m=position_error,
            angle_error_rad=angle_error,
            iterations=iterations,
        )

    def solve_or_raise(self, center, direction, q0) -> IKResult:
        """:meth:`solve`, raising :class:`~lasersim.errors.UnreachablePoseError` when not converged."""
        result = self.solve(center, direction, q0)
        if not result.converged:
            raise UnreachablePoseError(
                f"beam pose out of reach: centre {np.round(as_vector3(center, 'center'), 6).tolist()} m, "
                f"remaining {result.position_error_mm:.4f} mm and {result.angle_error_deg:.4f} deg "
                f"after {result.iterations} iterations",
                result.position_error_m,
                result.angle_error_rad,
            )
        return result
