"""lasersim: a MuJoCo simulator for robotic laser surgery (core layer: numpy, scipy; edt lazily for masks)."""

from lasersim.beam import GaussianBeam
from lasersim.beam_profile import BeamProfile, axis_distance, heron_axis_distance
from lasersim.boundaries import GaussianBowl, SlopedMargin, paper_bowls
from lasersim.clouds import (
    CavityCloud,
    read_cavity_array,
    read_cavity_cloud,
    read_cavity_csv,
    read_cavity_ply,
    synthetic_cavity_clouds,
    write_cavity_csv,
)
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
from lasersim.fitting import BeamFit, IncidentPlaneSamples, ModelFit, fit_beam, fit_profile, incident_plane_samples
from lasersim.lesion import LESIONS, Lesion, lesion_from_config, register_lesion
from lasersim.objective import ContourObjective
from lasersim.obstacle_cost import PAPER_THRESHOLD, ObstacleCost
from lasersim.parameters import LaserParameters, append_laser_row, default_beam, laser_parameters, laser_table
from lasersim.policy import Policy, PulseCommand, SurgeryView
from lasersim.policy_registry import make_policy, policy_names, register_policy
from lasersim.profiles import PROFILES, make_profile, profile_class, profile_from_spec, profile_name, register_profile
from lasersim.radial_beam import RadialBeam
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
from lasersim.super_gaussian import SuperGaussianBeam
from lasersim.tissue import PulseResult, PulseVolumes, SignedField, TissueState

__all__ = [
    "BeamFit",
    "BeamProfile",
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
    "ModelFit",
    "NonFiniteError",
    "ObstacleCost",
    "PAPER_THRESHOLD",
    "PERPENDICULAR",
    "PROFILES",
    "ParameterError",
    "Policy",
    "PulseCommand",
    "PulseResult",
    "PulseVolumes",
    "RadialBeam",
    "ScanLesion",
    "ShapeError",
    "SignedDistanceField",
    "SignedField",
    "SlopedMargin",
    "SuperGaussianBeam",
    "SurgeryView",
    "TissueState",
    "UnreachablePoseError",
    "angle_between",
    "angles_from_direction",
    "append_laser_row",
    "axis_distance",
    "default_beam",
    "fit_beam",
    "fit_profile",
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
    "make_profile",
    "profile_from_spec",
    "paper_bowls",
    "policy_names",
    "profile_class",
    "profile_name",
    "read_cavity_array",
    "read_cavity_cloud",
    "read_cavity_csv",
    "read_cavity_ply",
    "register_lesion",
    "register_policy",
    "register_profile",
    "rotation_matrix",
    "save_scan",
    "synthetic_cavity_clouds",
    "write_cavity_csv",
]
