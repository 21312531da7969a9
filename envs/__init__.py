"""lasersim.envs: the MuJoCo work cell, firing, arm driving, episodes and RL environments."""

import os

# Headless offscreen rendering by default; MuJoCo reads this once, when it is first imported.
os.environ.setdefault("MUJOCO_GL", "egl")

from lasersim.envs.arm import SettleResult, drive_to, set_kinematic
from lasersim.envs.firing import BeamMissError, delivered_beam
from lasersim.envs.heightfield import read_heights, upload_heightfield, write_heights
from lasersim.envs.rendering import OffscreenRenderer, measure_fps, project
from lasersim.envs.scene import Scene, SceneConfig, build_scene

__all__ = [
    "BeamMissError",
    "OffscreenRenderer",
    "Scene",
    "SceneConfig",
    "SettleResult",
    "build_scene",
    "delivered_beam",
    "drive_to",
    "measure_fps",
    "project",
    "read_heights",
    "set_kinematic",
    "upload_heightfield",
    "write_heights",
]
