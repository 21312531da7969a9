r"""One Gaussian pulse in each of N ablation envs in three compiled calls, the depths' exponentials in one numpy call.

:class:`PulseBatch` fires what :meth:`~lasersim.envs.ablation_task.AblationTask.transition` fires,
for the envs of a :class:`~lasersim.envs.vector_env.TaskVectorEnv` (or the one env of a
:class:`~lasersim.envs.gym_env.LaserAblationEnv`) at once, and writes their next observations; per env
the same floats bit for bit (``tests/test_vector_env.py`` against gymnasium's ``SyncVectorEnv``,
``tests/test_pulse_batch.py`` kernel by kernel and against the envs' own path). A step of the batch:

1. ``beams`` (one compiled call for every env, :func:`~lasersim.envs.pulse_batch_kernel.batch_beams`): the
   planned centre and beam of each env's pulse;
2. ``deliver`` (per env, Python): the delivered beam, ``arm="none"``: MuJoCo's ray from the stand-off point
   (``mj_rayHfield``, its origins and hits computed for all envs in one numpy expression); ``"kinematic"``: the IK,
   the arm set there, the ray from the laser site; a tilted beam's window and lit floor
   (:meth:`~lasersim.tissue.TissueState.carve_nodes`);
3. ``arguments`` (one compiled call, :func:`~lasersim.envs.pulse_batch_kernel.batch_arguments`): a vertical beam's
   window, the contour's lattice points and the exponents :math:`-s^2/(2\sigma^2)` of every env's contour points
   and window nodes, into one buffer; then one ``np.exp`` over it (numpy's exponential gives every element the
   float it gives it alone: the kernels cannot reproduce its SIMD rounding, so the batch shares the call);
4. ``carve_commit`` (one compiled call, :func:`~lasersim.envs.pulse_batch_kernel.batch_carve_commit`): every
   pulse's contour cost, new heights, over-cut and volumes; if none cuts deeper than its heightfield holds and
   every window fits its heightfield's range, every commit, MuJoCo heightfield write-back and observation row
   (else nothing is committed and every moved arm is put back);
5. ``book`` (Python): the tissues' totals and the surgeries' counters per env; rewards, terminations and the
   info values as (M,) arrays (:class:`FiredBatch`).

The compiled calls reach each env's own arrays through a table of their addresses (one compiled
specialisation for any N): :class:`PulseBatch` keeps the arrays it lists and refreshes an env's row when the
env's tissue or raster arrays were replaced (a new target, an assigned tissue, a jittered raster; a reset restores
them in place). No :class:`~lasersim.envs.pulse_record.PulseRecord` is built in the step: :meth:`FiredBatch.records`
gives :class:`PendingRecord` objects that build them when they are read.

:meth:`PulseBatch.supports` says which envs take this path: the ablation task on ``arm="none"`` or
``"kinematic"``, Gaussian nominal and tissue profiles (:class:`~lasersim.beam.GaussianBeam`: the
exponent is the Gaussian's), the compiled tissue paths, no renderer. Any other env (another profile
such as the super-Gaussian, the physics arm, a rendering env), and any pulse that leaves the common
case (a command with its own centre, a beam that misses the tissue, a window with nothing to carve),
is fired by the env's own ``task.transition``.
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np

from lasersim.beam import GaussianBeam
from lasersim.envs.ablation_task import AblationTask
from lasersim.envs.firing import BeamMissError
from lasersim.envs.pulse_record import PulseRecord
from lasersim.errors import ConfigError, ParameterError
from lasersim.lazy_import import lazy_module
from lasersim.planners.beam_ik import IKResult
from lasersim.policy import PulseCommand
from lasersim.rotation import angle_between
from lasersim.tissue import _QUERY_OFFSET, PulseVolumes, TissueState
from lasersim.units import MM_PER_M
from lasersim.validation import as_direction

_LIMITS = ("height_patch_mm", "phi_patch_mm", "beam", "center_mm")
"""The observation keys whose bounds :func:`~lasersim.envs.pulse_batch_kernel.commit_and_observe` clips to."""
_NO_TIMINGS = {"plan_s": 0.0, "contour_s": 0.0, "ik_s": 0.0, "settle_s": 0.0, "ray_s": 0.0, "carve_s": 0.0,
               "ablate_s": 0.0, "write_s": 0.0}
"""A batched pulse's ``timings``: the step is timed as a whole (``lasersim bench env``), not stage by stage."""
_EMPTY = np.zeros((0, 0))
_DOWN = np.array([0.0, 0.0, -1.0])
_FLOAT32 = np.dtype(np.float32)
_NO_OFFSETS = np.zeros(0)


def _kernel():
    """:mod:`lasersim.envs.pulse_batch_kernel`, imported (with numba) on the first batched pulse, not on import."""
    return lazy_module("lasersim.envs.pulse_batch_kernel")


def contour_lattice(config, contour: bool) -> tuple[np.ndarray, float]:
    """The contour's lattice offsets along one axis (:meth:`~lasersim.tissue.TissueState._lattice` of the episode
    ``config``'s contour radius and spacing; empty without the contour cost) and the squared radius its points lie
    within (:meth:`~lasersim.tissue.TissueState.surface_points`' bound), m."""
    offsets = TissueState._lattice(config.contour_radius, config.contour_spacing) if contour else _NO_OFFSETS
    return offsets, config.contour_radius**2 * (1.0 + 1e-9)


def beam_units(surgery, contour: bool, v: np.ndarray, planned_direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The unit beams of a compiled pulse's two exponents, normalised as the own path's profile calls do.

    The contour cost's: ``as_direction(planned_direction)`` (the profile's ``ablate`` normalises the planned beam);
    arm-less, or without the contour cost, ``v`` itself (carve_nodes' normalised delivered beam: there the planned
    one's, or unused). The carve's: ``as_direction(v)`` (the profile's ``depth`` normalises ``v`` once more).
    """
    unit = v if surgery.arm == "none" or not contour else as_direction(planned_direction, "v")
    return unit, as_direction(v, "v")


def compiled_gaussian(surgery) -> bool:
    """Whether ``surgery``'s pulses can take the compiled Gaussian kernels: ``arm="none"`` or ``"kinematic"``, no
    renderer, Gaussian nominal and tissue profiles, the tissue's compiled kernel and field."""
    tissue = surgery.tissue
    return (surgery.arm in ("none", "kinematic") and surgery.renderer is None and type(surgery.beam) is GaussianBeam
            and type(surgery.tissue_beam) is GaussianBeam and tissue.kernel == "numba" and tissue._compiled_field)


def _address(array: np.ndarray) -> int:
    """The address of ``array``'s first element."""
    return array.__array_interface__["data"][0]


class PendingRecord:
    """The :class:`~lasersim.envs.pulse_record.PulseRecord` of one env's batched pulse, built when read.

    The arm-less pulse's IK outcome (:meth:`~lasersim.envs.surgery.LaserSurgery._point_robot`) holds the joints as
    they are when the record is built: ``arm="none"`` never moves them.
    """

    __slots__ = ("state", "env", "row")

    def __init__(self, state: dict, env, row: int) -> None:
        self.state, self.env, self.row = state, env, row

    def build(self) -> PulseRecord:
        """The record, as :meth:`~lasersim.envs.surgery.LaserSurgery.fire` returns it."""
        state, i = self.state, self.row
        r0, r1, c0, c1 = state["windows"][i].tolist()
        cost, removed, target, overcut = state["results"][i, :4].tolist()
        ik = state["iks"].get(i) or self.env.surgery._point_robot()
        return PulseRecord(
            index=int(state["indices"][i]), planned_theta=state["thetas"][i].copy(),
            planned_direction=state["planned"][i, 3:].copy(), delivered_direction=state["directions"][i].copy(),
            planned_center=state["planned"][i, :3].copy(), delivered_center=state["centers"][i].copy(), ik=ik,
            volumes=PulseVolumes(removed, target, overcut), contour_cost_m=cost, settle_steps=0, settled=True,
            timings=dict(_NO_TIMINGS), window=(slice(r0, r1), slice(c0, c1)))


_INFO = ("reward_removed_target", "reward_overcut", "removed_mm3", "removed_target_mm3", "overcut_mm3",
         "contour_cost_mm", "ik_converged", "ik_position_error_mm", "ik_angle_error_deg", "beam_angle_error_deg",
         "center_error_mm")
"""The info values after ``pulse_index`` and ``beam_missed``, in the task's order: columns 5 to 15 of the results."""
_REWARD = 16
"""The results' column of the reward."""


class FiredBatch:
    """What one :meth:`PulseBatch.fire` did.

    Attributes:
        rows: The envs (indices into the batch's envs) fired on the batched path, (M,) int64.
        rewards, terminated: Their rewards and whether their rasters are done, (M,).
        own: env -> ``task.transition``'s ``(outcome, reward, terminated, info)`` for the envs fired on their
            own path.
    """

    def __init__(self, envs: list, rows: np.ndarray, state: dict, contour: np.ndarray) -> None:
        self.envs, self.rows, self.own = envs, rows, {}
        self.state, self._contour = state, contour
        results = state["results"]
        self.rewards = results[rows, _REWARD]
        self.terminated = state["indices"][rows] + 1 >= state["n_pulses"][rows]

    def records(self) -> list[PendingRecord]:
        """The pending records of all the rows, in their order."""
        state, envs = self.state, self.envs
        return [PendingRecord(state, envs[row], row) for row in self.rows.tolist()]

    def info(self, k: int) -> dict[str, Any]:
        """The info dict of ``rows[k]``: :meth:`~lasersim.envs.ablation_task.AblationTask.info`'s keys and values."""
        row = int(self.rows[k])
        values = self.state["results"][row, 5:16].tolist()
        values[6] = bool(values[6])
        info = {"pulse_index": int(self.state["indices"][row]), "beam_missed": False, **dict(zip(_INFO, values))}
        if not self._contour[k]:
            del info["contour_cost_mm"]
        return info

    @property
    def infos(self) -> dict[str, np.ndarray] | None:
        """The info values of the rows, key -> (M,) array (the info's keys and types), or None when the rows' tasks
        differ in their keys (with and without the contour cost)."""
        contour = self._contour.any()
        if contour and not self._contour.all():
            return None
        columns = np.ascontiguousarray(self.state["results"][self.rows, 5:16].T)
        infos = {"pulse_index": self.state["indices"][self.rows], "beam_missed": np.zeros(self.rows.size, np.bool_),
                 **dict(zip(_INFO, columns))}
        infos["ik_converged"] = infos["ik_converged"] != 0.0
        if not contour:
            del infos["contour_cost_mm"]
        return infos


class PulseBatch:
    """Fire one pulse in each of several ablation envs (module docstring).

    Args:
        envs: The single envs (each with ``task``, ``surgery`` and ``observation_space``), all of the
            same observation space.

    Raises:
        ConfigError: the envs' observation spaces differ (the compiled calls write every env's row of one
            array per key).
    """

    def __init__(self, envs: list) -> None:
        for i, env in enumerate(envs[1:], start=1):
            if env.observation_space != envs[0].observation_space:
                raise ConfigError(f"env {i}'s observation space differs from env 0's: a batch writes one array "
                                  f"per observation key")
        self.envs = envs
        self._written = {key: (len(envs), *envs[0].observation_space[key].shape) for key in (*_LIMITS, "progress")} \
            if envs else {}
        batched = [env for env in envs if self.supports(env)]
        for env in batched[1:]:  # one copy of the (equal) fields for the batch: its lookups stay in cache
            env.surgery.tissue.share_field_arrays(batched[0].surgery.tissue)
        n = len(envs)
        self._buffer = np.empty(0)
        self._table = self._shapes = None  # the address table and its shapes, made on the first batched pulse
        self._kept: list = [None] * n  # per env: (tissue, heights, raster, arrays the table points into)
        self._grids = np.zeros((n, 5))
        self._writers = np.zeros((n, 3))
        self._strides = np.zeros((n, 4), np.int64)
        self._floors = np.zeros(n)
        self._centroids = np.zeros((n, 3))
        self._limits = np.zeros((n, 4))
        self._bounds = np.zeros(n)
        self._eps = np.zeros(n)
        self._nominal = np.zeros(n)
        self._n_pulses = np.zeros(n, np.int64)
        self._contour = np.zeros(n, np.bool_)
        self._standoff = np.zeros(n)
        self._points = np.zeros((n, 1, 3))
        self._weights = np.zeros(n)

    def __getstate__(self) -> dict:
        """A copy (``copy.deepcopy``, pickle) rebuilds its address table: the addresses are this object's arrays'."""
        state = self.__dict__.copy()
        state["_kept"], state["_table"], state["_shapes"] = [None] * len(self.envs), None, None
        return state

    @staticmethod
    def supports(env) -> bool:
        """Whether ``env``'s pulses take the batched path (module docstring)."""
        return type(env.task) is AblationTask and compiled_gaussian(env.surgery)

    # -- the address table -----------------------------------------------------------------------
    def _refresh(self, i: int) -> None:
        """Point env ``i``'s row of the table at its current arrays (and its per-env constants), if they changed."""
        env = self.envs[i]
        surgery, task = env.surgery, env.task
        tissue = surgery.tissue
        kept = self._kept[i]
        if kept is not None and kept[0] is tissue and kept[1] is tissue._heights and kept[2] is surgery.raster:
            return
        kernel = _kernel()
        if self._table is None:
            self._table = np.zeros((len(self.envs), len(kernel.ARRAYS)), np.int64)
            self._shapes = np.zeros((len(self.envs), len(kernel.ARRAYS), 3), np.int64)
        field, (k_pos, k_neg) = tissue._compiled_field_arrays()
        writer = surgery._heightfield
        config = surgery.config
        contour = task.config.contour_cost
        offsets, bound = contour_lattice(config, contour)
        # "lit": a tilted pulse's lit floor, set per pulse (a vertical pulse's is its window's heights)
        arrays = {"heights": tissue._heights, "overcut": tissue._overcut_depth, "raster": surgery.raster,
                  "lit": _EMPTY, "observation_offsets": task._offsets, "row_top": tissue._row_top, "x": tissue.x,
                  "y": tissue.y, "origin": field[1], "inv_spacing": field[2], "spacing": field[3],
                  "fractions": tissue._fractions, "contour_offsets": offsets, "block": writer._block,
                  "twin": writer._twin[0], "patch": writer._patch[0], "k_pos": k_pos, "k_neg": k_neg,
                  "values": field[0]}
        dtypes = {"block": np.float32, "twin": np.float32, "patch": np.float32, "k_pos": np.int16, "k_neg": np.int16}
        held = []
        for k, name in enumerate(kernel.ARRAYS):
            dtype = np.dtype(dtypes.get(name, np.float64))
            given = arrays[name]
            if name in ("heights", "overcut", "row_top", "block", "twin", "patch"):  # written in place
                for wrong, problem in ((given.dtype != dtype, f"of dtype {dtype}"),
                                       (not given.flags.c_contiguous, "C-contiguous"),
                                       (not given.flags.writeable, "writeable")):
                    if wrong:
                        raise ConfigError(f"the batched path writes {name} in place: it must be {problem}")
            array = np.ascontiguousarray(given, dtype=dtype)
            held.append(array)
            self._table[i, k] = _address(array)
            self._shapes[i, k, :array.ndim] = array.shape
        self._kept[i] = (tissue, tissue._heights, surgery.raster, held)
        self._grids[i] = (tissue.x[0], tissue.y[0], tissue._dx, tissue._dy, tissue.cell_area)
        self._writers[i] = (writer._z_frame, writer._scale, writer._tolerance)
        self._strides[i] = (writer._twin[1], writer._twin[2], writer._patch[1], writer._patch[2])
        self._floors[i] = surgery._floor()
        self._centroids[i] = task._raster_centroid
        self._limits[i] = [float(task._bounds[key][1].flat[0]) for key in _LIMITS]
        self._bounds[i] = bound
        self._n_pulses[i] = surgery.n_pulses
        self._contour[i] = contour
        if self._points.shape[1] < offsets.size**2:
            self._points = np.zeros((len(self.envs), offsets.size**2, 3))

    # -- the step ----------------------------------------------------------------------------------
    def fire(self, rows, thetas: np.ndarray, amplitudes, observations: dict[str, np.ndarray],
             commands: list | None = None) -> FiredBatch:
        """Fire a pulse at ``thetas[k]`` (amplitude ``amplitudes[k]``, None: the beam's) in env ``rows[k]``.

        Writes each env's next observation into its row of ``observations`` (arrays (N, ...)). ``commands``:
        the :class:`~lasersim.policy.PulseCommand` of each row, if the caller has them (one with a centre
        takes the env's own path); else they are made from the angles and amplitudes for the envs that
        take their own path.

        Raises:
            ConfigError: a pulse would cut deeper than its heightfield holds (no env changed); an
                ``observations`` array of another shape or dtype, or read-only.
            ParameterError: a bad pulse, or heights outside a heightfield's range (no env changed).
        """
        n = len(self.envs)
        for key, wanted in self._written.items():  # the compiled calls write these rows, unchecked: check them
            array = observations.get(key)  # (numba passes an array with its strides)
            if not (type(array) is np.ndarray and array.shape == wanted and array.dtype == _FLOAT32
                    and array.flags.writeable):
                raise ConfigError(f"observations[{key!r}] must be a writeable float32 array of shape {wanted}")
        rows = np.asarray(rows, dtype=np.int64)
        listed = rows.tolist()
        full = np.zeros((n, 3))
        full[rows] = thetas
        amps: list = [None] * n
        given: list = [None] * n
        if commands is not None:
            for row, command in zip(listed, commands):
                given[row], amps[row] = command, command.amplitude
        elif amplitudes is not None:
            for row, amplitude in zip(listed, amplitudes.tolist()):
                amps[row] = amplitude
        lane = listed if commands is None else [row for row in listed if given[row] is None
                                                or given[row].center is None]
        if lane:
            state = self._plan(lane, full, amps)
            moved: list = []
            try:
                lane, tilted = self._deliver(lane, state, moved)
                lane = self._arguments(lane, tilted, state)
                self._carve_commit(lane, state, observations)
            except BaseException:
                self._restore_arms(moved)
                raise
            fired = self._book(lane, state)
        else:  # every pulse on its env's own path
            lane = np.zeros(0, np.int64)
            nothing = {"results": np.zeros((n, _REWARD + 1)), "indices": np.zeros(n, np.int64),
                       "n_pulses": self._n_pulses}
            fired = FiredBatch(self.envs, lane, nothing, self._contour[lane])
        for row in (sorted(set(listed) - set(lane.tolist())) if lane.size < len(listed) else ()):
            env = self.envs[row]
            command = given[row] if given[row] is not None else PulseCommand(full[row].copy(), amps[row])
            fired.own[row] = env.task.transition(command)
            for name, value in env.task.clip_observation(env.task.observation_parts()).items():
                observations[name][row] = value
        return fired

    def _restore_arms(self, moved: list) -> None:
        """Put back the arms that a rejected step moved (``(env, arm state)`` pairs)."""
        for env, arm_state in moved:
            env.surgery._restore_arm_state(arm_state)

    def _plan(self, lane: list, thetas: np.ndarray, amplitudes: list) -> dict:
        """The planned beams of the ``lane`` envs (one compiled call) and their carving profiles' numbers."""
        n = len(self.envs)
        indices = np.zeros(n, np.int64)
        numbers = np.zeros((n, 5))  # carving amplitude, exponent scales (nominal, carving), support radius, lowest node
        carves, beams = np.zeros(n, np.bool_), []
        for row in lane:
            self._refresh(row)
            env = self.envs[row]
            surgery = env.surgery
            # public attributes the own path reads at each pulse: read them at each step too
            self._eps[row], self._standoff[row] = surgery._obstacle_cost.eps, surgery.ik.standoff
            self._weights[row] = env.task.overcut_weight
            tissue, beam = surgery.tissue, surgery.carving_beam(amplitudes[row])
            if beam is not tissue._support[0] or tissue.cutoff != tissue._support[1]:  # as TissueState._window caches
                tissue._support = (beam, tissue.cutoff, beam.support_radius(tissue.cutoff))
            indices[row] = surgery.pulse_index
            numbers[row] = (beam.amplitude, -0.5 / surgery.beam.sigma**2, -0.5 / beam.sigma**2, tissue._support[2],
                            tissue._lowest)
            carves[row] = beam.amplitude > tissue.cutoff  # else carve_nodes carves nothing: the env's own path
            beams.append(beam)
        planned = np.zeros((n, 6))
        _kernel().batch_beams(np.array(lane, np.int64), self._table, self._shapes, self._grids, indices, thetas,
                              planned)
        return {"indices": indices, "beams": dict(zip(lane, beams)), "numbers": numbers, "carves": carves,
                "planned": planned, "thetas": thetas}

    def _deliver(self, lane: list, state: dict, moved: list) -> tuple[np.ndarray, list]:
        """The delivered beams (the ray or the IK per env), a tilted beam's window and lit floor (module docstring).

        Returns the envs still on the batched path (a miss or a pulse that carves nothing leaves it, its arm put
        back) and the tilted ones among them.
        """
        n = len(self.envs)
        planned = state["planned"]
        directions = planned[:, 3:].copy()  # the arm-less beam is the planned one (firing.planned_beam)
        origins = planned[:, :3] - self._standoff[:, None] * directions
        distances = np.full(n, -1.0)
        kinematic = []
        for row in lane:
            surgery = self.envs[row].surgery
            if surgery.arm == "none":
                distances[row] = mujoco.mj_rayHfield(surgery.model, surgery.data, surgery.scene.tissue_geom_id,
                                                     origins[row], directions[row])
            else:
                kinematic.append(row)
        centers = origins + distances[:, None] * directions
        delivered = distances >= 0.0
        iks: dict[int, IKResult] = {}
        for row in kinematic:
            env = self.envs[row]
            iks[row], arm_state, _, _ = env.surgery._move_arm(planned[row, :3].copy(), planned[row, 3:].copy())
            moved.append((env, arm_state))
            try:
                centers[row], directions[row] = env.surgery._delivered(planned[row, :3], planned[row, 3:])
                delivered[row] = True
            except BeamMissError:  # its arm back, the env's own path
                self._restore_arms([moved.pop()])
        # a vertical arm-less beam's window is the compiled call's; any other's, and its lit floor, carve_nodes'
        vertical = (directions == _DOWN).all(axis=1)
        if kinematic:
            vertical[kinematic] = False
        vs = units = depth_vs = directions  # one array, read-only from here on (copied before a row changes)
        windows = np.zeros((n, 4), np.int64)
        carves = state["carves"]
        kept, tilted = [], []
        simple = (vertical & carves).tolist()
        for row in lane:
            if simple[row]:
                kept.append(row)
                continue
            env = self.envs[row]
            window = None
            if delivered[row] and carves[row]:
                _, v, window, _, lit = env.surgery.tissue.carve_nodes(centers[row], directions[row],
                                                                      state["beams"][row])
            if window is None:  # the env's own path, from the state before the pulse: a moved arm goes back
                if delivered[row] and env.surgery.arm != "none":
                    index = next(k for k, (other, _) in enumerate(moved) if other is env)
                    self._restore_arms([moved.pop(index)])
                continue
            if vs is directions:
                vs, units, depth_vs = directions.copy(), directions.copy(), directions.copy()
            vs[row] = v
            units[row], depth_vs[row] = beam_units(env.surgery, env.task.config.contour_cost, v, planned[row, 3:])
            windows[row] = (window[0].start, window[0].stop, window[1].start, window[1].stop)
            lit = np.ascontiguousarray(lit)
            column = _kernel().I_LIT
            self._kept[row][3][column] = lit
            self._table[row, column] = _address(lit)
            self._shapes[row, column, :2] = lit.shape
            kept.append(row)
            tilted.append(row)
        state.update(centers=centers, directions=directions, vs=vs, units=units, depth_vs=depth_vs, windows=windows,
                     iks=iks)
        return np.array(kept, np.int64), tilted

    def _arguments(self, lane: np.ndarray, tilted: list, state: dict) -> np.ndarray:
        """Every env's window and exponents (one compiled call), then their exponentials (one ``np.exp``)."""
        n = len(self.envs)
        given = np.zeros(n, np.bool_)
        if tilted:
            given[tilted] = True
        numbers = state["numbers"]
        counts, starts, states = np.zeros(n, np.int64), np.zeros((n, 2), np.int64), np.zeros(n, np.int8)
        self._buffer, end = _kernel().batch_arguments(
            lane, self._table, self._shapes, given, state["windows"], self._grids, numbers[:, 4], numbers[:, 3],
            numbers[:, 0], self._bounds, state["planned"], state["units"], state["centers"], state["depth_vs"],
            numbers[:, 1:3], self._buffer, self._points, counts, starts, states)
        left = states.any()  # (an env outside the lane keeps its 0)
        if left and (states == 2).any():
            raise ParameterError(f"a pulse of amplitude {numbers[lane[states[lane] == 2][0], 0]:g} m reaches no "
                                 f"finite window of the grid")
        buffer = self._buffer[:end]
        np.exp(buffer, out=buffer)
        state.update(amplitudes=numbers[:, 0], counts=counts, starts=starts)
        return lane[states[lane] == 0] if left else lane

    def _carve_commit(self, lane: np.ndarray, state: dict, observations: dict[str, np.ndarray]) -> None:
        """Carve, check and commit every pulse and write its observation row (one compiled call)."""
        n = len(self.envs)
        axes = state["directions"]  # the site's axis after the kinematic set is the delivered direction
        results = np.zeros((n, _REWARD + 1))
        code, env = _kernel().batch_carve_commit(
            lane, self._table, self._shapes, self._buffer, self._points, state["counts"], state["starts"],
            self._contour, self._nominal_amplitudes(), state["units"], self._eps, state["windows"],
            state["amplitudes"], state["vs"], self._grids, _QUERY_OFFSET, self._floors, self._writers, self._strides,
            state["indices"], self._n_pulses, self._centroids, axes, self._limits, self._weights,
            *(observations[key] for key in (*_LIMITS, "progress")), results)
        if code == 1:
            surgery = self.envs[env].surgery
            raise surgery._too_deep(surgery.pulse_index)
        if code == 2:  # the own path's error (HeightfieldWriter.write)
            surgery = self.envs[env].surgery
            raise ParameterError(f"pulse {surgery.pulse_index}: {surgery._heightfield.range_message()}")
        state["results"] = results

    def _nominal_amplitudes(self) -> np.ndarray:
        """Every env's nominal peak depth (its beam's amplitude, m), read at each step."""
        for i, env in enumerate(self.envs):
            self._nominal[i] = env.surgery.beam.amplitude
        return self._nominal

    def _book(self, lane: np.ndarray, state: dict) -> FiredBatch:
        """The tissues' totals and the surgeries' counters per env, the IK's and the centre's info values."""
        results, directions, planned, iks = state["results"], state["directions"], state["planned"], state["iks"]
        rows = lane.tolist()
        axes = directions[lane]  # a copy: its row k is env rows[k]'s laser axis from now on
        differences = state["centers"][lane] - planned[lane, :3]
        errors = []
        for k, (row, (_, removed, target, overcut, lowest), (r0, r1, c0, c1)) in enumerate(
                zip(rows, results[lane, :5].tolist(), state["windows"][lane].tolist())):
            self.envs[row].surgery._book_pulse(PulseVolumes(removed, target, overcut), lowest, axes[k],
                                               (slice(r0, r1), slice(c0, c1)))
            difference = differences[k]
            errors.append(math.sqrt(difference.dot(difference)) * MM_PER_M)  # np.linalg.norm's operations
        results[lane, 15] = errors
        results[lane, 11] = 1.0  # converged, the errors 0 (the point robot); the IK's outcome below
        for row in rows if iks else ():
            ik = iks.get(row)
            if ik is None:
                continue
            results[row, 11:14] = (ik.converged, float(ik.position_error_m * MM_PER_M),
                                   float(np.degrees(ik.angle_error_rad)))
            delivered, wanted = directions[row], planned[row, 3:]
            if not (delivered == wanted).all():  # else 0 (AblationTask.info)
                results[row, 14] = float(np.degrees(angle_between(delivered, wanted)))
        state["n_pulses"] = self._n_pulses.copy()
        return FiredBatch(self.envs, lane, state, self._contour[lane])
