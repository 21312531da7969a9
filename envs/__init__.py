"""lasersim.envs: the MuJoCo work cell, firing, arm driving, episodes and RL environments."""

from lasersim.envs.arm import SettleResult, drive_to, set_kinematic
from lasersim.envs.firing import BeamMissError, delivered_beam
from lasersim.envs.heightfield import read_heights, upload_heightfield, write_heights
from lasersim.envs.scene import Scene, SceneConfig, build_scene

__all__ = [
    "BeamMissError",
    "Scene",
    "SceneConfig",
    "SettleResult",
    "build_scene",
    "delivered_beam",
    "drive_to",
    "read_heights",
    "set_kinematic",
    "upload_heightfield",
    "write_heights",
]
