"""lasersim.planners: orientation planning and beam inverse kinematics."""

import os

# Headless offscreen rendering by default; MuJoCo reads this once, when it is first imported.
os.environ.setdefault("MUJOCO_GL", "egl")

from lasersim.planners.beam_ik import BeamIK, IKResult
from lasersim.planners.box import DEFAULT_LOWER, DEFAULT_UPPER, check_box, project
from lasersim.planners.plan import METHODS, plan
from lasersim.planners.result import PlanResult

__all__ = [
    "DEFAULT_LOWER",
    "DEFAULT_UPPER",
    "METHODS",
    "PlanResult",
    "check_box",
    "plan",
    "project",
    "BeamIK",
    "IKResult",
]
