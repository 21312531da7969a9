"""``lasersim bench env``: steps per second of ``lasersim/LaserAblation-v0``, and where a step's time goes.

Figures, all from one run (the machine may be shared: compare the ratios, not the absolute rates):

- ``{arm}_steps_per_s`` for ``arm`` in ``none``, ``kinematic``, ``physics``: one
  ``gymnasium.make`` environment (with gymnasium's wrappers), stepped with the perpendicular
  action (theta = 0: the figure is the env's own cost, i.e. IK, arm, ray cast, carving,
  contour cost and observation, without a planner); ``{arm}_tilted_steps_per_s`` for ``none``
  and ``kinematic``: the same with seeded actions uniform in the box (a tilted pulse takes the
  carving's winding-number path, a vertical one does not); ``{arm}_no_contour_steps_per_s``: the
  perpendicular run with the task option ``contour_cost=False`` (no paper's contour cost in ``info``);
- ``{arm}_unbatched_steps_per_s`` for ``none`` and ``kinematic``: the single env with ``batched = False`` (the
  task's own path: the profile's numpy depths, the numpy contour cost; the reference of the batched path, the same
  floats) and ``{arm}_batched_speedup``, the default single env's rate over it;
- ``{arm}_vec16_steps_per_s`` for ``none`` and ``kinematic``: the batched
  :class:`~lasersim.envs.vector_env.TaskVectorEnv` of 16 envs (``vectorization_mode=
  "vector_entry_point"``, one process), perpendicular action, all envs' steps counted, and its
  ratio to the single env (``{arm}_vec16_speedup``; ``{arm}_vec16_unbatched_speedup`` to the unbatched one); one core: the compiled kernels are serial, and the
  batched env runs in this process, so with ``OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1`` in the
  environment (numpy's BLAS threads are fixed when numpy loads) the whole figure is one thread's;
- ``kinematic_vec2_async_steps_per_s``: gymnasium's ``AsyncVectorEnv`` of 2 envs (one worker
  process per env, i.e. per core here; ``AutoresetMode.SAME_STEP`` so every step fires a pulse).

A timed run is whole episodes of the default raster per env (:data:`EPISODES`, resets
included); each figure is the best of :data:`REPEATS` runs, and the single, tilted and 16-env runs
of an arm are timed in turn, round by round (:func:`interleaved_steps_per_second`), so that their
ratios see the same load.

``{arm}_vec16_reset_ms`` for ``none`` and ``kinematic``: the mean ms of one env's reset (``LaserAblationEnv.reset``,
the first observation included) in the 16-env batched env's autoreset steps after whole episodes (perpendicular
action), and ``{arm}_vec16_reset_whole_ms`` the same with each reset told that every node changed (the tissue's
:meth:`~lasersim.tissue.TissueState.mark_changed` and the surgery's heightfield box: the whole tissue and heightfield
restored, the reference of the changed windows' restore); the two envs timed in turn, :data:`REPEATS` resets per env
each.

:func:`batched_breakdown` splits a batched step, single (``{arm}_batched_ms_{stage}``) and 16-env
(``{arm}_vec16_ms_{stage}``, per env step), into :data:`BATCHED_STAGES`; ``{arm}_vec16_speedup_bound``
(:func:`speedup_bound`) is the ratio a 16-env step would reach if only its two compiled per-env passes took time.

The per-stage breakdown ``{arm}_ms_{stage}`` (mean ms per step, single env on the task's own path
(``batched = False``), perpendicular action, a separate run of :data:`EPISODES` episodes, resets
outside the means) splits a step into: ``contour`` (the paper's contour
cost of the fired angle, in ``info``), ``ik``, ``settle`` (physics drive or kinematic set),
``ray``, ``carve_kernel`` (:meth:`~lasersim.tissue.TissueState.carve`: the new heights),
``carve_volumes`` (the rest of ``predict_pulse``: the removed, target and over-cut volumes),
``write`` (commit, heightfield write-back), ``observation``, ``fire_rest`` (the surgery's
remaining bookkeeping and the task's reward and info) and ``wrappers`` (gymnasium's wrapper
stack and the env's ``step`` itself); the stages sum to ``{arm}_ms_step``.

The reference (``none_reference_ms_{stage}`` for the stages the compiled paths replaced, and
``none_reference_ms_step``): the same breakdown with the tissue's numpy kernel
(``TissueState(kernel="numpy")``: the numpy over-cut integral, contour lattice, observation patch
and carving) and a per-call :func:`~lasersim.envs.heightfield.write_heights` (every lookup and a
whole-grid check per write), as before issue 13; ``none_reference_speedup`` is the ratio of the
steps, ``none_reference_identical`` whether both runs end with the same heights, damage record and
volume totals bit for bit.

Aims (issue 13): ``none`` >= 3000 steps/s, ``kinematic`` >= 1000, ``physics`` >= 300; the
16-env batched ``none`` >= 4 x the single env.

``lasersim/LaserResection-v0`` (:func:`resection_figures`): ``resection_{arm}_steps_per_s`` for
each arm mode, one env on the lesion the reset seed 0 draws (``terminate_on_critical=False``,
``completeness_threshold=1``), a timed run is the reset with seed 0 and the whole episode (its pulse budget; at
most :data:`RESECTION_STEPS` steps), the same seeded actions every run: centres uniform over the centre box,
perpendicular, the nominal amplitude (the train split: every pulse is randomised, so its beam is tilted by the
pointing noise and takes the carving's tilted path). Every run is the same work, so the best run is not a cheaper
stretch of the episode: a step's cost falls by about 2.5x from the episode's first pulses on the pristine surface to
its last (runs of 100 steps taken in turn along the episodes, the protocol before, gave 1.3-1.7x the whole episode's
rate);
:func:`resection_reset_figures`: ``resection_fresh_reset_ms``, a reset onto a train lesion not seen before (what
every episode of the train split pays: its lesion is drawn anew, so the timed runs' reset, on a cached lesion, leaves
it out), beside ``resection_cached_reset_ms`` and the lesions' mean budget ``resection_fresh_budget``; and
:func:`bowl_field_figures`, a bowl lesion's field sampled by the compiled distance against its numpy reference;
``resection_none_train_steps_per_s`` (:func:`resection_train_steps_per_second`): whole episodes on new train lesions,
their resets included (the rate of the train split in RL), beside ``resection_none_steps_per_s``'s fixed lesion;
``resection_{arm}_own_steps_per_s`` for ``none`` and ``kinematic``: the same with ``task.compiled = False``
(the surgery's own pulse path, the reference of :mod:`lasersim.envs.resection_pulse`), and
``resection_{arm}_nominal_steps_per_s``: the same env with ``randomize=False`` (no pointing noise: every
pulse perpendicular, as in the ablation env's ``{arm}_steps_per_s``; its ``_tilted_`` figure is the
tilted one), the three timed in turn, and ``resection_{arm}_compiled_speedup`` (compiled / own);
``resection_nominal_none_ms_{stage}`` the breakdown of the nominal ``none`` env; ``resection_kinematic_no_contour_steps_per_s`` the kinematic one
with the task option ``contour_cost=False``; the breakdown
``resection_{arm}_ms_{stage}`` of :data:`RESECTION_STAGES` is the ablation one with ``metrics``
(the task's resection metrics update after each pulse) beside ``observation`` (its maps),
``action`` (the action's decoding, ``ResectionTask.aim``), ``noise`` (the pulse's randomised
noise), ``reward_info`` (the reward and the info dict), ``fire_rest`` (the surgery's remaining
per-pulse work: checks, the carving profile, the record; a void pulse's ray) and ``wrappers`` (gymnasium's wrappers
and the env's own step). On the compiled path (``none`` and ``kinematic``) ``carve_kernel`` is the whole carve:
the window and lit floor (:meth:`~lasersim.tissue.TissueState.carve_nodes`), the exponents and the compiled
contour cost, heights, over-cut and volumes (``contour`` and ``carve_volumes`` are 0: inside it), ``write`` the
compiled commit and write-back (the one ``np.exp`` and the record in ``fire_rest``);
``resection_none_reference_ms_{stage}`` (:data:`RESECTION_REFERENCE_STAGES`, ``step``) the ``none`` breakdown on
the surgery's own path with every pulse scored and observed from scratch (:func:`resection_reference_breakdown`,
the reference of the compiled pulse and the windowed update), ``resection_none_reference_speedup`` and
``resection_none_reference_identical``.
The IK's reference: ``{arm}_qp_steps_per_s`` and ``resection_{arm}_qp_steps_per_s``
(``kinematic`` and ``physics``) are the same runs with ``EpisodeConfig.ik_solver = "qp"`` (mink's
QP alone, the default before issue 13), ``..._gauss_newton_steps_per_s`` the default
``"gauss_newton"`` beside them (for ``LaserAblation-v0`` the two timed in turn), with their ratio
``..._gauss_newton_speedup``, and ``resection_qp_kinematic_ms_{stage}`` the QP's kinematic breakdown.

:func:`arm_path_figures`, timed in one process along the default raster (pulse by pulse,
the two paths interleaved, best of :data:`REPEATS` each): ``contour_objective_ms`` (the
reference, :class:`~lasersim.objective.ContourObjective` built and evaluated) against
``contour_fire_ms`` (what :meth:`~lasersim.envs.surgery.LaserSurgery.fire` records, the same
sum to the bit), and ``ik_qp_ms`` (:meth:`~lasersim.planners.BeamIK.solve_qp`, mink's QP alone)
against ``ik_gauss_newton_ms`` (``gauss_newton=True``) from the same warm start, with their
ratios and ``ik_gauss_newton_max_dq_rad``, the largest joint difference of the two solutions.
:func:`ik_accuracy_figures`: both solvers' pose errors over tilted pulses (``ik_{solver}_..._error_...``).
"""

from __future__ import annotations

import itertools
import time
from collections import defaultdict

import gymnasium
import numpy as np

from lasersim.benchmarking import best_of
from lasersim.boundaries import GaussianBowl
from lasersim.envs import resection_pulse, resection_task
from lasersim.envs.gym_env import ENV_ID
from lasersim.envs.heightfield import HeightfieldWriter, write_heights
from lasersim.envs.resection_env import ENV_ID as RESECTION_ID
from lasersim.lazy_import import lazy_module
from lasersim.lesion_splits import train_generator, train_lesion
from lasersim.rotation import incident_vector
from lasersim.tissue import TissueState

ARMS = ("none", "kinematic", "physics")
"""Arm modes of the single-env figures."""
EPISODES = {"none": 4, "kinematic": 4, "physics": 2}
"""Whole episodes per env in one timed run, per arm mode (the 16-env runs: one episode per env)."""
REPEATS = 3
"""Timed runs per figure (the best counts)."""
VECTOR_ENVS = 16
"""Envs of the batched vector env figure."""
STAGES = ("contour", "ik", "settle", "ray", "carve_kernel", "carve_volumes", "write", "observation",
          "fire_rest", "wrappers")
"""The per-stage breakdown of a step (module docstring)."""


def _actions(env, n_steps: int, tilted: bool) -> np.ndarray:
    """``n_steps`` actions for ``env``: zeros, or seeded uniform in the box (float32)."""
    space = env.action_space
    if not tilted:
        return np.zeros((n_steps, *space.shape), dtype=np.float32)
    return np.random.default_rng(0).uniform(space.low, space.high, (n_steps, *space.shape)).astype(np.float32)


def _stepper(env, n_steps: int, tilted: bool = False):
    """Return a callable that steps ``env`` (single or vector) ``n_steps`` times, resetting at episode ends."""
    actions = _actions(env, n_steps, tilted)
    vector = isinstance(env, gymnasium.vector.VectorEnv)
    env.reset(seed=0)

    def run() -> None:
        for action in actions:
            _, _, terminated, truncated, _ = env.step(action)
            if not vector and (terminated or truncated):
                env.reset()

    return run


def _make(arm: str, num_envs: int, mode: str, **options):
    if num_envs == 1:
        batched = options.pop("batched", True)
        env = gymnasium.make(ENV_ID, arm=arm, **options)
        env.unwrapped.batched = batched
        return env, env.unwrapped.surgery.n_pulses
    kwargs = {"vector_kwargs": {"autoreset_mode": gymnasium.vector.AutoresetMode.SAME_STEP}} if mode == "async" else {}
    env = gymnasium.make_vec(ENV_ID, num_envs=num_envs, vectorization_mode=mode, arm=arm, **kwargs)
    n_pulses = env.envs[0].n_pulses if mode == "vector_entry_point" else env.get_attr("n_pulses")[0]
    return env, n_pulses


def steps_per_second(arm: str, num_envs: int = 1, mode: str = "async", tilted: bool = False) -> float:
    """Return env steps per second (all envs counted) for ``arm`` with ``num_envs`` envs.

    Args:
        arm: The arm mode.
        num_envs: 1 (``gymnasium.make``) or more (``gymnasium.make_vec``).
        mode: The vectorization mode for ``num_envs > 1``: ``"async"`` or ``"vector_entry_point"``.
        tilted: Seeded actions uniform in the box instead of the perpendicular one.
    """
    return interleaved_steps_per_second([(arm, num_envs, mode, tilted)])[0]


def interleaved_steps_per_second(runs: list[tuple]) -> list[float]:
    """:func:`steps_per_second` of each ``(arm, num_envs, mode, tilted[, options])``, their timed runs taken in turn.

    ``options``: keyword options of a single env (``gymnasium.make``).

    Each env is warmed up once, then the envs are timed one after the other, :data:`REPEATS` rounds,
    the best round of each counting: a change of the machine's load between rounds hits all alike,
    so their ratios hold better than those of separate measurements.
    """
    envs, steppers, counts = [], [], []
    try:
        for arm, num_envs, mode, tilted, *options in runs:
            env, n_pulses = _make(arm, num_envs, mode, **(options[0] if options else {}))
            envs.append(env)
            n_steps = (EPISODES[arm] if num_envs == 1 or mode == "async" else 1) * n_pulses
            steppers.append(_stepper(env, n_steps, tilted))
            counts.append(n_steps * num_envs)
        seconds = _interleaved_best(steppers)
    finally:
        for env in envs:
            env.close()
    return [count / best for count, best in zip(counts, seconds)]


def _interleaved_best(runs: list, rounds: int | None = None) -> list[float]:
    """The best wall time of each of ``runs`` (callables) over ``rounds`` (None: :data:`REPEATS`) rounds taking them
    in turn, after one warm-up call each, s."""
    for run in runs:
        run()
    seconds = [np.inf] * len(runs)
    for _ in range(REPEATS if rounds is None else rounds):
        for k, run in enumerate(runs):
            start = time.perf_counter()
            run()
            seconds[k] = min(seconds[k], time.perf_counter() - start)
    return seconds


def _timed(owner, name: str, totals: dict[str, float]) -> None:
    """Replace ``owner.name`` by a wrapper that adds its wall time to ``totals[name]``."""
    method = getattr(owner, name)

    def timed(*args, **kwargs):
        start = time.perf_counter()
        try:
            return method(*args, **kwargs)
        finally:
            totals[name] += time.perf_counter() - start

    setattr(owner, name, timed)


def stage_breakdown(arm: str, prepare=None, states: list | None = None) -> dict[str, float]:
    """Return the mean ms per step of each of :data:`STAGES` and of the whole step, single env, :data:`EPISODES` episodes.

    ``prepare(surgery)``, if given, runs on the fresh env's surgery first (the reference's numpy
    paths); ``states``, if given, gets the final (heights, damage record, totals) appended.
    """
    env = gymnasium.make(ENV_ID, arm=arm)
    env.unwrapped.batched = False  # the task's own path, whose pulses record their stages
    surgery, task = env.unwrapped.surgery, env.unwrapped.task
    if prepare is not None:
        prepare(surgery)
    totals: dict[str, float] = defaultdict(float)
    for owner, name in ((surgery.tissue, "carve"), (surgery, "fire"), (task, "transition"), (task, "observation")):
        _timed(owner, name, totals)
    stages: dict[str, float] = defaultdict(float)
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    try:
        env.reset(seed=0)
        env.step(action)  # warm-up
        env.reset(seed=0)
        totals.clear()
        step_s, n_steps, episodes = 0.0, 0, 0
        while episodes < EPISODES[arm]:
            start = time.perf_counter()
            _, _, terminated, truncated, _ = env.step(action)
            step_s += time.perf_counter() - start
            n_steps += 1
            timings = env.unwrapped.last_record.timings
            for stage in ("contour", "ik", "settle", "ray", "write"):
                stages[stage] += timings[f"{stage}_s"]
            stages["carve_volumes"] += timings["carve_s"]
            if terminated or truncated:
                episodes += 1
                observation_s = totals["observation"]
                if episodes == EPISODES[arm] and states is not None:
                    tissue = surgery.tissue
                    states.append((tissue.heights.copy(), tissue.overcut_depth.copy(), tissue.totals))
                env.reset()
                totals["observation"] = observation_s  # the reset's observation is not a step's
    finally:
        env.close()
    stages["carve_volumes"] -= totals["carve"]
    stages["carve_kernel"] = totals["carve"]
    stages["observation"] = totals["observation"]
    fired = sum(stages[stage] for stage in ("contour", "ik", "settle", "ray", "carve_kernel", "carve_volumes", "write"))
    stages["fire_rest"] = totals["transition"] - fired
    stages["wrappers"] = step_s - totals["transition"] - totals["observation"]
    figures = {f"{arm}_ms_{stage}": stages[stage] * 1e3 / n_steps for stage in STAGES}
    figures[f"{arm}_ms_step"] = step_s * 1e3 / n_steps
    return figures


BATCHED_STAGES = ("plan", "deliver", "arguments", "exp", "carve_commit", "book", "rest")
"""The per-stage breakdown of a batched step (:func:`batched_breakdown`)."""


def batched_breakdown(arm: str, num_envs: int) -> dict[str, float]:
    """Mean ms per env step of each of :data:`BATCHED_STAGES` on the batched path, perpendicular action.

    ``num_envs`` 1: the single env (``gymnasium.make``, :data:`EPISODES` episodes); more: the batched
    vector env (one episode per env), per env step. The stages, timed around
    :class:`~lasersim.envs.pulse_batch.PulseBatch`'s steps: ``plan`` (the address table's checks, the carving
    profiles, the planned beams in one compiled call), ``deliver`` (the ray per env, or the IK and the arm, a
    tilted beam's window), ``arguments`` (the windows, contour lattices and every exponent, one compiled call),
    ``exp`` (the one numpy exponential and its Python around it), ``carve_commit`` (every contour cost, carving,
    check, commit, write-back and observation row, one compiled call), ``book`` (the tissues' totals and
    counters, rewards and info arrays), ``rest`` (action decoding, the pending records, resets' bookkeeping, the
    infos' dict, gymnasium's wrappers). Keys ``{arm}_batched_ms_{stage}`` (single) or ``{arm}_vec{N}_ms_{stage}``
    and ``..._ms_step``.
    """
    from lasersim.envs import pulse_batch_kernel

    if num_envs == 1:
        env, n_pulses = _make(arm, 1, "async")
        batch, prefix = env.unwrapped._pulses, f"{arm}_batched"
    else:
        env, n_pulses = _make(arm, num_envs, "vector_entry_point")
        batch, prefix = env._pulses, f"{arm}_vec{num_envs}"
    totals: dict[str, float] = defaultdict(float)
    for name in ("fire", "_plan", "_deliver", "_arguments", "_carve_commit", "_book"):
        _timed(batch, name, totals)
    kernels = {name: getattr(pulse_batch_kernel, name) for name in ("batch_arguments", "batch_carve_commit")}
    for name in kernels:
        _timed(pulse_batch_kernel, name, totals)
    n_steps = (EPISODES[arm] if num_envs == 1 else 1) * n_pulses
    run = _stepper(env, n_steps)
    try:
        run()  # warm-up
        totals.clear()
        start = time.perf_counter()
        run()
        step_s = time.perf_counter() - start
    finally:
        for name, kernel in kernels.items():
            setattr(pulse_batch_kernel, name, kernel)
        env.close()
    stages = {"plan": totals["_plan"], "deliver": totals["_deliver"], "arguments": totals["batch_arguments"],
              "exp": totals["_arguments"] - totals["batch_arguments"], "carve_commit": totals["batch_carve_commit"],
              "book": totals["_book"] + totals["_carve_commit"] - totals["batch_carve_commit"]}
    stages["book"] += totals["fire"] - sum(totals[name] for name in ("_plan", "_deliver", "_arguments",
                                                                      "_carve_commit", "_book"))
    stages["rest"] = step_s - totals["fire"]
    count = n_steps * num_envs
    figures = {f"{prefix}_ms_{stage}": stages[stage] * 1e3 / count for stage in BATCHED_STAGES}
    figures[f"{prefix}_ms_step"] = step_s * 1e3 / count
    return figures


BOUND_STAGES = ("arguments", "carve_commit")
"""The compiled per-env passes of a batched step (:func:`batched_breakdown`): each env's exponents and its carve
and commit, loops over its own window that a batch runs once per env."""


def speedup_bound(figures: dict[str, float], arm: str, num_envs: int) -> float:
    r"""The speed-up the ``num_envs``-env batch would reach if its every stage but :data:`BOUND_STAGES` took no
    time: ``{arm}_vec{N}_speedup`` (the timed runs' :math:`t_1 / t_N`, taken in turn) times the batch's step over its
    per-env kernels in :func:`batched_breakdown` (:math:`t'_N / (a_N + k_N)`, one run, two timers a batched step
    shared by its envs); :math:`pprox t_1 / (a_N + k_N)`, each factor a ratio of one run's times.

    The single env runs the same two kernels (a batch of one), so making them faster shortens both sides of the
    ratio it bounds; ``deliver``'s per-env ray or IK is counted free. An estimate from two runs, not a guaranteed
    upper bound on ``{arm}_vec{N}_speedup``; a run whose host slows the single env's rounds more than the batch's
    inflates both.

    Raises:
        KeyError: ``figures`` lacks the batch's speed-up or one of its breakdown's stages.
    """
    kernels_ms = sum(figures[f"{arm}_vec{num_envs}_ms_{stage}"] for stage in BOUND_STAGES)
    return figures[f"{arm}_vec{num_envs}_speedup"] * figures[f"{arm}_vec{num_envs}_ms_step"] / kernels_ms


def reset_figures(arm: str) -> dict[str, float]:
    """``{arm}_vec{N}_reset_ms`` and ``..._reset_whole_ms`` (module docstring), their runs taken in turn."""
    runs, totals = [], []
    try:
        for whole in (False, True):
            env, n_pulses = _make(arm, VECTOR_ENVS, "vector_entry_point")
            runs.append((env, _stepper(env, n_pulses + 1)))  # whole episodes and the step that resets every env
            total: dict[str, float] = defaultdict(float)
            for single in env.envs:
                if whole:
                    single.reset = _whole_reset(single)
                _timed(single, "reset", total)
            totals.append(total)
        for round_ in range(REPEATS + 1):  # the first a warm-up
            for (_, run), total in zip(runs, totals):
                if round_ == 1:
                    total.clear()
                run()
    finally:
        for env, _ in runs:
            env.close()
    count = REPEATS * VECTOR_ENVS
    return {f"{arm}_vec{VECTOR_ENVS}_reset{name}_ms": total["reset"] * 1e3 / count
            for name, total in zip(("", "_whole"), totals)}


def _whole_reset(env):
    """``env.reset`` after telling the tissue and the surgery that every node changed (the whole-grid reference)."""
    reset = env.reset

    def whole(**kwargs):
        env.surgery.tissue.mark_changed()
        env.surgery._model_changed.add()  # and MuJoCo's heightfield, whole
        return reset(**kwargs)

    return whole


class _PerCallWriter:
    """The heightfield write-back before issue 13: :func:`write_heights` per call (lookups and a whole-grid check)."""

    def __init__(self, model, hfield_id: int) -> None:
        self.model, self.hfield_id = model, hfield_id

    def write(self, heights, window=None) -> None:
        write_heights(self.model, self.hfield_id, heights, window)

    def check(self, heights) -> None:
        HeightfieldWriter(self.model, self.hfield_id).check(heights)


REFERENCE_STAGES = ("contour", "carve_kernel", "carve_volumes", "write", "observation")
"""The stages whose compiled paths the reference replaces by the numpy ones."""


def reference_breakdown() -> dict[str, float]:
    """The ``none`` stage breakdown with the numpy paths beside the compiled ones, and their agreement (module doc)."""
    def numpy_paths(surgery) -> None:
        tissue = surgery.tissue
        surgery.tissue = TissueState(tissue.x, tissue.y, tissue.pristine, tissue.field, kernel="numpy")
        surgery._heightfield = _PerCallWriter(surgery.model, surgery.scene.hfield_id)  # the bench's own swap

    states: list = []
    figures = stage_breakdown("none", states=states)
    reference = stage_breakdown("none", numpy_paths, states)
    for stage in (*REFERENCE_STAGES, "step"):
        figures[f"none_reference_ms_{stage}"] = reference[f"none_ms_{stage}"]
    figures["none_reference_speedup"] = figures["none_reference_ms_step"] / figures["none_ms_step"]
    (heights, damage, totals), (ref_heights, ref_damage, ref_totals) = states
    figures["none_reference_identical"] = bool(np.array_equal(heights, ref_heights) and totals == ref_totals
                                               and np.array_equal(damage, ref_damage))
    return figures


def env_figures() -> dict[str, float]:
    """Every figure of the module docstring, from one run."""
    figures: dict[str, float] = {}
    for arm in ("none", "kinematic"):  # the single env (also unbatched, without the contour cost), tilted, batched
        single, unbatched, lean, tilted, vector = interleaved_steps_per_second(
            [(arm, 1, "async", False), (arm, 1, "async", False, {"batched": False}),
             (arm, 1, "async", False, {"contour_cost": False}), (arm, 1, "async", True),
             (arm, VECTOR_ENVS, "vector_entry_point", False)]
        )
        figures[f"{arm}_steps_per_s"], figures[f"{arm}_tilted_steps_per_s"] = single, tilted
        figures[f"{arm}_unbatched_steps_per_s"], figures[f"{arm}_batched_speedup"] = unbatched, single / unbatched
        figures[f"{arm}_no_contour_steps_per_s"] = lean
        figures[f"{arm}_vec{VECTOR_ENVS}_steps_per_s"] = vector
        figures[f"{arm}_vec{VECTOR_ENVS}_speedup"] = vector / single
        figures[f"{arm}_vec{VECTOR_ENVS}_unbatched_speedup"] = vector / unbatched
        for num_envs in (1, VECTOR_ENVS):
            figures.update(batched_breakdown(arm, num_envs))
        figures[f"{arm}_vec{VECTOR_ENVS}_speedup_bound"] = speedup_bound(figures, arm, VECTOR_ENVS)
        figures.update(reset_figures(arm))
    figures["physics_steps_per_s"] = steps_per_second("physics")
    figures["kinematic_vec2_async_steps_per_s"] = steps_per_second("kinematic", num_envs=2)
    for arm in ARMS:
        figures.update(reference_breakdown() if arm == "none" else stage_breakdown(arm))
    figures.update(resection_figures())
    figures.update(arm_path_figures())
    figures.update(ik_accuracy_figures())
    return figures


RESECTION_STEPS: dict[str, int | None] = {"none": None, "kinematic": None, "physics": None}
"""The most steps of one timed ``LaserResection-v0`` run (and of its breakdown), per arm mode; None: the whole
episode."""
RESECTION_ROUNDS = 7
"""Rounds of :func:`resection_compiled_figures`."""
RESECTION_STAGES = ("contour", "ik", "settle", "ray", "carve_kernel", "carve_volumes", "write", "metrics",
                    "observation", "action", "noise", "reward_info", "fire_rest", "wrappers")
"""The per-stage breakdown of a resection step (module docstring)."""
GAUSS_NEWTON, QP = {"ik_solver": "gauss_newton"}, {"ik_solver": "qp"}
"""The episode configs of the ``gauss_newton`` figures (the default solver) and of their ``qp`` reference."""


def _resection(arm: str, config: dict | None = None, compiled: bool = True, **options):
    """A ``LaserResection-v0`` env (task ``options``; ``compiled`` False: the surgery's own path) reset with seed 0
    and the seeded actions of one timed run (module docstring): its budget's, at most :data:`RESECTION_STEPS`."""
    env = gymnasium.make(RESECTION_ID, arm=arm, config=config, terminate_on_critical=False, completeness_threshold=1.0,
                         **options)
    env.unwrapped.task.compiled = compiled
    env.reset(seed=0)
    limit = RESECTION_STEPS[arm]
    count = env.unwrapped.task.target.budget if limit is None else min(limit, env.unwrapped.task.target.budget)
    return env, _seeded_actions(count, env.action_space.shape)


def _seeded_actions(count: int, shape: tuple[int, ...]) -> np.ndarray:
    """The bench's ``count`` resection actions: seeded uniform centres, the angles' middle, full amplitude."""
    actions = np.zeros((count, *shape), dtype=np.float32)
    actions[:, :2] = np.random.default_rng(0).uniform(-1.0, 1.0, (count, 2))
    actions[:, 4] = 1.0
    return actions


def _episode(env, actions: np.ndarray, step=None, reset: bool = True) -> int:
    """Reset ``env`` with seed 0 (``reset``) and step it with ``actions`` until its episode ends or they run out
    (``step``: the env's ``step``, or a timed one); return the steps."""
    if reset:
        env.reset(seed=0)
    step = env.step if step is None else step
    count = 0
    for action in actions:
        count += 1
        _, _, terminated, truncated, _ = step(action)
        if terminated or truncated:
            break
    return count


def _resection_run(arm: str, config: dict | None = None, **options):
    """A :func:`_resection` env, a callable that runs its timed run (:func:`_episode`) and a list that gets each run's
    steps (the same every run: the episode is seeded)."""
    env, actions = _resection(arm, config, **options)
    steps: list[int] = []

    def run() -> None:
        steps.append(_episode(env, actions))

    return env, run, steps


def resection_steps_per_second(arm: str, config: dict | None = None, **options) -> float:
    """Return ``LaserResection-v0`` steps per second for ``arm`` (the best of :data:`REPEATS` timed runs after one
    warm-up; module docstring)."""
    env, run, steps = _resection_run(arm, config, **options)
    try:
        seconds = best_of(run, repeats=REPEATS, warmup=1)
        return steps[-1] / seconds
    finally:
        env.close()


def resection_compiled_figures(arm: str) -> dict[str, float]:
    """``resection_{arm}_steps_per_s`` (the compiled path, the default), ``..._own_steps_per_s`` (``compiled =
    False``: the surgery's own path, the reference) and ``..._nominal_steps_per_s`` (the compiled path with
    ``randomize=False``: perpendicular pulses, the ablation figures' protocol) timed in turn,
    :data:`RESECTION_ROUNDS` rounds, and the first two's ratio."""
    runs = [_resection_run(arm, compiled=compiled, **options)
            for compiled, options in ((True, {}), (False, {}), (True, {"randomize": False}))]
    try:
        seconds = _interleaved_best([run for _, run, _ in runs], RESECTION_ROUNDS)
        fast, own, nominal = (steps[-1] / best for (_, _, steps), best in zip(runs, seconds))
    finally:
        for env, _, _ in runs:
            env.close()
    return {f"resection_{arm}_steps_per_s": fast, f"resection_{arm}_own_steps_per_s": own,
            f"resection_{arm}_compiled_speedup": fast / own, f"resection_{arm}_nominal_steps_per_s": nominal}


def resection_stage_breakdown(arm: str, config: dict | None = None, prefix: str = "resection", prepare=None,
                              states: list | None = None, **options) -> dict[str, float]:
    """Return ``{prefix}_{arm}_ms_{stage}`` of :data:`RESECTION_STAGES` and ``..._ms_step``, mean ms per step.

    ``prepare(task)``, if given, runs on the fresh env's task first; ``states``, if given, gets the
    last step's (observation, info) appended; ``options`` go to the env (``randomize=False``).
    """
    env, actions = _resection(arm, config, **options)
    surgery, task = env.unwrapped.surgery, env.unwrapped.task
    if prepare is not None:
        prepare(task)
    env.step(actions[0])  # warm-up
    env.reset(seed=0)  # before the timers: the reset's metrics and observation stay out of the means
    compiled = task.compiled and resection_pulse.supports(surgery)
    totals: dict[str, float] = defaultdict(float)
    records = []

    def fire(command, fire=task.fire):
        outcome = fire(command)  # (record or None, the metrics before)
        records.append(outcome[0])
        return outcome

    task.fire = fire
    kernel = lazy_module("lasersim.envs.pulse_batch_kernel")  # the compiled pulse's calls from Python
    patched = [(kernel, "pulse_arguments"), (kernel, "carve_pulse"), (kernel, "commit_window")]
    originals = [getattr(owner, name) for owner, name in patched]
    for owner, name in ((surgery.tissue, "carve"), (surgery.tissue, "carve_nodes"), (task, "fire"), (task, "_metrics"),
                        (task, "observation"), (task, "aim"), (task, "_noisy"), (task, "reward"), (task, "info"),
                        *patched):
        _timed(owner, name, totals)
    step_s, last = 0.0, []

    def step(action):
        nonlocal step_s
        start = time.perf_counter()
        outcome = env.step(action)
        step_s += time.perf_counter() - start
        last[:] = outcome
        return outcome

    try:
        n = _episode(env, actions, step, reset=False)
    finally:
        for (owner, name), original in zip(patched, originals):  # the kernels' modules are shared: put them back
            setattr(owner, name, original)
        env.close()
    if states is not None:
        states.append((last[0], last[4], surgery.tissue.heights.copy()))
    stages: dict[str, float] = defaultdict(float)
    for timings in (record.timings for record in records if record is not None):  # None: a void pulse
        for stage in ("contour", "ik", "settle", "ray") if compiled else ("contour", "ik", "settle", "ray", "write"):
            stages[stage] += timings[f"{stage}_s"]
        stages["carve_volumes"] += 0.0 if compiled else timings["carve_s"]
    if compiled:  # the window, lit floor, exponents and the compiled carve (contour cost, volumes inside), the commit
        stages["carve_kernel"] = totals["carve_nodes"] + totals["pulse_arguments"] + totals["carve_pulse"]
        stages["write"] = totals["commit_window"]
    else:
        stages["carve_volumes"] -= totals["carve"]
        stages["carve_kernel"] = totals["carve"]
    stages["metrics"], stages["observation"] = totals["_metrics"], totals["observation"]
    stages["action"], stages["noise"], stages["reward_info"] = totals["aim"], totals["_noisy"], totals["reward"] + totals["info"]
    fired = sum(stages[stage] for stage in ("contour", "ik", "settle", "ray", "carve_kernel", "carve_volumes", "write"))
    stages["fire_rest"] = totals["fire"] - fired - totals["_metrics"] - totals["_noisy"]
    stages["wrappers"] = step_s - totals["fire"] - totals["observation"] - stages["action"] - stages["reward_info"]
    figures = {f"{prefix}_{arm}_ms_{stage}": stages[stage] * 1e3 / n for stage in RESECTION_STAGES}
    figures[f"{prefix}_{arm}_ms_step"] = step_s * 1e3 / n
    return figures


RESECTION_REFERENCE_STAGES = ("contour", "carve_kernel", "carve_volumes", "write", "metrics", "observation")
"""The resection stages whose fast paths the reference replaces (:func:`resection_reference_breakdown`)."""


def resection_reference_breakdown() -> dict[str, float]:
    """The ``none`` resection breakdown beside its reference: the surgery's own path, every pulse scored and observed
    from scratch.

    ``resection_none_reference_ms_{stage}`` (:data:`RESECTION_REFERENCE_STAGES` and ``step``): the task with
    ``compiled = False`` (the surgery's own pulse: the profile's numpy depths, the carving kernels one by one, the
    commit and write-back), the full recomputation per pulse (every column split, numpy's sums and percentile; the
    whole map lattice sampled), as before the fast paths; ``resection_none_reference_identical``: whether both runs
    end with the same observation, info and heights bit for bit.
    """
    def full(task) -> None:
        metrics, observation = task._metrics, task.observation

        def observe():
            task._seen = None
            return observation()

        task.compiled = False
        task._metrics = lambda pulse=None: metrics()
        task.observation = observe

    states: list = []
    figures = resection_stage_breakdown("none", states=states)
    reference = resection_stage_breakdown("none", prepare=full, states=states)
    for stage in (*RESECTION_REFERENCE_STAGES, "step"):
        figures[f"resection_none_reference_ms_{stage}"] = reference[f"resection_none_ms_{stage}"]
    step, reference_step = figures["resection_none_ms_step"], reference["resection_none_ms_step"]
    figures["resection_none_reference_speedup"] = reference_step / step
    (observation, info, heights), (ref_observation, ref_info, ref_heights) = states
    info, ref_info = ({k: v for k, v in i.items() if k != "wall_s"} for i in (info, ref_info))
    figures["resection_none_reference_identical"] = bool(
        info == ref_info and all(np.array_equal(observation[k], ref_observation[k]) for k in observation)
        and np.array_equal(heights, ref_heights))
    return figures


def arm_path_figures() -> dict[str, float]:
    """The reference-against-fast-path figures of the module docstring (mean ms per pulse)."""
    from lasersim.envs.surgery import LaserSurgery
    from lasersim.objective import ContourObjective

    surgery = LaserSurgery(arm="kinematic")
    surgery.reset()
    fast = surgery.scene.beam_ik(gauss_newton=True)
    totals: dict[str, float] = defaultdict(float)
    max_dq = 0.0
    theta = np.zeros(3)
    direction = incident_vector(theta)
    for _ in range(surgery.n_pulses):
        center, q0 = surgery.next_center(), surgery.data.qpos.copy()
        paths = {
            "contour_objective": lambda: ContourObjective(surgery.beam, surgery.field, surgery.contour_points(),
                                                          center, eps=surgery.config.eps).value(theta),
            "contour_fire": lambda: surgery._contour_cost(center, direction),
            "ik_qp": lambda: surgery.ik.solve_qp(center, direction, q0),
            "ik_gauss_newton": lambda: fast.solve(center, direction, q0),
        }
        for name, path in paths.items():
            totals[name] += best_of(path, repeats=REPEATS, warmup=0)
        max_dq = max(max_dq, float(np.abs(paths["ik_qp"]().q - paths["ik_gauss_newton"]().q).max()))
        surgery.fire(theta)
    figures = {f"{name}_ms": seconds * 1e3 / surgery.n_pulses for name, seconds in totals.items()}
    figures["contour_speedup"] = figures["contour_objective_ms"] / figures["contour_fire_ms"]
    figures["ik_gauss_newton_speedup"] = figures["ik_qp_ms"] / figures["ik_gauss_newton_ms"]
    figures["ik_gauss_newton_max_dq_rad"] = max_dq
    return figures


IK_ACCURACY_PULSES = 144
"""Pulses of :func:`ik_accuracy_figures` (four episodes of the default raster)."""


def ik_accuracy_figures() -> dict[str, float]:
    """Both IK solvers' pose errors over :data:`IK_ACCURACY_PULSES` tilted pulses of the kinematic default episode.

    Per pulse, seeded angles uniform in the box (the default's planner tilts up to 40 deg): ``solve_qp``
    (mink's QP alone) and the fast path from the same warm start (the fired solution of the last pulse, the
    fast path's), then the pulse is fired. ``ik_{solver}_position_error_um_{median,max}`` and
    ``ik_{solver}_angle_error_urad_{median,max}``: the errors the solvers end on; ``ik_{solver}_unconverged``
    the poses each left unconverged.
    """
    from lasersim.envs.surgery import LaserSurgery

    surgery = LaserSurgery(arm="kinematic")
    rng = np.random.default_rng(0)
    errors: dict[str, list] = {"qp": [], "gauss_newton": []}
    while sum(map(len, errors.values())) < 2 * IK_ACCURACY_PULSES:
        surgery.reset()
        while not surgery.done and len(errors["qp"]) < IK_ACCURACY_PULSES:
            theta = np.array([*rng.uniform(surgery.theta_lower[:2], surgery.theta_upper[:2]), 0.0])
            center, direction, q0 = surgery.next_center(), incident_vector(theta), surgery.data.qpos.copy()
            for solver, result in (("qp", surgery.ik.solve_qp(center, direction, q0)),
                                   ("gauss_newton", surgery.ik.solve(center, direction, q0))):
                errors[solver].append((result.position_error_m * 1e6, result.angle_error_rad * 1e6, result.converged))
            surgery.fire(theta)
    figures: dict[str, float] = {}
    for solver, rows in errors.items():
        position, angle, converged = np.array(rows).T
        figures[f"ik_{solver}_position_error_um_median"] = float(np.median(position))
        figures[f"ik_{solver}_position_error_um_max"] = float(position.max())
        figures[f"ik_{solver}_angle_error_urad_median"] = float(np.median(angle))
        figures[f"ik_{solver}_angle_error_urad_max"] = float(angle.max())
        figures[f"ik_{solver}_unconverged"] = int(len(converged) - converged.sum())
    return figures


FRESH_RESETS = 8
"""Train lesions of :func:`resection_reset_figures` (at most the task's ``CACHE_SIZE``: all cached for the second
pass)."""


def resection_reset_figures() -> dict[str, float]:
    """``resection_fresh_reset_ms``: the mean ms of a ``LaserResection-v0`` reset onto a train lesion the env has not
    placed yet (seeds 1 to :data:`FRESH_RESETS`, arm="none", after a warm-up reset and bowl distance: the lesion
    drawn, its fields sampled, its metrics' column table built), beside ``resection_cached_reset_ms``, the same resets
    again (the lesions cached: the per-episode work alone), and ``resection_fresh_budget``, their mean pulse budget:
    an episode of the train split, where every reset draws a new lesion, is one fresh reset and that many steps."""
    if FRESH_RESETS > resection_task.CACHE_SIZE:  # the warm-up lesion is the one the second pass evicts
        raise ValueError(f"FRESH_RESETS must be at most the task's CACHE_SIZE {resection_task.CACHE_SIZE}")
    env = gymnasium.make(RESECTION_ID, arm="none")
    try:
        env.reset(seed=0)
        GaussianBowl(1e-3, 1e-3).signed_distance(np.zeros((1, 3)))  # its kernel loaded (seed 0's lesion is no bowl)
        passes, budgets = [], []
        for _ in range(2):
            seconds = []
            for seed in range(1, FRESH_RESETS + 1):
                start = time.perf_counter()
                env.reset(seed=seed)
                seconds.append(time.perf_counter() - start)
                if len(passes) == 0:
                    budgets.append(env.unwrapped.task.target.budget)
            passes.append(1e3 * float(np.mean(seconds)))
    finally:
        env.close()
    return {"resection_fresh_reset_ms": passes[0], "resection_cached_reset_ms": passes[1],
            "resection_fresh_budget": float(np.mean(budgets))}


TRAIN_EPISODES = 4
"""Train lesions of :func:`resection_train_steps_per_second`."""
TRAIN_ACTIONS = 2000
"""Seeded actions of one of its episodes (at most; a longer budget's episode stops there)."""


def resection_train_steps_per_second(arm: str = "none") -> float:
    """``LaserResection-v0`` steps per second over whole episodes on :data:`TRAIN_EPISODES` train lesions (seeds 1,
    2, ...), each reset the env's first onto its lesion, resets included: the rate an RL run on the train split sees,
    where every reset draws a new lesion. A new env per round (built outside the time), the bench's seeded actions,
    best of :data:`REPEATS` rounds after a warm-up round."""
    actions = _seeded_actions(TRAIN_ACTIONS, (resection_task.ResectionTask.action_dim,))
    best = np.inf
    for _ in range(REPEATS + 1):
        env = gymnasium.make(RESECTION_ID, arm=arm, terminate_on_critical=False, completeness_threshold=1.0)
        try:
            start, steps = time.perf_counter(), 0
            for seed in range(1, TRAIN_EPISODES + 1):
                env.reset(seed=seed)
                steps += _episode(env, actions, reset=False)
            best = min(best, (time.perf_counter() - start) / steps)
        finally:
            env.close()
    return 1.0 / best


def bowl_field_figures() -> dict[str, float]:
    """``bowl_field_ms``: the field of the first ``bowl`` lesion of the train split sampled on its resection env's
    grid (:func:`~lasersim.envs.resection_target.sample_lesion`'s nodes; best of :data:`REPEATS`), beside
    ``bowl_field_reference_ms``, the numpy reference (``signed_distance(..., compiled=False)``), their ratio and
    ``bowl_field_identical``."""
    seed = next(s for s in itertools.count() if train_generator(s) == "bowl")
    env = gymnasium.make(RESECTION_ID, arm="none", lesion=f"train_{seed}")
    try:
        env.reset(seed=0)
        target = env.unwrapped.task.target
        field, top, bowl = target.sampled.target, target.top, target.lesion
    finally:
        env.close()
    axes = [field.origin[k] + field.spacing[k] * np.arange(field.values.shape[k]) for k in range(3)]
    nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3) - top  # the lesion's frame
    values = {}

    def sample(compiled: bool):
        return lambda: values.__setitem__(compiled, bowl.signed_distance(nodes, compiled=compiled))

    fast, reference = (best_of(sample(compiled), repeats=REPEATS, warmup=1) for compiled in (True, False))
    return {"bowl_field_ms": fast * 1e3, "bowl_field_reference_ms": reference * 1e3,
            "bowl_field_speedup": reference / fast, "bowl_field_identical": bool(np.array_equal(*values.values())),
            "bowl_field_nodes": float(len(nodes))}


def resection_figures() -> dict[str, float]:
    """The ``LaserResection-v0`` and ``gauss_newton`` figures of the module docstring, from one run."""
    figures = {**resection_reset_figures(), **bowl_field_figures(),
               "resection_none_train_steps_per_s": resection_train_steps_per_second()}
    for arm in ("none", "kinematic"):
        figures.update(resection_compiled_figures(arm))
    figures["resection_physics_steps_per_s"] = resection_steps_per_second("physics")
    figures["resection_kinematic_no_contour_steps_per_s"] = resection_steps_per_second("kinematic", contour_cost=False)
    for arm in ("kinematic", "physics"):
        figures[f"{arm}_gauss_newton_steps_per_s"], figures[f"{arm}_qp_steps_per_s"] = interleaved_steps_per_second(
            [(arm, 1, "async", False, {"config": config}) for config in (GAUSS_NEWTON, QP)])
        # the default solver is Gauss-Newton: its resection figure is the run above, the QP's is timed here
        figures[f"resection_{arm}_gauss_newton_steps_per_s"] = figures[f"resection_{arm}_steps_per_s"]
        figures[f"resection_{arm}_qp_steps_per_s"] = resection_steps_per_second(arm, QP)
        for env in ("", "resection_"):
            figures[f"{env}{arm}_gauss_newton_speedup"] = (figures[f"{env}{arm}_gauss_newton_steps_per_s"]
                                                           / figures[f"{env}{arm}_qp_steps_per_s"])
    for arm in ARMS:
        figures.update(resection_reference_breakdown() if arm == "none" else resection_stage_breakdown(arm))
    figures.update(resection_stage_breakdown("kinematic", QP, prefix="resection_qp"))
    figures.update(resection_stage_breakdown("none", prefix="resection_nominal", randomize=False))
    return figures
