"""lasersim: a MuJoCo simulator for robotic laser surgery (core layer: numpy, scipy; edt lazily for masks)."""

from lasersim.beam import GaussianBeam, axis_distance, heron_axis_distance
from lasersim.boundaries import GaussianBowl, SlopedMargin, paper_bowls
from lasersim.clouds import CavityCloud, read_cavity_csv, synthetic_cavity_clouds, write_cavity_csv
from lasersim.errors import (
    ConfigError,
    DataFormatError,
    DegenerateDataError,
    EmptyInputError,
    LasersimError,
    NonFiniteError,
    ParameterError,
    ShapeError,
    UnreachablePoseError,
)
from lasersim.fitting import BeamFit, IncidentPlaneSamples, fit_beam, incident_plane_samples
from lasersim.lesion import LESIONS, Lesion, lesion_from_config, register_lesion
from lasersim.objective import ContourObjective
from lasersim.obstacle_cost import PAPER_THRESHOLD, ObstacleCost
from lasersim.parameters import LaserParameters, default_beam, laser_parameters, laser_table
from lasersim.policy import Policy, PulseCommand, SurgeryView
from lasersim.policy_registry import make_policy, policy_names, register_policy
from lasersim.rotation import (
    PERPENDICULAR,
    angle_between,
    angles_from_direction,
    incident_vector,
    incident_vector_and_jacobian,
    incident_vector_jacobian,
    rotation_matrix,
)
from lasersim.scan import LesionScan, ScanLesion, load_scan, save_scan
from lasersim.sdf import SignedDistanceField
from lasersim.tissue import PulseResult, PulseVolumes, SignedField, TissueState

__all__ = [
    "BeamFit",
    "CavityCloud",
    "ConfigError",
    "ContourObjective",
    "DataFormatError",
    "DegenerateDataError",
    "EmptyInputError",
    "GaussianBeam",
    "GaussianBowl",
    "IncidentPlaneSamples",
    "LESIONS",
    "LaserParameters",
    "LasersimError",
    "Lesion",
    "LesionScan",
    "NonFiniteError",
    "ObstacleCost",
    "PAPER_THRESHOLD",
    "PERPENDICULAR",
    "Policy",
    "PulseCommand",
    "ParameterError",
    "PulseResult",
    "PulseVolumes",
    "ScanLesion",
    "ShapeError",
    "SignedDistanceField",
    "SignedField",
    "SlopedMargin",
    "SurgeryView",
    "TissueState",
    "UnreachablePoseError",
    "angle_between",
    "angles_from_direction",
    "axis_distance",
    "default_beam",
    "fit_beam",
    "heron_axis_distance",
    "incident_plane_samples",
    "incident_vector",
    "incident_vector_and_jacobian",
    "incident_vector_jacobian",
    "laser_parameters",
    "laser_table",
    "lesion_from_config",
    "load_scan",
    "make_policy",
    "paper_bowls",
    "policy_names",
    "read_cavity_csv",
    "register_lesion",
    "register_policy",
    "rotation_matrix",
    "save_scan",
    "synthetic_cavity_clouds",
    "write_cavity_csv",
]
