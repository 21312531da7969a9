r"""A resection pulse at its own centre through the compiled Gaussian path (:mod:`lasersim.envs.pulse_batch_kernel`).

:meth:`CompiledPulse.fire` fires what :meth:`~lasersim.envs.surgery.LaserSurgery.fire` fires for
:meth:`~lasersim.envs.resection_task.ResectionTask.fire` (an angle, an amplitude and a centre of
its own), and returns the same :class:`~lasersim.envs.pulse_record.PulseRecord` and state, bit for
bit (``tests/test_resection_pulse.py`` against the surgery's own path):

1. in Python: the carving profile (:meth:`~lasersim.envs.surgery.LaserSurgery.carving_beam`), the planned
   centre and beam (:func:`~lasersim.envs.pulse_batch_kernel.beam_of`), the delivered beam (the surgery's
   ``_move_arm`` and ``_delivered``, as its own path: ``arm="none"``: the ray from the stand-off point;
   ``"kinematic"``: the IK, the arm set there, the ray from the laser site), the carving window and lit floor
   (:meth:`~lasersim.tissue.TissueState.carve_nodes`);
2. compiled: the contour's lattice points and every exponent :math:`-s^2/(2\sigma^2)`
   (:func:`~lasersim.envs.pulse_batch_kernel.pulse_arguments`), one ``np.exp`` over them, then the
   new heights, then (a pulse not too deep) the contour cost, over-cut and volumes
   (:func:`~lasersim.envs.pulse_batch_kernel.carve_pulse`);
3. compiled: MuJoCo's heightfield write-back and the commit
   (:func:`~lasersim.envs.pulse_batch_kernel.commit_window`); in Python the tissue's totals,
   the surgery's counter and the record.

:func:`supports` says which surgeries take it (``arm="none"`` or ``"kinematic"``, Gaussian nominal and
tissue profiles, the compiled tissue paths, no renderer). A pulse that leaves the common case returns
None having changed nothing (a moved arm is put back), and the caller fires it through the surgery's own
path, which raises what it raises or fires it: an angle or centre that is not a finite (3,) or (2,) float64
array, a centre off the grid, a beam that misses the tissue (the own path raises
:class:`~lasersim.errors.BeamMissError`, the arm where the IK left it), a window with nothing to carve (the
own path books an empty pulse), a height the heightfield rejects (the own path raises). Any other bad pulse
raises the own path's error with nothing changed and the arm put back: a bad amplitude, a delivered beam
that does not point into the tissue, a cut deeper than the heightfield holds.
"""

from __future__ import annotations

import math
import time

import numpy as np

from lasersim.envs.firing import BeamMissError
from lasersim.envs.pulse_batch import beam_units, compiled_gaussian, contour_lattice
from lasersim.envs.pulse_record import PulseRecord
from lasersim.lazy_import import lazy_module
from lasersim.tissue import _QUERY_OFFSET, PulseVolumes

_NO_POINTS = np.empty((0, 3))
"""No contour: the lattice points of a pulse without the contour cost."""


def supports(surgery) -> bool:
    """Whether ``surgery``'s pulses take the compiled path (:func:`~lasersim.envs.pulse_batch.compiled_gaussian`)."""
    return compiled_gaussian(surgery)


class CompiledPulse:
    """Fires one surgery's pulses on the compiled path; keeps the exponents' buffer between pulses."""

    def __init__(self) -> None:
        self._buffer = np.empty(0)
        self._grid: tuple = (None, None, ())  # (x, y, their first and last nodes as floats): a tissue's grid box

    def fire(self, surgery, theta: np.ndarray, amplitude: float | None, center: np.ndarray,
             contour_cost: bool) -> PulseRecord | None:
        """``surgery.fire(theta, amplitude, center=center, contour_cost=contour_cost)`` on the compiled path, or None.

        Args:
            surgery: A :class:`~lasersim.envs.surgery.LaserSurgery` that :func:`supports` accepts.
            theta: (3,) float64 incidence angle, rad; ``amplitude`` the nominal amplitude, m (None: the
                beam's); ``center`` (2,) float64 (x, y), m.
            contour_cost: Whether the record holds the paper's contour cost (else NaN).

        Returns:
            The record, or None (the surgery's own path fires it: module docstring).

        Raises:
            ConfigError: the episode is over, or the pulse cuts deeper than the heightfield holds.
            ParameterError, NonFiniteError: a bad amplitude (:meth:`~lasersim.envs.surgery.LaserSurgery.carving_beam`),
                or a delivered beam that does not point into the tissue
                (:meth:`~lasersim.tissue.TissueState.carve_nodes`; the arm put back).
        """
        surgery._current_index()
        if not (type(theta) is np.ndarray and theta.dtype == np.float64 and theta.shape == (3,)
                and type(center) is np.ndarray and center.dtype == np.float64 and center.shape == (2,)):
            return None
        return self.fire_values(surgery, theta.tolist(), amplitude, center.tolist(), contour_cost)

    def fire_values(self, surgery, theta: list[float], amplitude: float | None, center: list[float],
                    contour_cost: bool) -> PulseRecord | None:
        """:meth:`fire` of the angle's (3) and the centre's (2) Python floats (the task's: the same IEEE values)."""
        index = surgery._current_index()
        tissue = surgery.tissue
        grid = self._grid
        if grid[0] is not tissue.x or grid[1] is not tissue.y:  # the grid's box in floats, once per grid
            grid = self._grid = (tissue.x, tissue.y, (*tissue.x[[0, -1]].tolist(), *tissue.y[[0, -1]].tolist()))
        x0, x1, y0, y1 = grid[2]
        px, py = center
        if not (all(map(math.isfinite, theta)) and x0 <= px <= x1 and y0 <= py <= y1):
            return None
        beam = surgery.carving_beam(amplitude)
        kernel = lazy_module("lasersim.envs.pulse_batch_kernel")
        planned = np.empty(6)  # the record's planned centre and beam: its two halves
        kernel.beam_of(tissue._heights, x0, y0, tissue._dx, tissue._dy, px, py, *theta, planned)
        planned_center, planned_direction = planned[:3], planned[3:]
        timings = {"plan_s": 0.0, "contour_s": 0.0}  # the contour cost is computed inside the carve (carve_s)
        arm_state = None
        try:
            ik, arm_state, _, _ = surgery._move_arm(planned_center, planned_direction, timings)
            middle = time.perf_counter()
            point, direction = surgery._delivered(planned_center, planned_direction)
            timings["ray_s"] = (carving := time.perf_counter()) - middle
            _, v, window, _, lit = tissue.carve_nodes(point, direction, beam, old_heights=False)
        except BeamMissError:
            window = None
        except BaseException:  # a bad pulse: the arm goes back
            surgery._restore_arm_state(arm_state)
            raise
        if window is None:  # the surgery's own path, from the state before the pulse
            surgery._restore_arm_state(arm_state)
            return None
        rows, cols = window
        unit, depth_v = beam_units(surgery, contour_cost, v, planned_direction)
        offsets, bound = contour_lattice(surgery.config, contour_cost)
        count = lit.size + offsets.size**2
        if self._buffer.size < count:
            self._buffer = np.empty(2 * count)
        points, nodes_start, end = kernel.pulse_arguments(
            tissue._heights, tissue.x, tissue.y, tissue._dx, tissue._dy, offsets, bound, planned_center, unit,
            -0.5 / surgery.beam.sigma**2, rows.start, rows.stop, cols.start, cols.stop, lit, point, depth_v,
            -0.5 / beam.sigma**2, self._buffer, 0)
        exps = self._buffer[:end]
        np.exp(exps, out=exps)
        field, (k_pos, k_neg) = tissue._compiled_field_arrays()
        cost, new, healthy, cut, overcut, lowest = kernel.carve_pulse(
            points if contour_cost else _NO_POINTS, exps, 0, surgery.beam.amplitude, unit,
            surgery._obstacle_cost.eps, tissue._heights, rows.start, rows.stop, cols.start, cols.stop, tissue.x[cols],
            tissue.y[rows], lit, nodes_start, beam.amplitude, v, tissue._dx, tissue._dy, _QUERY_OFFSET,
            tissue._fractions, k_pos, k_neg, *field, floor := surgery._floor())
        timings["carve_s"] = (written := time.perf_counter()) - carving
        if lowest < floor:  # carve_pulse stopped at the lowest node
            surgery._restore_arm_state(arm_state)
            raise surgery._too_deep(index)
        writer = surgery._heightfield
        if not kernel.commit_window(tissue._heights, tissue._overcut_depth, tissue._row_top, rows.start, cols.start,
                                    new, healthy, lowest, writer._block, writer._z_frame, writer._scale,
                                    writer._tolerance, *writer._twin, *writer._patch):
            surgery._restore_arm_state(arm_state)
            return None  # the surgery's own path raises the heightfield's error
        removed, overcut = cut * tissue.cell_area, overcut * tissue.cell_area
        volumes = PulseVolumes(removed, removed - overcut, overcut)
        surgery._book_pulse(volumes, lowest, direction, window)
        timings["ablate_s"] = (end_s := time.perf_counter()) - middle
        timings["write_s"] = end_s - written
        return PulseRecord(
            index=index, planned_theta=np.array(theta), planned_direction=planned_direction,
            delivered_direction=direction, planned_center=planned_center, delivered_center=point, ik=ik,
            volumes=volumes, contour_cost_m=cost if contour_cost else np.nan, settle_steps=0, settled=True,
            timings=timings, window=window)


__all__ = ["CompiledPulse", "supports"]
