"""lasersim.planners: orientation planning and beam inverse kinematics."""

import os

# Headless offscreen rendering by default; MuJoCo reads this once, when it is first imported.
os.environ.setdefault("MUJOCO_GL", "egl")

from lasersim.planners.baselines import grid_search, lbfgsb
from lasersim.planners.beam_ik import BeamIK, IKResult
from lasersim.planners.box import DEFAULT_LOWER, DEFAULT_UPPER, check_box, project
from lasersim.planners.multistart import multistart_descent
from lasersim.planners.plan import METHODS, plan
from lasersim.planners.projected_gradient import projected_gradient_descent
from lasersim.planners.protocol import Protocol, project_protocol
from lasersim.planners.result import PlanResult

__all__ = [
    "DEFAULT_LOWER",
    "DEFAULT_UPPER",
    "METHODS",
    "PlanResult",
    "Protocol",
    "check_box",
    "grid_search",
    "lbfgsb",
    "multistart_descent",
    "project_protocol",
    "plan",
    "project",
    "projected_gradient_descent",
    "BeamIK",
    "IKResult",
]
