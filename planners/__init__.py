"""lasersim.planners: orientation planning and beam inverse kinematics.

Importing the package loads numpy and scipy only: :class:`BeamIK` and :class:`IKResult`
(mink and MuJoCo) are imported from :mod:`lasersim.planners.beam_ik` when first used.
"""

from lasersim.lazy_import import lazy_getattr
from lasersim.planners.baselines import grid_search, lbfgsb
from lasersim.planners.box import DEFAULT_LOWER, DEFAULT_UPPER, check_box, project
from lasersim.planners.multistart import multistart_descent
from lasersim.planners.plan import METHODS, plan
from lasersim.planners.planner_policy import PlannerPolicy
from lasersim.planners.projected_gradient import projected_gradient_descent
from lasersim.planners.protocol import Protocol, project_protocol
from lasersim.planners.result import PlanResult

__all__ = [
    "DEFAULT_LOWER",
    "DEFAULT_UPPER",
    "METHODS",
    "PlanResult",
    "PlannerPolicy",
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


_LAZY = {"BeamIK": "lasersim.planners.beam_ik", "IKResult": "lasersim.planners.beam_ik"}
__getattr__ = lazy_getattr(globals(), _LAZY)
