"""lasersim.envs: the MuJoCo work cell, firing, arm driving, episodes and RL environments.

Importing the package registers ``lasersim/LaserAblation-v0`` with gymnasium; the dm_env
environment (:mod:`lasersim.envs.dm_env_task`, dm_control) is imported when first used.
"""

import lasersim.headless  # noqa: F401  (MUJOCO_GL before MuJoCo is first imported)
from lasersim.lazy_import import lazy_getattr
from lasersim.envs.arm import SettleResult, drive_to, set_kinematic
from lasersim.envs.firing import BeamMissError, beam_axis, delivered_beam, planned_beam
from lasersim.envs.heightfield import read_heights, upload_heightfield, work_patch, write_heights
from lasersim.envs.tissue_colours import tissue_colours
from lasersim.envs.cross_section import section_inset
from lasersim.envs.rendering import OffscreenRenderer, frame_cost, measure_fps, project
from lasersim.envs.scene import Scene, SceneConfig, build_scene
from lasersim.envs.episode_config import EpisodeConfig, episode_config
from lasersim.envs.pulse_record import PulseRecord
from lasersim.envs.surgery import LaserSurgery
from lasersim.envs.episode import EpisodeResult, run_episode
from lasersim.envs.metrics import comparison_summary, episode_metrics
from lasersim.envs.mismatch import equal_volume_super_gaussian, mismatch_experiment
from lasersim.envs.pulses_csv import write_pulses_csv
from lasersim.envs.video import VideoWriter
from lasersim.envs.film import EpisodeFilm, episode_still
from lasersim.envs.ablation_task import AblationTask, PulseOutcome
from lasersim.envs.gym_env import ENV_ID, LaserAblationEnv
from lasersim.envs.policies import (
    PerpendicularPolicy,
    PlannerPolicy,
    Policy,
    PPOPolicy,
    RandomPolicy,
    make_policy,
)
from lasersim.envs.surgery_view import LaserSurgeryView
from lasersim.envs.task_config import AblationTaskConfig, task_config
from lasersim.envs.vector_env import TaskVectorEnv, make_ablation_vector_env
from lasersim.envs.resection_config import ResectionConfig, resection_config
from lasersim.envs.resection_task import ResectionTask, ResectionView
from lasersim.envs.resection_observer import ResectionObserver
from lasersim.envs.resection_env import ENV_ID as RESECTION_ENV_ID
from lasersim.envs.resection_env import LaserResectionEnv

import gymnasium as _gymnasium

if ENV_ID not in _gymnasium.registry:
    _gymnasium.register(
        ENV_ID,
        entry_point="lasersim.envs.gym_env:LaserAblationEnv",
        vector_entry_point="lasersim.envs.vector_env:make_ablation_vector_env",
        max_episode_steps=1000,
    )
if RESECTION_ENV_ID not in _gymnasium.registry:  # truncated by its own pulse budget
    _gymnasium.register(RESECTION_ENV_ID, entry_point="lasersim.envs.resection_env:LaserResectionEnv")

__all__ = [
    "EpisodeConfig",
    "EpisodeResult",
    "LaserSurgery",
    "PulseOutcome",
    "PulseRecord",
    "VideoWriter",
    "EpisodeFilm",
    "episode_still",
    "comparison_summary",
    "episode_config",
    "episode_metrics",
    "equal_volume_super_gaussian",
    "mismatch_experiment",
    "run_episode",
    "ENV_ID",
    "AblationTask",
    "AblationTaskConfig",
    "LaserAblationEnv",
    "LaserAblationEnvironment",
    "LaserAblationTask",
    "LaserSurgeryView",
    "PPOPolicy",
    "PerpendicularPolicy",
    "PlannerPolicy",
    "Policy",
    "RandomPolicy",
    "SurgeryPhysics",
    "make_dm_env",
    "make_policy",
    "task_config",
    "TaskVectorEnv",
    "make_ablation_vector_env",
    "BeamMissError",
    "OffscreenRenderer",
    "Scene",
    "SceneConfig",
    "SettleResult",
    "beam_axis",
    "build_scene",
    "delivered_beam",
    "drive_to",
    "frame_cost",
    "measure_fps",
    "planned_beam",
    "project",
    "read_heights",
    "section_inset",
    "set_kinematic",
    "tissue_colours",
    "upload_heightfield",
    "work_patch",
    "write_heights",
    "write_pulses_csv",
    "RESECTION_ENV_ID",
    "LaserResectionEnv",
    "LaserResectionEnvironment",
    "ResectionConfig",
    "ResectionObserver",
    "ResectionTask",
    "ResectionView",
    "make_resection_dm_env",
    "resection_config",
]


_LAZY = {
    name: "lasersim.envs.dm_env_task"
    for name in ("LaserAblationEnvironment", "LaserAblationTask", "SurgeryPhysics", "make_dm_env")
}
_LAZY.update(dict.fromkeys(("LaserResectionEnvironment", "make_resection_dm_env"), "lasersim.envs.resection_dm_env"))
_BENCHMARK = {"BenchmarkTask": "benchmark_tasks", "benchmark_tasks": "benchmark_tasks", "run_task": "benchmark_tasks",
              "run_tasks": "benchmark_backends", "summarize": "benchmark_summary"}  # lasersim benchmark
_LAZY.update({name: f"lasersim.envs.{module}" for name, module in _BENCHMARK.items()})
__all__ += list(_BENCHMARK)
__getattr__ = lazy_getattr(globals(), _LAZY)
