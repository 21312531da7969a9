"""Tests of lasersim.envs.bench_env: the figures exist and count what they say (speed itself is not tested)."""

from __future__ import annotations

import json

import gymnasium
import numpy as np
import pytest

from lasersim.cli import main
from lasersim.envs import bench_env
from lasersim.envs.gym_env import ENV_ID

SHORT = {"raster_size": [2.4e-3, 1.2e-3]}


@pytest.mark.parametrize("tilted", [False, True])
def test_stepper_runs_whole_episodes_through_resets(tilted):
    env = gymnasium.make(ENV_ID, arm="kinematic", config=SHORT)
    run = bench_env._stepper(env, 2 * env.unwrapped.n_pulses + 1, tilted)
    run()  # 2 episodes and one step: needs the reset after each termination (else ResetNeeded)
    assert env.unwrapped.surgery.pulse_index == 1
    theta = env.unwrapped.last_record.planned_theta
    assert (np.abs(theta[:2]).max() > 0.01) == tilted
    env.close()


def test_the_stage_breakdown_sums_to_the_step(monkeypatch):
    monkeypatch.setattr(bench_env, "ENV_ID", "lasersim/ShortAblation-v0")
    gymnasium.register("lasersim/ShortAblation-v0", entry_point="lasersim.envs.gym_env:LaserAblationEnv",
                       kwargs={"config": SHORT})
    try:
        for arm in ("none", "kinematic"):
            figures = bench_env.stage_breakdown(arm)
            stages = [figures[f"{arm}_ms_{stage}"] for stage in bench_env.STAGES]
            assert sum(stages) == pytest.approx(figures[f"{arm}_ms_step"], rel=1e-9)
            assert min(stages[1:]) >= 0.0 if arm == "kinematic" else figures["none_ms_ik"] == 0.0
            assert figures[f"{arm}_ms_carve_kernel"] > 0.0 and figures[f"{arm}_ms_observation"] > 0.0
    finally:
        del gymnasium.registry["lasersim/ShortAblation-v0"]


@pytest.mark.parametrize("num_envs", [1, 3])
def test_the_batched_breakdown_sums_to_the_step(monkeypatch, num_envs):
    monkeypatch.setattr(bench_env, "ENV_ID", "lasersim/ShortAblation-v0")
    gymnasium.register("lasersim/ShortAblation-v0", entry_point="lasersim.envs.gym_env:LaserAblationEnv",
                       kwargs={"config": SHORT}, vector_entry_point="lasersim.envs.vector_env:make_ablation_vector_env")
    try:
        figures = bench_env.batched_breakdown("none", num_envs)
        prefix = "none_batched" if num_envs == 1 else f"none_vec{num_envs}"
        stages = [figures[f"{prefix}_ms_{stage}"] for stage in bench_env.BATCHED_STAGES]
        assert sum(stages) == pytest.approx(figures[f"{prefix}_ms_step"], rel=1e-9)
        assert min(stages) > 0.0  # every pass ran (the fast path was taken) and was timed
    finally:
        del gymnasium.registry["lasersim/ShortAblation-v0"]


def test_the_speedup_bound_is_the_timed_speedup_with_only_the_batchs_kernels_taking_time():
    figures = {"none_steps_per_s": 5000.0, "none_vec16_speedup": 1.8, "none_batched_ms_step": 0.3,
               "none_vec16_ms_step": 0.08, "none_vec16_ms_arguments": 0.01, "none_vec16_ms_carve_commit": 0.04,
               "none_vec16_ms_book": 0.02, "none_vec4_speedup": 9.0, "none_vec4_ms_arguments": 1.0,
               "none_vec4_ms_carve_commit": 1.0}
    # the timed speed-up, if only the 16-env batch's two kernels (0.05 of its 0.08 ms a step) took time; not vec4's
    assert bench_env.speedup_bound(figures, "none", 16) == pytest.approx(1.8 * 0.08 / 0.05, rel=1e-12)
    with pytest.raises(KeyError):
        bench_env.speedup_bound(figures, "kinematic", 16)


def _resection_keys() -> set[str]:
    keys = {f"resection_{arm}_steps_per_s" for arm in bench_env.ARMS}
    keys |= {f"resection_{arm}_{kind}" for arm in ("none", "kinematic") for kind in ("own_steps_per_s",
                                                                                      "compiled_speedup",
                                                                                      "nominal_steps_per_s")}
    keys |= {f"{env}{arm}_gauss_newton_{kind}" for env in ("", "resection_") for arm in ("kinematic", "physics")
             for kind in ("steps_per_s", "speedup")}
    keys |= {f"{env}{arm}_qp_steps_per_s" for env in ("", "resection_") for arm in ("kinematic", "physics")}
    keys.add("resection_kinematic_no_contour_steps_per_s")
    keys |= {"resection_fresh_reset_ms", "resection_cached_reset_ms", "resection_fresh_budget", "bowl_field_ms",
             "bowl_field_reference_ms", "bowl_field_speedup", "bowl_field_identical", "bowl_field_nodes",
             "resection_none_train_steps_per_s"}
    keys |= {f"resection_none_reference_ms_{stage}" for stage in (*bench_env.RESECTION_REFERENCE_STAGES, "step")}
    keys |= {"resection_none_reference_speedup", "resection_none_reference_identical"}
    keys |= {"contour_objective_ms", "contour_fire_ms", "contour_speedup", "ik_qp_ms", "ik_gauss_newton_ms",
             "ik_gauss_newton_speedup", "ik_gauss_newton_max_dq_rad"}
    keys |= {f"ik_{solver}_{kind}" for solver in ("qp", "gauss_newton") for kind in (
        "position_error_um_median", "position_error_um_max", "angle_error_urad_median", "angle_error_urad_max",
        "unconverged")}
    keys |= {f"{prefix}_{arm}_ms_{stage}" for prefix, arms in (("resection", bench_env.ARMS),
                                                                ("resection_qp", ("kinematic",)),
                                                                ("resection_nominal", ("none",)))
             for arm in arms for stage in (*bench_env.RESECTION_STAGES, "step")}
    return keys


def test_the_resection_breakdown_sums_to_the_step_and_counts_the_metrics(monkeypatch):
    """On the compiled path (the default) and on the surgery's own (the reference's ``compiled = False``)."""
    monkeypatch.setattr(bench_env, "RESECTION_STEPS", {"none": 4, "kinematic": 4, "physics": 2})

    def own_path(task):
        task.compiled = False

    for arm in ("none", "kinematic"):
        for prepare in (None, own_path):
            figures = bench_env.resection_stage_breakdown(arm, prepare=prepare)
            stages = [figures[f"resection_{arm}_ms_{stage}"] for stage in bench_env.RESECTION_STAGES]
            assert sum(stages) == pytest.approx(figures[f"resection_{arm}_ms_step"], rel=1e-9)
            assert figures[f"resection_{arm}_ms_metrics"] > 0.0 and figures[f"resection_{arm}_ms_carve_kernel"] > 0.0
            assert (figures[f"resection_{arm}_ms_ik"] > 0.0) == (arm == "kinematic")
            assert figures[f"resection_{arm}_ms_write"] > 0.0
            # the compiled carve holds the contour cost and the volumes; the own path times them apart
            assert (figures[f"resection_{arm}_ms_contour"] > 0.0) == (prepare is own_path)
            assert (figures[f"resection_{arm}_ms_carve_volumes"] > 0.0) == (prepare is own_path)


def test_bench_env_prints_one_json_object(capsys, monkeypatch):
    monkeypatch.setattr(bench_env, "FRESH_RESETS", 2)
    monkeypatch.setattr(bench_env, "TRAIN_EPISODES", 1)
    monkeypatch.setattr(bench_env, "TRAIN_ACTIONS", 3)
    monkeypatch.setattr(bench_env, "RESECTION_STEPS", {"none": 2, "kinematic": 2, "physics": 1})
    monkeypatch.setattr(bench_env, "EPISODES", {"none": 1, "physics": 1, "kinematic": 1})
    monkeypatch.setattr(bench_env, "REPEATS", 1)
    monkeypatch.setattr(bench_env, "VECTOR_ENVS", 2)
    assert main(["bench", "env", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report.pop("benchmark") == "env"
    expected = {f"{arm}_steps_per_s" for arm in bench_env.ARMS} | {"kinematic_vec2_async_steps_per_s"}
    expected |= {f"{arm}_{kind}" for arm in ("none", "kinematic")
                 for kind in ("tilted_steps_per_s", "no_contour_steps_per_s", "vec2_steps_per_s", "vec2_speedup",
                              "unbatched_steps_per_s", "batched_speedup", "vec2_unbatched_speedup", "vec2_reset_ms",
                              "vec2_reset_whole_ms", "vec2_speedup_bound")}
    expected |= {f"{arm}_{kind}_ms_{stage}" for arm in ("none", "kinematic") for kind in ("batched", "vec2")
                 for stage in (*bench_env.BATCHED_STAGES, "step")}
    expected |= {f"{arm}_ms_{stage}" for arm in bench_env.ARMS for stage in (*bench_env.STAGES, "step")}
    expected |= {f"none_reference_ms_{stage}" for stage in (*bench_env.REFERENCE_STAGES, "step")}
    expected |= {"none_reference_speedup", "none_reference_identical"}
    expected |= _resection_keys()
    assert set(report) == expected
    assert report.pop("none_reference_identical") is True  # the numpy paths end on the same tissue, bit for bit
    assert report.pop("resection_none_reference_identical") is True  # own path, scored from scratch: the same step
    assert report.pop("bowl_field_identical") is True  # the compiled bowl distance: numpy's floats
    assert all(np.isfinite(value) for value in report.values())
    assert report["none_vec2_speedup"] == pytest.approx(report["none_vec2_steps_per_s"] / report["none_steps_per_s"])


def test_arm_path_figures_time_both_paths_and_the_ik_solutions_agree(monkeypatch):
    monkeypatch.setattr(bench_env, "REPEATS", 1)
    figures = bench_env.arm_path_figures()
    assert figures["ik_gauss_newton_speedup"] == pytest.approx(figures["ik_qp_ms"] / figures["ik_gauss_newton_ms"])
    assert figures["contour_speedup"] == pytest.approx(figures["contour_objective_ms"] / figures["contour_fire_ms"])
    assert 0.0 < figures["ik_gauss_newton_max_dq_rad"] < 1e-3  # different solvers, the same poses
