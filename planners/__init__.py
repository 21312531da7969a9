"""lasersim.planners: orientation planning and beam inverse kinematics."""

import os

# Headless offscreen rendering by default; MuJoCo reads this once, when it is first imported.
os.environ.setdefault("MUJOCO_GL", "egl")

from lasersim.planners.beam_ik import BeamIK, IKResult

__all__ = [
    "BeamIK",
    "IKResult",
]
