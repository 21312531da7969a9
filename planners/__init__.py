"""lasersim.planners: orientation planning, the resection planner and beam inverse kinematics.

Importing the package loads numpy and scipy only: :class:`BeamIK` and :class:`IKResult`
(mink and MuJoCo) are imported from :mod:`lasersim.planners.beam_ik` when first used.
"""

from lasersim.lazy_import import lazy_getattr
from lasersim.planners.baselines import grid_search, lbfgsb
from lasersim.planners.box import DEFAULT_LOWER, DEFAULT_UPPER, check_box, project
from lasersim.planners.deconvolution import CraterDeconvolution, crater_kernel
from lasersim.planners.line_of_sight import first_hit, line_of_sight_clear
from lasersim.planners.multistart import multistart_descent
from lasersim.planners.plan import METHODS, plan
from lasersim.planners.planner_policy import PlannerPolicy
from lasersim.planners.projected_gradient import projected_gradient_descent
from lasersim.planners.protocol import Protocol, project_protocol
from lasersim.planners.raster_planner import RasterPlannerPolicy
from lasersim.planners.resect_policy import ResectOpenPolicy, ResectPolicy
from lasersim.planners.resection_planner import ResectionPlanner, ResectSettings
from lasersim.planners.result import PlanResult
from lasersim.planners.safe_amplitude import safe_amplitude
from lasersim.planners.superposition_optimum import SuperpositionBound, superposition_bound, superposition_bounds

__all__ = [
    "CraterDeconvolution",
    "DEFAULT_LOWER",
    "DEFAULT_UPPER",
    "METHODS",
    "PlanResult",
    "PlannerPolicy",
    "Protocol",
    "RasterPlannerPolicy",
    "ResectOpenPolicy",
    "ResectPolicy",
    "ResectSettings",
    "ResectionPlanner",
    "check_box",
    "crater_kernel",
    "first_hit",
    "grid_search",
    "lbfgsb",
    "line_of_sight_clear",
    "multistart_descent",
    "project_protocol",
    "plan",
    "project",
    "projected_gradient_descent",
    "safe_amplitude",
    "SuperpositionBound",
    "superposition_bound",
    "superposition_bounds",
    "BeamIK",
    "IKResult",
]


_LAZY = {"BeamIK": "lasersim.planners.beam_ik", "IKResult": "lasersim.planners.beam_ik"}
__getattr__ = lazy_getattr(globals(), _LAZY)
