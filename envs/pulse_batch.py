r"""One Gaussian pulse in each of N ablation envs, with the depths' exponentials in one numpy call.

:class:`PulseBatch` fires what :meth:`~lasersim.envs.ablation_task.AblationTask.transition` fires,
for the envs of a :class:`~lasersim.envs.vector_env.TaskVectorEnv` at once, and writes their next
observations; per env the same floats bit for bit (``tests/test_vector_env.py`` against gymnasium's
``SyncVectorEnv``, ``tests/test_pulse_batch.py`` kernel by kernel). A step goes in four passes over
the envs:

1. per env, in Python: the planned centre and beam (:func:`~lasersim.envs.pulse_batch_kernel.beam_of`),
   the delivered beam (``arm="none"``: the ray from the stand-off point; ``"kinematic"``: the IK,
   the arm set there, the ray from the laser site), the carving window and lit floor
   (:meth:`~lasersim.tissue.TissueState.carve_nodes`) and the contour's lattice points; then, compiled,
   the exponents :math:`-s^2/(2\sigma^2)` of the contour points and the window's nodes, into one buffer;
2. one ``np.exp`` over the buffer (numpy's exponential gives every element the float it gives it
   alone: the kernels cannot reproduce its SIMD rounding, so the batch shares the call instead);
3. per env, compiled: the contour cost, the new heights, over-cut and volumes; no env is committed
   if any pulse would cut deeper than the heightfield holds (every moved arm is put back);
4. per env, compiled: the commit, MuJoCo's heightfield write-back and the observation row; in
   Python the tissue's totals, the surgery's pulse counter and the task's reward and info.

:meth:`PulseBatch.supports` says which envs take this path: the ablation task on ``arm="none"`` or
``"kinematic"``, Gaussian nominal and tissue profiles (:class:`~lasersim.beam.GaussianBeam`: the
exponent is the Gaussian's), the compiled tissue paths, no renderer. Any other env (another profile
such as the super-Gaussian, the physics arm, a rendering env), and any pulse that leaves the common
case (a command with its own centre, a beam that misses the tissue, a window with nothing to carve),
is fired by the env's own ``task.transition``.
"""

from __future__ import annotations

import numpy as np

from lasersim.beam import GaussianBeam
from lasersim.envs.ablation_task import AblationTask, PulseOutcome
from lasersim.envs.arm import set_kinematic
from lasersim.envs.firing import BeamMissError, beam_axis, delivered_beam, planned_beam
from lasersim.envs.pulse_record import PulseRecord
from lasersim.errors import ConfigError
from lasersim.lazy_import import lazy_module
from lasersim.tissue import _QUERY_OFFSET, PulseVolumes, TissueState
from lasersim.validation import as_direction

_LIMITS = ("height_patch_mm", "phi_patch_mm", "beam", "center_mm")
"""The observation keys whose bounds :func:`~lasersim.envs.pulse_batch_kernel.commit_and_observe` clips to."""
_NO_TIMINGS = {"plan_s": 0.0, "contour_s": 0.0, "ik_s": 0.0, "settle_s": 0.0, "ray_s": 0.0, "carve_s": 0.0,
               "ablate_s": 0.0, "write_s": 0.0}
"""A batched pulse's ``timings``: the step is timed as a whole (``lasersim bench env``), not stage by stage."""


def _kernel():
    """:mod:`lasersim.envs.pulse_batch_kernel`, imported (with numba) on the first batched pulse, not on import."""
    return lazy_module("lasersim.envs.pulse_batch_kernel")


class _Pulse:
    """One env's pulse between the passes: its surgery, command, beams and windows, and where its exponents lie."""

    __slots__ = ("env", "command", "beam", "planned_center", "planned_direction", "center", "direction", "ik",
                 "arm_state", "points", "unit", "v", "depth_v", "contour_start", "window", "old", "lit", "start", "result")


class PulseBatch:
    """Fire one pulse in each of several ablation envs (module docstring).

    Args:
        envs: The single envs (each with ``task``, ``surgery`` and ``observation_space``), all of the
            same observation shape.
    """

    def __init__(self, envs: list) -> None:
        self.envs = envs
        batched = [env for env in envs if self.supports(env)]
        for env in batched[1:]:  # one copy of the (equal) fields for the batch: its lookups stay in cache
            env.surgery.tissue.share_field_arrays(batched[0].surgery.tissue)
        self._buffer = np.empty(0)
        self._beam = np.empty(6)
        self._none = (np.empty(0), np.empty((0, 3)))
        self._limits: dict[int, np.ndarray] = {}

    @staticmethod
    def supports(env) -> bool:
        """Whether ``env``'s pulses take the batched path (module docstring)."""
        surgery, task = env.surgery, env.task
        tissue = surgery.tissue
        return (type(task) is AblationTask and surgery.arm in ("none", "kinematic") and surgery.renderer is None
                and type(surgery.beam) is GaussianBeam and type(surgery.tissue_beam) is GaussianBeam
                and tissue.kernel == "numba" and tissue._compiled_field)

    def fire(self, rows: list[int], commands: list, observations: dict[str, np.ndarray]) -> list[tuple]:
        """Fire ``commands[i]`` in env ``rows[i]`` and write its next observation into row ``rows[i]`` of ``observations``.

        Returns, per row, what ``task.transition`` returns: ``(outcome, reward, terminated, info)``.

        Raises:
            ConfigError: a pulse would cut deeper than its heightfield holds (no env changed).
        """
        pulses = []
        try:
            for row, command in zip(rows, commands):
                pulses.append(self._prepare(self.envs[row], command))
        except BaseException:  # a later env's bad pulse: the arms already moved go back, no env changed
            self._restore_arms(pulses)
            raise
        batched = [pulse for pulse in pulses if pulse is not None]
        end = 0
        for pulse in batched:
            end = self._arguments(pulse, end)
        buffer = self._buffer[:end]
        np.exp(buffer, out=buffer)
        for pulse in batched:
            self._carve(pulse, buffer)
        for pulse in batched:
            surgery = pulse.env.surgery
            if pulse.result[4] < surgery._top[2] - surgery.scene.config.max_depth:
                self._restore_arms(batched)
                raise ConfigError(
                    f"pulse {surgery.pulse_index} cut deeper than the heightfield holds "
                    f"({surgery.scene.config.max_depth * 1e3:g} mm below the surface, scene max_depth): fewer passes, "
                    f"a wider raster pitch or a smaller amplitude")
        transitions = []
        for row, command, pulse in zip(rows, commands, pulses):
            env = self.envs[row]
            if pulse is None:
                transition = env.task.transition(command)
                parts = env.task.clip_observation(env.task.observation_parts())
                for name, value in parts.items():
                    observations[name][row] = value
            else:
                transition = self._commit(pulse, row, observations)
            transitions.append(transition)
        return transitions

    @staticmethod
    def _restore_arms(pulses: list) -> None:
        """Put back the arms that pass 1 moved for ``pulses`` (None entries: the env's own path moved nothing)."""
        for pulse in pulses:
            if pulse is not None and pulse.arm_state is not None:
                pulse.env.surgery._restore_arm_state(pulse.arm_state)

    # -- the passes -----------------------------------------------------------------------------
    def _prepare(self, env, command) -> _Pulse | None:
        """Pass 1 up to the exponents: the beams, the window and the lit floor (None: the env's own path)."""
        surgery, tissue = env.surgery, env.surgery.tissue
        if command.center is not None:
            return None
        beam = surgery.carving_beam(command.amplitude)
        px, py = surgery.raster[surgery.pulse_index, :2].tolist()
        theta = command.theta
        _kernel().beam_of(tissue._heights, tissue.x[0], tissue.y[0], tissue._dx, tissue._dy, px, py,
                       theta[0], theta[1], theta[2], self._beam)
        pulse = _Pulse()
        pulse.env, pulse.command, pulse.beam = env, command, beam
        pulse.planned_center, pulse.planned_direction = self._beam[:3].copy(), self._beam[3:].copy()
        pulse.arm_state = None
        try:
            if surgery.arm == "none":
                pulse.ik = surgery._point_robot()
                pulse.center, pulse.direction = planned_beam(
                    surgery.model, surgery.data, surgery.scene.tissue_geom_id, pulse.planned_center,
                    pulse.planned_direction, surgery.ik.standoff)
            else:
                pulse.ik = surgery.ik.solve(pulse.planned_center, pulse.planned_direction, surgery.data.qpos.copy())
                pulse.arm_state = surgery._arm_state()
                set_kinematic(surgery.model, surgery.data, pulse.ik.q[surgery.scene.qpos_adr],
                              addresses=(surgery.scene.qpos_adr, surgery.scene.dof_adr))
                pulse.center, pulse.direction = delivered_beam(
                    surgery.model, surgery.data, surgery.scene.laser_site_id, surgery.scene.tissue_geom_id)
            _, pulse.v, pulse.window, pulse.old, pulse.lit = tissue.carve_nodes(pulse.center, pulse.direction, beam)
        except BeamMissError:
            pulse.window = None
        except BaseException:  # a bad pulse: this env's arm goes back too
            self._restore_arms([pulse])
            raise
        if pulse.window is None:  # the env's own path, from the state before the pulse
            self._restore_arms([pulse])
            return None
        # the profile's ablate normalises the contour's beam, its depth the carve's (normalised) beam once more
        planned = surgery.arm == "none" or not env.task.config.contour_cost  # none: v is the planned beam's own
        pulse.unit = pulse.v if planned else as_direction(pulse.planned_direction, "v")
        pulse.depth_v = as_direction(pulse.v, "v")
        return pulse

    def _arguments(self, pulse: _Pulse, start: int) -> int:
        """Pass 1's exponents of the contour points and the window's nodes from ``start`` on; return the end."""
        surgery, tissue = pulse.env.surgery, pulse.env.surgery.tissue
        rows, cols = pulse.window
        contour = pulse.env.task.config.contour_cost
        offsets = TissueState._lattice(surgery.config.contour_radius, surgery.config.contour_spacing) if contour \
            else self._none[0]
        count = pulse.old.size + offsets.size**2
        if self._buffer.size < start + count:
            grown = np.empty(2 * (start + count))
            grown[:start] = self._buffer[:start]
            self._buffer = grown
        points, pulse.start, end = _kernel().pulse_arguments(
            tissue._heights, tissue.x, tissue.y, tissue._dx, tissue._dy, offsets,
            surgery.config.contour_radius**2 * (1.0 + 1e-9), pulse.planned_center, pulse.unit,
            -0.5 / surgery.beam.sigma**2, rows.start, rows.stop, cols.start, cols.stop, pulse.lit, pulse.center,
            pulse.depth_v, -0.5 / pulse.beam.sigma**2, self._buffer, start)
        pulse.points = points if contour else None
        pulse.contour_start = start
        return end

    def _carve(self, pulse: _Pulse, exps: np.ndarray) -> None:
        """Pass 3: the contour cost, the new heights, over-cut depths, volumes and lowest node of one pulse."""
        surgery, tissue = pulse.env.surgery, pulse.env.surgery.tissue
        field, (k_pos, k_neg) = tissue._compiled_field_arrays()
        rows, cols = pulse.window
        points = self._none[1] if pulse.points is None else pulse.points
        cost, new, healthy, cut, overcut, lowest = _kernel().carve_pulse(
            points, exps, pulse.contour_start, surgery.beam.amplitude, pulse.unit, surgery._obstacle_cost.eps,
            tissue._heights, rows.start, rows.stop, cols.start, cols.stop, tissue.x[cols], tissue.y[rows], pulse.lit,
            pulse.start, pulse.beam.amplitude, pulse.v, tissue._dx, tissue._dy, _QUERY_OFFSET, tissue._fractions,
            k_pos, k_neg, *field)
        removed, overcut = cut * tissue.cell_area, overcut * tissue.cell_area
        pulse.result = (np.nan if pulse.points is None else cost, new, healthy,
                        PulseVolumes(removed, removed - overcut, overcut), lowest)

    def _commit(self, pulse: _Pulse, row: int, observations: dict[str, np.ndarray]) -> tuple:
        """Pass 4 for one pulse: commit, write-back, observation row, counters, record, reward and info."""
        env = pulse.env
        surgery, tissue, task = env.surgery, env.surgery.tissue, env.task
        cost, new, healthy, volumes, lowest = pulse.result
        rows, cols = pulse.window
        index = surgery.pulse_index
        aim = surgery.raster[min(index + 1, surgery.n_pulses - 1), :2].tolist()
        axis = pulse.direction if surgery.arm == "none" else beam_axis(surgery.data, surgery.scene.laser_site_id)
        writer = surgery._heightfield
        field, _ = tissue._compiled_field_arrays()
        limits = self._limits.get(row)
        if limits is None:  # the task's bounds, symmetric about 0 but the progress's [0, 1]
            limits = self._limits[row] = np.array([float(task._bounds[key][1].flat[0]) for key in _LIMITS])
        if not _kernel().commit_and_observe(
                tissue._heights, tissue._overcut_depth, tissue._row_top, rows.start, cols.start, new, healthy,
                writer._block, writer._z_frame, writer._scale, 1e-9 / writer._scale, *writer._twin, *writer._patch,
                tissue.x[0], tissue.y[0], tissue._dx, tissue._dy, aim[0], aim[1], task._offsets, surgery.beam.amplitude,
                *field, task._raster_centroid, axis, (index + 1) / surgery.n_pulses, limits, row,
                *(observations[key] for key in (*_LIMITS, "progress"))):
            raise ConfigError(f"pulse {index}: the carved heights lie outside the heightfield's range")
        tissue.count_pulse(volumes, lowest)
        surgery._axis = pulse.direction
        surgery.pulse_index += 1
        record = PulseRecord(
            index=index, planned_theta=pulse.command.theta.copy(), planned_direction=pulse.planned_direction,
            delivered_direction=pulse.direction, planned_center=pulse.planned_center, delivered_center=pulse.center,
            ik=pulse.ik, volumes=volumes, contour_cost_m=cost, settle_steps=0, settled=True,
            timings=dict(_NO_TIMINGS), window=pulse.window)
        outcome = PulseOutcome(index, pulse.command, record)
        reward, reward_info = task.reward(outcome)
        return outcome, reward, bool(surgery.done), task.info(outcome, reward_info)
