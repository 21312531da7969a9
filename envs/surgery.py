r"""One surgical episode in MuJoCo: a raster of pulses, each planned, reached, fired and carved.

:class:`LaserSurgery` is the one object the episode runner (``lasersim episode``), the
gymnasium env and the dm_env env share. Per pulse (:meth:`LaserSurgery.fire`):

1. the next raster centre on the *current* surface, :math:`q_c = (x, y, h(x, y))`, and
   the incidence angle :math:`\theta` (from :meth:`LaserSurgery.plan` or a policy) give the
   planned beam :math:`v = v(\theta)` (``lasersim.rotation``);
2. mink IK (:class:`lasersim.planners.BeamIK`) puts the laser site at :math:`q_c - s\,v`
   with its +z along :math:`v` (stand-off :math:`s`), warm-started at the current joints;
3. the arm is driven there through the physics by its position actuators and left to
   settle (``arm="physics"``, :func:`lasersim.envs.arm.drive_to`), or set there
   (``arm="kinematic"``);
4. the *delivered* beam is the ray from the laser site along its +z onto the tissue
   heightfield (:func:`lasersim.envs.firing.delivered_beam`): what is carved is what the arm
   delivered;

   with ``arm="none"`` (the paper's point robot) steps 2-4 are one: no IK, no arm motion (the
   MjData's state is never touched after a reset), and the delivered beam is the planned one,
   the ray from the virtual stand-off point :math:`q_c - s\,v` along :math:`v` onto the
   heightfield (:func:`lasersim.envs.firing.planned_beam`), i.e. what ``"kinematic"`` delivers
   from a perfectly converged IK;
5. :class:`lasersim.tissue.TissueState` carves the pulse with the tissue's true profile
   (:attr:`LaserSurgery.tissue_beam`) and books its removed, target and over-cut volumes;
   the heights go back into ``model.hfield_data`` (physics and rays see them at once) and,
   when rendering, to the renderer.

Model mismatch: the policies, the planner and the recorded contour cost see the nominal
profile :attr:`LaserSurgery.beam` (the config's ``laser`` and ``amplitude``), while the
tissue is carved with :attr:`LaserSurgery.tissue_beam` (the config's ``tissue_profile``;
by default the nominal profile itself). :meth:`LaserSurgery.use_profiles` replaces either
between episodes (e.g. a randomised true profile per episode).

The configuration (:class:`~lasersim.envs.episode_config.EpisodeConfig`) is plain data in
SI units; the raster comes from :mod:`lasersim.envs.raster`, the target's signed field from
:mod:`lasersim.envs.target_field`, each pulse's record is a
:class:`~lasersim.envs.pulse_record.PulseRecord`, and :meth:`LaserSurgery.plan` dispatches
to the policies of :mod:`lasersim.envs.policies`. All randomness (an optional jitter of the
raster centres) comes from the seed given to :meth:`LaserSurgery.reset`; the same seed
gives the same pulses, volumes and heightfield bit for bit.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np

from lasersim.beam_profile import BeamProfile
from lasersim.envs.arm import drive_to, set_kinematic
from lasersim.envs.episode_config import EpisodeConfig, episode_config
from lasersim.envs.firing import beam_axis, delivered_beam, planned_beam
from lasersim.envs.heightfield import HeightfieldWriter
from lasersim.envs.pulse_record import PulseRecord
from lasersim.envs.raster import check_raster, raster_lattice
from lasersim.envs.scene import Scene, build_scene
from lasersim.envs.surgery_view import LaserSurgeryView
from lasersim.envs.target_field import boundary_function, sample_field
from lasersim.errors import ConfigError, ParameterError
from lasersim.grid_window import WindowBox
from lasersim.objective import ContourObjective, contour_cost
from lasersim.obstacle_cost import ObstacleCost
from lasersim.planners.beam_ik import IKResult
from lasersim.policy import PulseCommand
from lasersim.policy_registry import make_policy
from lasersim.rotation import incident_vector
from lasersim.tissue import TissueState
from lasersim.validation import as_array, as_positive

__all__ = ["ARM_MODES", "EpisodeConfig", "LaserSurgery", "PulseRecord", "episode_config"]

ARM_MODES = ("physics", "kinematic", "none")
"""The arm modes of :class:`LaserSurgery` (module docstring)."""

_ARM_STATE = mujoco.mjtState.mjSTATE_INTEGRATION


def _seconds(value) -> float:
    """A checked time in seconds: a finite float as is (the usual case, without the array check), else as_array's."""
    if type(value) is float and math.isfinite(value):
        return value
    return float(as_array(value, "plan_s", ()))


def _tissue_settings(tissue: TissueState) -> tuple:
    """A tissue's settings a user may change (cutoff, depth samples, damage threshold) and its kernel."""
    return tissue.cutoff, tissue.depth_samples, tissue.damage_threshold, tissue.kernel


class LaserSurgery:
    """The scene, tissue, raster and per-pulse pipeline of one episode (see the module docstring).

    Args:
        config: The episode, as :func:`episode_config` takes it (None: :meth:`EpisodeConfig.default`).
        arm: ``"physics"`` (drive through the actuators and settle), ``"kinematic"``
            (set the IK solution directly; the same tissue result when the IK converges) or
            ``"none"`` (no arm: the planned beam is delivered, the paper's point robot).
        render: False, or ``(width, height)`` of an offscreen renderer for :meth:`render`.

    Raises:
        ConfigError: a bad configuration or arm mode, a raster off the tissue or off the target.
    """

    def __init__(
        self,
        config: EpisodeConfig | Mapping[str, Any] | str | os.PathLike | None = None,
        *,
        arm: str = "physics",
        render=False,
    ) -> None:
        if arm not in ARM_MODES:
            raise ConfigError(f"arm must be one of {list(ARM_MODES)}, got {arm!r}")
        self.config = episode_config(config)
        self.arm = arm
        self.scene: Scene = build_scene(self.config.scene_config())
        self.model, self.data = self.scene.model, self.scene.data
        scene_config = self.scene.config
        self._top = np.asarray(scene_config.tissue_center, dtype=np.float64)
        self._base_raster = raster_lattice(self.config, self._top)
        self.lesion = self.config.lesion()
        self._phi = boundary_function(self.lesion, self._top)
        nominal = self.config.beam()
        self.beam = self.tissue_beam = nominal
        self.use_profiles(tissue_beam=None if self.config.tissue_profile is None else self.config.tissue_beam())
        self.field = sample_field(self.lesion, self._base_raster, self.config, self._top, scene_config.max_depth)
        self.tissue = TissueState(self.scene.grid_x, self.scene.grid_y, self.scene.pristine_heights, self.field)
        self._own_tissue = (self.tissue, _tissue_settings(self.tissue))  # set_target may keep it
        self.theta_lower = np.array(self.config.theta_lower)
        self.theta_upper = np.array(self.config.theta_upper)
        self.ik = self.scene.beam_ik(gauss_newton=self.config.ik_solver == "gauss_newton")
        self._heightfield = HeightfieldWriter(self.model, self.scene.hfield_id)
        self._obstacle_cost = ObstacleCost(self.config.eps)
        self._state_size = mujoco.mj_stateSize(self.model, _ARM_STATE)
        self.raster = None
        self._raster_of = (None, None)  # (the base raster, the raster made from it at the last reset)
        self._model_changed = WindowBox(self.scene.pristine_heights.shape)  # MuJoCo's heightfield's written windows
        self._home = (None, None)  # (home_qpos, the MjData's integration state at rest there) after a reset's reset_arm
        self.renderer = None
        if render:
            from lasersim.envs.rendering import OffscreenRenderer

            width, height = render
            self.renderer = OffscreenRenderer(self.model, int(width), int(height))
            self.renderer.set_critical(self._critical_depth())
        self.reset()

    def _critical_depth(self) -> np.ndarray | None:
        """The lesion's critical tissue as the renderer shows it: (nrow, ncol) depth of its top, m, over the
        drawn work patch (``inf`` elsewhere); None without a critical region."""
        from lasersim.envs.tissue_colours import critical_depth

        if self.lesion.critical_distance(np.zeros((1, 3))) is None:
            return None
        tissue, config = self.tissue, self.scene.config
        rows, cols = config.work_nodes() or (slice(None), slice(None))
        depth = np.full(tissue.heights.shape, np.inf)
        depth[rows, cols] = critical_depth(
            self.lesion.critical_distance, tissue.x[cols] - self._top[0], tissue.y[rows] - self._top[1], config.max_depth
        )
        return depth

    # -- episode state -------------------------------------------------------------------------
    @property
    def n_pulses(self) -> int:
        """Pulses in the episode."""
        return len(self.raster)

    @property
    def done(self) -> bool:
        """Whether every raster pulse has been fired."""
        return self.pulse_index >= self.n_pulses

    def set_target(self, lesion, field, raster) -> None:
        """Operate on another target from the next :meth:`reset` on (the resection env's episodes).

        Args:
            lesion: The lesion (tissue frame), kept as :attr:`lesion`.
            field: Its signed field in the world, carved against by a pristine :class:`TissueState` with the default
                settings: a fresh one, or (``field`` the very object the tissue this surgery built carves against,
                e.g. a resection env's next episode on the same lesion, and none of that tissue's settings changed)
                that tissue reset, which keeps the compiled paths' field arrays and column sign table (built on a
                state's first pulse, about 15 ms). A tissue assigned from outside is replaced, as any other.
            raster: (P, 2) world (x, y) of the centres :meth:`next_center` walks, m.

        From then on :meth:`use_profiles` checks the profiles' types only: the new target owns
        the fit of its raster (the resection target checks its centre box on the grid). The tissue is pristine at
        once; MuJoCo's heightfield and the pulse counter are restored by :meth:`reset`.
        """
        self.lesion, self.field = lesion, field
        self._base_raster = np.asarray(raster, dtype=np.float64)
        self._phi = None  # no raster check in use_profiles (docstring)
        own, settings = self._own_tissue
        if self.tissue is own and field is own.field and _tissue_settings(own) == settings:
            own.reset()  # pristine, as a fresh state
        else:
            self.tissue = TissueState(self.scene.grid_x, self.scene.grid_y, self.scene.pristine_heights, field)
            self._own_tissue = (self.tissue, _tissue_settings(self.tissue))
        if self.renderer is not None:
            self.renderer.set_critical(self._critical_depth())

    def reset(self, seed: int | None = None) -> None:
        """Pristine tissue (state, model and renderer), arm at rest at home, pulse 0.

        Only what the episode wrote is written back: the tissue's
        :attr:`~lasersim.tissue.TissueState.changed_window` (in the same arrays), and in MuJoCo's heightfield the
        box around the windows this surgery's pulses wrote since the last reset (whatever happened to the tissue
        meanwhile: a :meth:`set_target`, a caller's ``tissue.reset()``); a write to ``model.hfield_data`` from
        outside is not undone (the scene's :meth:`~lasersim.envs.scene.Scene.reset` restores it all). A renderer
        gets the whole heightfield. The arm is put back (:meth:`~lasersim.envs.scene.Scene.reset_arm`) unless the
        MjData's integration state (time, qpos, qvel, controls, ...) is the one it had after the last such reset,
        at the same ``home_qpos``. Without a raster jitter :attr:`raster` stays the last reset's array, read-only.

        Args:
            seed: Seeds the raster jitter (the only randomness); None means 0.
        """
        jitter = self.config.raster_jitter
        made_from, made = self._raster_of
        if jitter > 0 or made_from is not self._base_raster or made is not self.raster:  # else the last reset's raster
            rng = np.random.default_rng(0 if seed is None else seed)
            offsets = rng.uniform(-jitter, jitter, self._base_raster.shape) if jitter > 0 else 0.0
            centres = self._base_raster + offsets
            self.raster = np.column_stack((centres, np.full(len(centres), self._top[2])))
            self.raster.flags.writeable = False  # kept by the next resets without a jitter
            self._raster_of = (self._base_raster, self.raster)
        self.tissue.reset()
        window = self._model_changed.window
        if self.renderer is not None:
            self._upload()  # and the renderer's heightfield and textures, whole
        elif window is not None:  # only there does MuJoCo's heightfield differ from the pristine surface
            self._heightfield.write(self.scene.pristine_heights, window)
        self._model_changed.clear()
        home_qpos, home_state = self._home
        if not (np.array_equal(self._arm_state(), home_state) and np.array_equal(self.scene.home_qpos, home_qpos)):
            self.scene.reset_arm()  # else the arm is at rest at home already (arm "none" never moves it)
            self._home = (self.scene.home_qpos.copy(), self._arm_state())
        self.pulse_index = 0
        self._axis = beam_axis(self.data, self.scene.laser_site_id)

    def laser_axis(self) -> np.ndarray:
        """The laser's current beam direction (3,): the site's +z, or with ``arm="none"`` the last pulse's (a copy).

        With ``arm="none"`` the arm stays at home: before the first pulse this is the home pose's axis.
        """
        if self.arm == "none":
            return self._axis.copy()
        return beam_axis(self.data, self.scene.laser_site_id)

    def use_profiles(self, beam: BeamProfile | None = None, tissue_beam: BeamProfile | None = None) -> None:
        """Replace the nominal profile :attr:`beam` and/or the tissue's true :attr:`tissue_beam` (None: keep it).

        Meant for between episodes; a change applies from the next pulse.

        Raises:
            ParameterError: a profile that is not a :class:`~lasersim.beam_profile.BeamProfile`.
            ConfigError: a profile whose footprint reaches off the tissue from the raster (not after
                :meth:`set_target`).
        """
        beam = self.beam if beam is None else beam
        tissue_beam = self.tissue_beam if tissue_beam is None else tissue_beam
        for name, profile in (("beam", beam), ("tissue_beam", tissue_beam)):
            if not isinstance(profile, BeamProfile):
                raise ParameterError(f"{name} must be a BeamProfile, got {type(profile).__name__}")
        if self._phi is not None:
            widest = max((beam, tissue_beam), key=lambda profile: profile.footprint_radius())
            check_raster(self._base_raster, self._phi, self.config, widest, self.scene.grid_x, self.scene.grid_y,
                         self._top)
        self.beam, self.tissue_beam = beam, tissue_beam

    def _upload(self, window: tuple[slice, slice] | None = None) -> None:
        self._heightfield.write(self.tissue.heights, window)
        self._model_changed.widen(window)
        if self.renderer is not None:
            self.renderer.upload_heightfield(self.scene.hfield_id, window)
            self.renderer.paint_tissue(self.tissue.pristine - self.tissue.heights, self.tissue.damage_mask, window)

    def _arm_state(self) -> np.ndarray:
        """The MjData's integration state (time, qpos, qvel, act, warm start, controls, ...)."""
        state = np.empty(self._state_size)
        mujoco.mj_getState(self.model, self.data, state, _ARM_STATE)
        return state

    def _restore_arm_state(self, state: np.ndarray | None) -> None:
        """Put the arm back in ``state`` (:meth:`_arm_state`'s, before a move; None: it did not move)."""
        if state is not None:
            mujoco.mj_setState(self.model, self.data, state, _ARM_STATE)
            mujoco.mj_forward(self.model, self.data)

    def _current_index(self) -> int:
        if self.pulse_index >= len(self.raster):  # done
            raise ConfigError(f"the episode is over: all {self.n_pulses} pulses were fired; call reset()")
        return self.pulse_index

    def next_center(self) -> np.ndarray:
        """Where the next pulse is aimed: its raster (x, y) on the current surface, (3,) m."""
        return self.pulse_center(None)

    def pulse_center(self, center=None) -> np.ndarray:
        """The next pulse's ablation centre (3,) m on the current surface: at ``center`` (x, y), or the raster's next (None).

        Raises:
            ConfigError: the episode is over.
            ParameterError: ``center`` lies off the tissue grid.
        """
        return self._pulse_center(None if center is None else as_array(center, "center", (2,)))

    def _pulse_center(self, xy: np.ndarray | None) -> np.ndarray:
        """:meth:`pulse_center` of a checked (2,) float64 ``xy`` (or None)."""
        if xy is None:
            xy = self.raster[self._current_index(), :2]
        else:
            self._current_index()
            if not self.tissue.contains(xy):
                raise ParameterError(f"center {np.round(xy * 1e3, 3).tolist()} mm lies off the tissue grid")
        return np.array([xy[0], xy[1], self.tissue.height_at(xy)])

    def contour_points(self, center=None) -> np.ndarray:
        """Current surface points around the next centre (or ``center`` (x, y)), the planner's point robots, (N, 3) m."""
        return self._contour_points(self.pulse_center(center))

    def _contour_points(self, q_c: np.ndarray) -> np.ndarray:
        return self.tissue.surface_points(q_c[:2], self.config.contour_radius, spacing=self.config.contour_spacing)

    # -- planning ------------------------------------------------------------------------------
    def objective(self, center=None) -> ContourObjective:
        """The paper's contour objective of the next pulse (at ``center`` (x, y) if given): its contour points, centre, beam and field."""
        return self._objective(self.pulse_center(center))

    def _objective(self, q_c: np.ndarray) -> ContourObjective:
        return ContourObjective(self.beam, self.field, self._contour_points(q_c), q_c, eps=self.config.eps)

    def contour_cost(self, theta, center=None) -> float:
        """The paper's contour cost of firing ``theta`` now, m: sum of C(phi(Q_i)) over :meth:`contour_points`."""
        return self._contour_cost(self.pulse_center(center), incident_vector(as_array(theta, "theta", (3,))))

    def _contour_cost(self, q_c: np.ndarray, direction: np.ndarray) -> float:
        """:meth:`ContourObjective.value` of the objective at ``q_c`` for the unit beam ``direction``, without building one
        (:func:`~lasersim.objective.contour_cost`, the tissue's compiled field lookup)."""
        return contour_cost(self.beam, self.tissue.field_value, self._contour_points(q_c), q_c, direction,
                            self._obstacle_cost)

    def view(self, task=None) -> LaserSurgeryView:
        """The read-only view policies act on (:class:`~lasersim.envs.surgery_view.LaserSurgeryView`)."""
        return LaserSurgeryView(self, task)

    def plan(self, policy) -> np.ndarray:
        """Incidence angle theta (3,) rad that ``policy`` (a registered name or a policy) commands for the next pulse.

        A convenience for one pulse: the policy is reset with seed 0 first.

        Raises:
            ConfigError: an unknown policy.
        """
        policy = make_policy(policy)
        policy.reset(seed=0)
        return np.array(policy.act(self.view()).theta)

    # -- firing --------------------------------------------------------------------------------
    def carving_beam(self, amplitude: float | None = None) -> BeamProfile:
        """The tissue's true profile for a pulse of nominal amplitude ``amplitude`` (m; None: the configured one).

        Raises:
            ParameterError, NonFiniteError: an amplitude that is not a finite number > 0.
        """
        if amplitude is None:
            return self.tissue_beam
        # amplitude * (L_true / L_nominal): exactly ``amplitude`` when the two peaks agree.
        ratio = self.tissue_beam.amplitude / self.beam.amplitude
        return self.tissue_beam.with_amplitude(as_positive(amplitude, "amplitude") * ratio)

    def fire_command(self, command: PulseCommand, *, plan_s: float = 0.0, on_frame=None,
                     contour_cost: bool = True) -> PulseRecord:
        """Fire a policy's :class:`~lasersim.policy.PulseCommand` (see :meth:`fire`; the command's own fields are
        checked by :class:`~lasersim.policy.PulseCommand`, not again here)."""
        index = self._current_index()
        return self._fire(index, command.theta, self.carving_beam(command.amplitude), self._pulse_center(command.center),
                          _seconds(plan_s), on_frame, contour_cost)

    def fire(self, theta, amplitude: float | None = None, *, center=None, plan_s: float = 0.0,
             on_frame=None, contour_cost: bool = True) -> PulseRecord:
        """Fire the next pulse at incidence ``theta`` and carve it.

        A pulse is a transaction: everything is checked before the tissue, the MuJoCo
        heightfield, the totals and the pulse counter change; a pulse rejected after the
        arm moved (a beam the carve refuses, a cut deeper than the heightfield holds) also
        puts the arm back. A beam that misses the tissue (BeamMissError) leaves the arm where
        the IK left it and carves nothing.

        Args:
            theta: (3,) incidence angle, rad (not clipped: callers keep it in the box).
            amplitude: Pulse depth amplitude L of the nominal profile, m (None: the configured
                beam's); the tissue's profile is scaled by the same factor.
            center: (2,) (x, y) of the ablation centre, m (None: the raster's next centre).
            plan_s: Time the caller spent choosing the pulse, s (recorded as ``timings["plan_s"]``).
            on_frame: Called with ``data`` during the arm's move (physics mode), for video.
            contour_cost: Compute the paper's contour cost of ``theta`` for the record (False: the
                record's ``contour_cost_m`` is NaN, "not computed").

        Returns:
            The :class:`PulseRecord`. An IK that does not converge is recorded (``ik``), the
            arm still goes to the IK's best configuration and fires from there.

        Raises:
            ConfigError: the episode is over, or the cavity would outgrow the heightfield's depth.
            ParameterError, ShapeError, NonFiniteError: a bad theta, amplitude, center or plan_s, a
                delivered beam that does not point into the tissue, or new heights outside the heightfield's
                range (an assigned tissue above it; nothing committed, the arm put back).
            BeamMissError: the beam misses the tissue.
        """
        index = self._current_index()
        theta = as_array(theta, "theta", (3,))
        beam = self.carving_beam(amplitude)
        planned_center = self.pulse_center(center)
        return self._fire(index, theta, beam, planned_center, _seconds(plan_s), on_frame, contour_cost)

    def _fire(self, index: int, theta: np.ndarray, beam: BeamProfile, planned_center: np.ndarray, plan_s: float,
              on_frame, contour_cost: bool) -> PulseRecord:
        """:meth:`fire` of checked arguments: the pulse ``index``, its (3,) angle, carving profile and centre."""
        planned_direction = incident_vector(theta)
        timings = {"plan_s": plan_s}
        start = time.perf_counter()
        contour_cost = self._contour_cost(planned_center, planned_direction) if contour_cost else np.nan
        timings["contour_s"] = time.perf_counter() - start
        ik, arm_state, steps, settled = self._move_arm(planned_center, planned_direction, timings, on_frame)
        start = time.perf_counter()
        center, direction = self._delivered(planned_center, planned_direction)
        timings["ray_s"] = (middle := time.perf_counter()) - start
        try:
            result = self.tissue.predict_pulse(center, direction, beam)
            timings["carve_s"] = (carved := time.perf_counter()) - middle
            if result.lowest < self._floor():
                raise self._too_deep(index)
            self._heightfield.check(result.heights)  # before the commit: a refused write changes nothing
        except BaseException:  # a rejected pulse (a beam the carve refuses, too deep a cut): the arm goes back
            self._restore_arm_state(arm_state)
            raise
        self.tissue.commit(result)
        self._upload(result.window)
        self._axis = direction
        timings["ablate_s"] = (end := time.perf_counter()) - start
        timings["write_s"] = end - carved
        self.pulse_index += 1
        return PulseRecord(
            index=index,
            planned_theta=theta.copy(),
            planned_direction=planned_direction,
            delivered_direction=direction,
            planned_center=planned_center,
            delivered_center=center,
            ik=ik,
            volumes=result.volumes,
            contour_cost_m=contour_cost,
            settle_steps=steps,
            settled=settled,
            timings=timings,
            window=result.window,
        )

    def _move_arm(self, center: np.ndarray, direction: np.ndarray, timings: dict[str, float] | None = None,
                  on_frame=None) -> tuple[IKResult, np.ndarray | None, int, bool]:
        """Reach the planned beam (``center`` (3,), unit ``direction`` (3,)): the IK, the arm set (``"kinematic"``) or
        driven (``"physics"``) there; ``"none"``: the point robot, nothing moves.

        Returns the IK's outcome, the arm's state before the move (:meth:`_restore_arm_state`; None: it did not
        move), the physics steps taken and whether the arm settled. Writes ``timings``' ``ik_s`` and ``settle_s``.
        """
        if self.arm == "none":
            if timings is not None:
                timings["ik_s"] = timings["settle_s"] = 0.0
            return self._point_robot(), None, 0, True
        start = time.perf_counter()
        ik = self.ik.solve(center, direction, self.data.qpos.copy())
        q = ik.q[self.scene.qpos_adr]
        middle = time.perf_counter()
        arm_state = self._arm_state()
        addresses = self.scene.qpos_adr, self.scene.dof_adr
        if self.arm == "physics":
            move = drive_to(self.model, self.data, q, max_steps=self.config.settle_steps, on_frame=on_frame,
                            addresses=addresses)
            steps, settled = move.steps, move.settled
        else:
            set_kinematic(self.model, self.data, q, addresses=addresses)
            steps, settled = 0, True
        if timings is not None:
            timings["ik_s"], timings["settle_s"] = middle - start, time.perf_counter() - middle
        return ik, arm_state, steps, settled

    def _delivered(self, center: np.ndarray, direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The delivered beam's centre on the tissue and direction after :meth:`_move_arm`: ``"none"``: the planned
        beam's ray from the stand-off point (:func:`~lasersim.envs.firing.planned_beam`), else the laser site's
        (:func:`~lasersim.envs.firing.delivered_beam`).

        Raises:
            BeamMissError: the beam misses the tissue.
        """
        if self.arm == "none":
            return planned_beam(self.model, self.data, self.scene.tissue_geom_id, center, direction, self.ik.standoff)
        return delivered_beam(self.model, self.data, self.scene.laser_site_id, self.scene.tissue_geom_id)

    def _book_pulse(self, volumes, lowest: float, direction: np.ndarray,
                    window: tuple[slice, slice] | None = None) -> None:
        """The bookkeeping of a pulse whose carve is committed into the tissue's and MuJoCo's arrays elsewhere (the
        compiled paths), in ``window`` (None: not known): the tissue's totals and changed window
        (:meth:`~lasersim.tissue.TissueState.count_pulse`), the box of MuJoCo's heightfield that :meth:`reset`
        restores, the beam's axis and the pulse counter."""
        self.tissue.count_pulse(volumes, lowest, window)
        self._model_changed.widen(window)
        self._axis = direction
        self.pulse_index += 1

    def _floor(self) -> float:
        """The lowest height a pulse may carve to (the heightfield's depth below the surface, scene ``max_depth``), m."""
        return self._top[2] - self.scene.config.max_depth

    def _too_deep(self, index: int) -> ConfigError:
        """The error of pulse ``index`` cutting below :meth:`_floor` (nothing changed)."""
        return ConfigError(
            f"pulse {index} cut deeper than the heightfield holds ({self.scene.config.max_depth * 1e3:g} mm "
            f"below the surface, scene max_depth): fewer passes, a wider raster pitch or a smaller amplitude"
        )

    def _point_robot(self) -> IKResult:
        """The record's pose outcome without an arm: exact by construction, the joints where they are."""
        return IKResult(q=self.data.qpos.copy(), converged=True, position_error_m=0.0, angle_error_rad=0.0,
                        iterations=0)

    # -- rendering -----------------------------------------------------------------------------
    def render(self, camera: str = "wide", depth: bool = False, *, firing: bool = False) -> np.ndarray:
        """Offscreen frame: ``"wide"``, ``"closeup"`` or ``"side_by_side"`` (uint8 RGB, or float32 depth, m).

        Args:
            camera: Model camera, or ``"side_by_side"`` (wide | closeup, RGB only).
            depth: Metric depth instead of RGB.
            firing: Draw the beam from the laser site to the tissue.

        Raises:
            ConfigError: the surgery was made without ``render``, or depth of ``side_by_side``.
        """
        if self.renderer is None:
            raise ConfigError("this LaserSurgery was made without render=(width, height)")
        if camera == "side_by_side":
            if depth:
                raise ConfigError("side_by_side frames are RGB only")
            return self.renderer.side_by_side(self.data, firing=firing)
        return self.renderer.render(self.data, camera, depth=depth, firing=firing)

    def close(self) -> None:
        """Release the renderer (if any)."""
        if self.renderer is not None:
            self.renderer.close()
            self.renderer = None
