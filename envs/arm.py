r"""Moving the arm: through the physics (position actuators) or kinematically.

The arm is whatever the model's joint-transmission actuators drive, in actuator order
(the joints of the scene's :class:`~lasersim.envs.robots.RobotSpec`: six on the UR5,
seven on the Panda). With ``gravcomp`` on the arm bodies
and no contacts, a position actuator's steady state is its target exactly, so
:func:`drive_to` can demand a tight settle criterion:

.. math::

    \max_j |q_j - q^*_j| \le \text{position\_tol}
    \quad\text{and}\quad
    \max_j |\dot q_j| \le \text{velocity\_tol}.

At the default ``1e-6`` rad and a lever of about 1 m this is a micrometre at the
nozzle and ``6e-5`` degrees of beam direction, far inside the 0.1 mm / 0.1 deg
accuracy asked of a delivered pulse.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from lasersim.errors import ParameterError
from lasersim.validation import as_array, as_positive


@dataclass(frozen=True)
class SettleResult:
    """Outcome of :func:`drive_to`.

    Attributes:
        steps: Physics steps taken.
        settled: Whether the settle criterion was met within ``max_steps``.
        time_s: Simulated time taken, s (``steps * timestep``).
        position_error_rad: Final max joint error.
        velocity_rad_s: Final max joint speed.
    """

    steps: int
    settled: bool
    time_s: float
    position_error_rad: float
    velocity_rad_s: float


def arm_addresses(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """``(qpos_adr, dof_adr)`` of the joints driven by the model's actuators, in actuator order.

    Raises:
        ParameterError: An actuator does not drive a hinge or slide joint.
    """
    if model.nu == 0:
        raise ParameterError("the model has no actuators")
    if (model.actuator_trntype != mujoco.mjtTrn.mjTRN_JOINT).any():
        raise ParameterError("every actuator must have a joint transmission")
    joints = model.actuator_trnid[:, 0]
    if not np.isin(model.jnt_type[joints], [mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE]).all():
        raise ParameterError("every actuated joint must be a hinge or a slide")
    return model.jnt_qposadr[joints], model.jnt_dofadr[joints]


def _target(model: mujoco.MjModel, q_target) -> np.ndarray:
    return as_array(q_target, "q_target", (model.nu,))


def set_kinematic(model: mujoco.MjModel, data: mujoco.MjData, q, *,
                  addresses: tuple[np.ndarray, np.ndarray] | None = None) -> None:
    """Place the arm at ``q`` at rest (qpos, zero qvel, ctrl = q) and run ``mj_forward``.

    No physics is stepped: the fast "kinematic" arm mode. ``addresses`` is
    :func:`arm_addresses` of ``model`` if the caller keeps it (None: looked up).
    """
    q = _target(model, q)
    qpos_adr, dof_adr = arm_addresses(model) if addresses is None else addresses
    data.qpos[qpos_adr] = q
    data.qvel[dof_adr] = 0.0
    data.ctrl[:] = q
    mujoco.mj_forward(model, data)


def drive_to(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    q_target,
    *,
    max_steps: int = 300,
    position_tol: float = 1e-6,
    velocity_tol: float = 1e-4,
    on_frame: Callable[[mujoco.MjData], None] | None = None,
    frame_every: int = 17,
    addresses: tuple[np.ndarray, np.ndarray] | None = None,
) -> SettleResult:
    """Drive the arm to ``q_target`` with its position actuators and let it settle.

    Sets ``ctrl = q_target`` and calls ``mj_step`` until the settle criterion of the
    module docstring holds or ``max_steps`` have run, then ``mj_forward`` so that
    ``data`` (site frames, ray-cast geometry) is consistent with the final state.

    Args:
        model, data: The scene.
        q_target: (nu,) joint targets, rad, in actuator order.
        max_steps: Bound on physics steps.
        position_tol: Settled when every joint is this close to its target, rad.
        velocity_tol: ... and every joint is slower than this, rad/s.
        on_frame: Called with ``data`` every ``frame_every`` steps (and after the
            last one), e.g. to grab video frames; ``frame_every=17`` at 2 ms steps
            is about 30 frames per simulated second.
        frame_every: Steps between ``on_frame`` calls.
        addresses: :func:`arm_addresses` of ``model`` if the caller keeps it (None: looked up).

    Returns:
        A :class:`SettleResult`; ``settled=False`` when ``max_steps`` ran out.
    """
    q_target = _target(model, q_target)
    if int(max_steps) != max_steps or max_steps < 0:
        raise ParameterError(f"max_steps must be an integer >= 0, got {max_steps}")
    if int(frame_every) != frame_every or frame_every < 1:
        raise ParameterError(f"frame_every must be an integer >= 1, got {frame_every}")
    as_positive(position_tol, "position_tol")
    as_positive(velocity_tol, "velocity_tol")
    qpos_adr, dof_adr = (arm_addresses(model) if addresses is None else addresses)
    data.ctrl[:] = q_target
    joints, speeds = list(zip(qpos_adr.tolist(), q_target.tolist())), dof_adr.tolist()
    # Python floats: for a handful of joints NumPy's per-call overhead would cost more than mj_step

    def errors() -> tuple[float, float]:
        qpos, qvel = data.qpos.tolist(), data.qvel.tolist()
        return max(abs(qpos[i] - t) for i, t in joints), max(abs(qvel[i]) for i in speeds)

    def settled() -> bool:
        """The settle criterion, stopping at the first joint that fails it (a moving arm: usually the first)."""
        qpos = data.qpos.tolist()
        if any(abs(qpos[i] - t) > position_tol for i, t in joints):
            return False
        qvel = data.qvel.tolist()
        return not any(abs(qvel[i]) > velocity_tol for i in speeds)

    steps = 0
    while steps < max_steps and not settled():
        mujoco.mj_step(model, data)
        steps += 1
        if on_frame is not None and steps % frame_every == 0:
            on_frame(data)
    position_error, speed = errors()
    mujoco.mj_forward(model, data)
    if on_frame is not None and steps % frame_every != 0:
        on_frame(data)
    return SettleResult(
        steps=steps,
        settled=position_error <= position_tol and speed <= velocity_tol,
        time_s=steps * float(model.opt.timestep),
        position_error_rad=position_error,
        velocity_rad_s=speed,
    )
