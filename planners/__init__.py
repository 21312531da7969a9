"""lasersim.planners: orientation planning and beam inverse kinematics."""

from lasersim.planners.beam_ik import BeamIK, IKResult

__all__ = [
    "BeamIK",
    "IKResult",
]
